//! Path CSV: `x,y,z,qw,qx,qy,qz,stroke[,segment]`, metres, quaternion w-first.

use super::{open_csv, write_atomically, IoError};
use crate::HostPath;
use knack_core::{Quat, SegmentClass, Vec3, Waypoint};
use nalgebra::Quaternion;
use std::path::Path;

const COLUMNS: [&str; 8] = ["x", "y", "z", "qw", "qx", "qy", "qz", "stroke"];

/// A waypoint as planned: its segment class may not be decided yet.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlannedWaypoint {
    pub position: Vec3,
    pub orientation: Quat,
    pub stroke: u16,
    pub segment: Option<SegmentClass>,
}

/// Reads a path CSV. A missing `segment` column gives `None` classes.
pub fn read_path_csv(file: &Path) -> Result<Vec<PlannedWaypoint>, IoError> {
    let invalid = |line: u64, what: String| IoError::Invalid {
        file: file.to_path_buf(),
        line,
        what,
    };
    let (mut reader, header) = open_csv(file)?;
    let names: Vec<&str> = header.iter().collect();
    let has_segment = match names.as_slice() {
        [rest @ .., "segment"] if rest == COLUMNS => true,
        n if n == COLUMNS => false,
        _ => {
            return Err(invalid(
                1,
                format!(
                    "header must be {} [,segment], found {}",
                    COLUMNS.join(","),
                    names.join(",")
                ),
            ))
        }
    };
    let mut out = Vec::new();
    for record in reader.records() {
        let record =
            record.map_err(|e| invalid(e.position().map_or(0, |p| p.line()), e.to_string()))?;
        let line = record.position().map_or(0, |p| p.line());
        let field = |i: usize| record.get(i).unwrap_or("");
        let number = |i: usize| -> Result<f32, IoError> {
            let text = field(i);
            let value: f32 = text.parse().map_err(|_| {
                invalid(
                    line,
                    format!("column {}: expected a number, found {text:?}", i + 1),
                )
            })?;
            if value.is_finite() {
                Ok(value)
            } else {
                Err(invalid(
                    line,
                    format!("column {} ({}): {text} is not finite", i + 1, COLUMNS[i]),
                ))
            }
        };
        let [x, y, z, qw, qx, qy, qz] = [0, 1, 2, 3, 4, 5, 6].map(number);
        let q = Quaternion::new(qw?, qx?, qy?, qz?);
        if (q.norm() - 1.0).abs() > 1e-3 {
            return Err(invalid(
                line,
                format!("columns 4-7: quaternion norm {} is not 1", q.norm()),
            ));
        }
        let stroke = field(7).parse::<u16>().map_err(|_| {
            invalid(
                line,
                format!(
                    "column 8 (stroke): expected an integer 0..=65535, found {:?}",
                    field(7)
                ),
            )
        })?;
        let segment = if has_segment {
            Some(parse_segment(field(8)).map_err(|what| invalid(line, what))?)
        } else {
            None
        };
        out.push(PlannedWaypoint {
            position: Vec3::new(x?, y?, z?),
            orientation: Quat::new_normalize(q),
            stroke,
            segment,
        });
    }
    if out.is_empty() {
        return Err(IoError::Unusable {
            file: file.to_path_buf(),
            what: "no waypoints".into(),
        });
    }
    Ok(out)
}

fn parse_segment(text: &str) -> Result<SegmentClass, String> {
    match text {
        "straight" => Ok(SegmentClass::Straight),
        "corner" => Ok(SegmentClass::Corner),
        other => Err(format!(
            "column 9 (segment): expected straight or corner, found {other:?}"
        )),
    }
}

/// Builds a controller path from tagged waypoints read from `file` (named in errors).
pub fn to_path(file: &Path, waypoints: &[Waypoint]) -> Result<Box<HostPath>, IoError> {
    let mut path: Box<HostPath> = Box::default();
    for (i, w) in waypoints.iter().enumerate() {
        let line = i as u64 + 2;
        path.push(*w).map_err(|e| IoError::Invalid {
            file: file.to_path_buf(),
            line,
            what: e.to_string(),
        })?;
    }
    Ok(path)
}

/// Writes a tagged path CSV (with the `segment` column).
pub fn write_path_csv(file: &Path, waypoints: &[Waypoint]) -> Result<(), IoError> {
    write_atomically(file, |w| write_path_rows(w, waypoints))
}

/// The tagged path CSV text, header included, into any writer.
pub fn write_path_rows(w: &mut dyn std::io::Write, waypoints: &[Waypoint]) -> std::io::Result<()> {
    writeln!(w, "{},segment", COLUMNS.join(","))?;
    for p in waypoints {
        let (v, q) = (&p.position, p.orientation.quaternion());
        let class = p.segment.name();
        writeln!(
            w,
            "{},{},{},{},{},{},{},{},{class}",
            v.x, v.y, v.z, q.w, q.i, q.j, q.k, p.stroke
        )?;
    }
    Ok(())
}

/// Writes an untagged path CSV (no `segment` column): a plan as a geometric planner gives it.
pub fn write_planned_csv(file: &Path, waypoints: &[PlannedWaypoint]) -> Result<(), IoError> {
    write_atomically(file, |w| {
        writeln!(w, "{}", COLUMNS.join(","))?;
        for p in waypoints {
            let (v, q) = (&p.position, p.orientation.quaternion());
            writeln!(
                w,
                "{},{},{},{},{},{},{},{}",
                v.x, v.y, v.z, q.w, q.i, q.j, q.k, p.stroke
            )?;
        }
        Ok(())
    })
}
