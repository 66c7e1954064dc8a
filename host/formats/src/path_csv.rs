//! Path CSV: `x,y,z,qw,qx,qy,qz,stroke[,segment][,edge_distance,crossing_distance]`, metres,
//! quaternion w-first, one row per waypoint, strokes in order. A missing `segment` column means
//! "segment it for me"; missing distance columns mean "no skeleton node tagged" (`inf`).

use crate::text::{self, fields, quoted, Cells, Columns, Line};
use crate::FileError;
use knack_core::{Proximity, Quat, SegmentClass, Vec3, Waypoint, UNIT_QUATERNION_TOLERANCE};
use nalgebra::Quaternion;
use std::io::Write;
use std::path::Path;

/// The path CSV's columns before the optional `segment`.
pub const PATH_COLUMNS: [&str; 8] = ["x", "y", "z", "qw", "qx", "qy", "qz", "stroke"];
/// The optional last two columns: each waypoint's plan distance to the nearest skeleton node of
/// degree 2 or less and of degree 3 or more, metres (`inf`: none).
pub const DISTANCE_COLUMNS: [&str; 2] = ["edge_distance", "crossing_distance"];

/// Which optional columns a path CSV has.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Layout {
    segment: bool,
    distances: bool,
}

impl Layout {
    fn of(names: &[&[u8]]) -> Option<Self> {
        let (pose, rest) = names.split_at_checked(PATH_COLUMNS.len())?;
        if !same_names(pose) {
            return None;
        }
        let (segment, rest) = match rest {
            [b"segment", rest @ ..] => (true, rest),
            rest => (false, rest),
        };
        let distances = match rest {
            [] => false,
            [a, b] if [*a, *b] == DISTANCE_COLUMNS.map(str::as_bytes) => true,
            _ => return None,
        };
        Some(Self { segment, distances })
    }

    fn width(self) -> usize {
        PATH_COLUMNS.len() + usize::from(self.segment) + 2 * usize::from(self.distances)
    }

    fn names(self) -> String {
        let mut names = PATH_COLUMNS.join(",");
        if self.segment {
            names.push_str(",segment");
        }
        if self.distances {
            names.push(',');
            names.push_str(&DISTANCE_COLUMNS.join(","));
        }
        names
    }
}

/// A waypoint as planned: its segment class may not be decided yet.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlannedWaypoint {
    pub position: Vec3,
    pub orientation: Quat,
    pub stroke: u16,
    pub segment: Option<SegmentClass>,
    /// Distances to the skeleton's nodes ([`Proximity::NONE`] where the file has none).
    pub proximity: Proximity,
}

impl PlannedWaypoint {
    /// The waypoint with its class decided.
    pub fn with_segment(&self, segment: SegmentClass) -> Waypoint {
        Waypoint {
            position: self.position,
            orientation: self.orientation,
            stroke: self.stroke,
            segment,
            proximity: self.proximity,
        }
    }
}

/// Reads a path CSV. A missing `segment` column gives `None` classes.
pub fn read_path_csv(file: &Path) -> Result<Vec<PlannedWaypoint>, FileError> {
    let header = |header: &[u8]| {
        let names: Vec<&[u8]> = fields(header, b',').collect();
        Layout::of(&names).ok_or_else(|| {
            let found: Vec<String> = names
                .iter()
                .map(|n| String::from_utf8_lossy(n).into_owned())
                .collect();
            FileError::invalid(
                file,
                1,
                format!(
                    "header must be {} [,segment] [,{}], found {}",
                    PATH_COLUMNS.join(","),
                    DISTANCE_COLUMNS.join(","),
                    text::quoted(found.join(",").as_bytes()).trim_matches('"')
                ),
            )
        })
    };
    let out = text::read_rows(file, header, |&layout, lines, rows| {
        for (number, line) in lines {
            if !line.trim_ascii().is_empty() {
                let r = row(line, layout).map_err(|what| FileError::invalid(file, number, what))?;
                rows.push(r);
            }
        }
        Ok(())
    })?;
    if out.is_empty() {
        return Err(FileError::unusable(file, "no waypoints"));
    }
    Ok(out)
}

/// The line (1-based) of a path CSV's text that holds waypoint `index`: the header and blank
/// lines hold none.
pub fn waypoint_line(text: &[u8], index: usize) -> u64 {
    text.split(|&b| b == b'\n')
        .zip(1u64..)
        .skip(1)
        .filter(|(line, _)| !line.trim_ascii().is_empty())
        .nth(index)
        .map_or(index as u64 + 2, |(_, number)| number)
}

fn same_names(names: &[&[u8]]) -> bool {
    names.len() == PATH_COLUMNS.len()
        && names
            .iter()
            .zip(PATH_COLUMNS)
            .all(|(a, b)| *a == b.as_bytes())
}

/// One row: the fields checked in column order, the first bad one named.
fn row(line: &[u8], layout: Layout) -> Result<PlannedWaypoint, String> {
    let mut cells = Cells::new(line, b',');
    let mut values = [0f32; 7];
    let mut found = 0;
    for (i, v) in values.iter_mut().enumerate() {
        match cells.f32() {
            Some(Ok(x)) if x.is_finite() => *v = x,
            Some(Ok(_)) => {
                return Err(format!(
                    "column {} ({}): {} is not finite",
                    i + 1,
                    PATH_COLUMNS[i],
                    // The field's own text, for the message.
                    String::from_utf8_lossy(fields(line, b',').nth(i).unwrap_or_default())
                ));
            }
            Some(Err(cell)) => {
                return Err(format!(
                    "column {} ({}): expected a number, found {}",
                    i + 1,
                    PATH_COLUMNS[i],
                    quoted(cell)
                ))
            }
            None => break,
        }
        found += 1;
    }
    let stroke = cells.field();
    let segment = if layout.segment { cells.field() } else { None };
    let mut seen = found + usize::from(stroke.is_some()) + usize::from(segment.is_some());
    let mut distances = [f32::INFINITY; 2];
    let first = PATH_COLUMNS.len() + usize::from(layout.segment) + 1;
    for (i, d) in distances
        .iter_mut()
        .enumerate()
        .take(2 * usize::from(layout.distances))
    {
        match cells.f32() {
            Some(Ok(x)) if x >= 0.0 => *d = x,
            Some(found) => {
                let cell = match found {
                    Ok(_) => fields(line, b',').nth(first + i - 1).unwrap_or_default(),
                    Err(cell) => cell,
                };
                return Err(format!(
                    "column {} ({}): expected a distance >= 0 in metres or inf, found {}",
                    first + i,
                    DISTANCE_COLUMNS[i],
                    quoted(cell)
                ));
            }
            None => break,
        }
        seen += 1;
    }
    let extra = cells.remaining();
    let width = layout.width();
    if seen != width || extra > 0 {
        return Err(format!(
            "expected {width} fields ({}), found {}",
            layout.names(),
            seen + extra
        ));
    }
    let cell = stroke.unwrap_or_default();
    let stroke = stroke_id(cell).ok_or_else(|| {
        format!(
            "column 8 (stroke): expected an integer 0..=65535, found {}",
            quoted(cell)
        )
    })?;
    let segment = segment.map(parse_segment).transpose()?;
    let [x, y, z, qw, qx, qy, qz] = values;
    let q = Quaternion::new(qw, qx, qy, qz);
    let norm = q.norm();
    if (norm - 1.0).abs() > UNIT_QUATERNION_TOLERANCE {
        return Err(format!("columns 4-7: quaternion norm {norm} is not 1"));
    }
    Ok(PlannedWaypoint {
        position: Vec3::new(x, y, z),
        orientation: Quat::new_unchecked(q / norm),
        stroke,
        segment,
        proximity: Proximity {
            edge: distances[0],
            crossing: distances[1],
        },
    })
}

/// A stroke id: an integer 0..=65535 (leading `+` and zeros allowed, as `str::parse` allows).
fn stroke_id(cell: &[u8]) -> Option<u16> {
    let digits = cell.strip_prefix(b"+").unwrap_or(cell);
    if digits.is_empty() || digits.len() > 16 || !digits.iter().all(u8::is_ascii_digit) {
        return None;
    }
    let n = digits
        .iter()
        .fold(0u64, |n, &c| n * 10 + u64::from(c - b'0'));
    u16::try_from(n).ok()
}

fn parse_segment(cell: &[u8]) -> Result<SegmentClass, String> {
    match cell {
        b"straight" => Ok(SegmentClass::Straight),
        b"corner" => Ok(SegmentClass::Corner),
        other => Err(format!(
            "column 9 (segment): expected straight or corner, found {}",
            quoted(other)
        )),
    }
}

#[inline(always)]
fn push_pose(
    columns: &mut Columns<7>,
    line: &mut Line,
    position: &Vec3,
    orientation: &Quat,
    stroke: u16,
) {
    let q = orientation.quaternion();
    for (k, v) in [position.x, position.y, position.z, q.w, q.i, q.j, q.k]
        .into_iter()
        .enumerate()
    {
        columns.push_f32(k, line, v);
        line.push(b',');
    }
    line.push_u64(u64::from(stroke));
}

/// True when some waypoint has a node at a finite distance: the path was tagged from a
/// skeleton, and its distance columns are written.
fn tagged_near(mut proximities: impl Iterator<Item = Proximity>) -> bool {
    proximities.any(|p| p.is_tagged())
}

/// Appends `,edge,crossing` distances, `inf` where infinite.
pub(crate) fn push_distances(columns: &mut Columns<2>, line: &mut Line, p: &Proximity) {
    for (k, d) in [p.edge, p.crossing].into_iter().enumerate() {
        line.push(b',');
        if d.is_finite() {
            columns.push_f32(k, line, d);
        } else {
            line.push_short(b"inf");
        }
    }
}

/// Writes a tagged path CSV (with the `segment` column, and the distance columns when the
/// path was tagged from a skeleton), header included.
pub fn write_tagged(w: &mut dyn Write, waypoints: &[Waypoint]) -> std::io::Result<()> {
    let layout = Layout {
        segment: true,
        distances: tagged_near(waypoints.iter().map(|w| w.proximity)),
    };
    writeln!(w, "{}", layout.names())?;
    text::Formatter::default().write(w, waypoints, |piece, out| {
        let (mut columns, mut near) = (Columns::default(), Columns::default());
        for p in piece {
            let mut line = out.line();
            push_pose(
                &mut columns,
                &mut line,
                &p.position,
                &p.orientation,
                p.stroke,
            );
            line.push(b',');
            line.push_short(p.segment.name().as_bytes());
            if layout.distances {
                push_distances(&mut near, &mut line, &p.proximity);
            }
            line.push(b'\n');
        }
    })
}

/// Writes an untagged path CSV (no `segment` column): a plan as a geometric planner gives it,
/// with the distance columns when it was tagged from a skeleton.
pub fn write_planned(w: &mut dyn Write, waypoints: &[PlannedWaypoint]) -> std::io::Result<()> {
    let layout = Layout {
        segment: false,
        distances: tagged_near(waypoints.iter().map(|w| w.proximity)),
    };
    writeln!(w, "{}", layout.names())?;
    text::Formatter::default().write(w, waypoints, |piece, out| {
        let (mut columns, mut near) = (Columns::default(), Columns::default());
        for p in piece {
            let mut line = out.line();
            push_pose(
                &mut columns,
                &mut line,
                &p.position,
                &p.orientation,
                p.stroke,
            );
            if layout.distances {
                push_distances(&mut near, &mut line, &p.proximity);
            }
            line.push(b'\n');
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_path_written_reads_back_to_the_same_bits() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("p.csv");
        let waypoints: Vec<Waypoint> = (0..500)
            .map(|i| Waypoint {
                position: Vec3::new(0.002 * i as f32, 1e-7 * i as f32, -12.345),
                orientation: Quat::from_axis_angle(&Vec3::x_axis(), 0.01 * i as f32),
                stroke: (i / 100) as u16,
                segment: if i % 7 == 0 {
                    SegmentClass::Corner
                } else {
                    SegmentClass::Straight
                },
                proximity: Proximity {
                    edge: 0.001 * (i % 37) as f32 + 1e-9 * i as f32,
                    crossing: if i % 3 == 0 {
                        f32::INFINITY
                    } else {
                        0.0123 * i as f32
                    },
                },
            })
            .collect();
        crate::output::write_to(&file, |w| write_tagged(w, &waypoints)).unwrap();
        let back = read_path_csv(&file).unwrap();
        for (a, b) in waypoints.iter().zip(&back) {
            assert_eq!(a.position, b.position);
            assert_eq!(b.segment, Some(a.segment));
            assert_eq!(a.stroke, b.stroke);
            assert_eq!(
                a.proximity, b.proximity,
                "distances to the bit, inf included"
            );
            assert!((a.orientation.coords - b.orientation.coords).norm() < 1e-6);
        }
        let header = std::fs::read_to_string(&file).unwrap();
        assert!(header
            .starts_with("x,y,z,qw,qx,qy,qz,stroke,segment,edge_distance,crossing_distance\n"));
        // Untagged, the file is as before: no distance columns, and they read back as none.
        let untagged: Vec<Waypoint> = waypoints
            .iter()
            .map(|w| Waypoint {
                proximity: Proximity::NONE,
                ..*w
            })
            .collect();
        crate::output::write_to(&file, |w| write_tagged(w, &untagged)).unwrap();
        let text = std::fs::read_to_string(&file).unwrap();
        assert!(text.starts_with("x,y,z,qw,qx,qy,qz,stroke,segment\n"));
        assert!(read_path_csv(&file)
            .unwrap()
            .iter()
            .all(|w| w.proximity == Proximity::NONE));
    }

    #[test]
    fn bad_distances_are_named_by_line_and_column() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("p.csv");
        let header = "x,y,z,qw,qx,qy,qz,stroke,edge_distance,crossing_distance\n";
        for (row, says) in [
            ("0,0,0,1,0,0,0,0,-0.1,inf", "column 9 (edge_distance): expected a distance >= 0 in metres or inf, found \"-0.1\""),
            ("0,0,0,1,0,0,0,0,0.1,nan", "column 10 (crossing_distance): expected a distance >= 0 in metres or inf, found \"nan\""),
            ("0,0,0,1,0,0,0,0,0.1,far", "column 10 (crossing_distance): expected a distance >= 0 in metres or inf, found \"far\""),
            ("0,0,0,1,0,0,0,0,0.1", "expected 10 fields (x,y,z,qw,qx,qy,qz,stroke,edge_distance,crossing_distance), found 9"),
        ] {
            std::fs::write(&file, format!("{header}{row}\n")).unwrap();
            let e = read_path_csv(&file).unwrap_err().to_string();
            assert!(e.ends_with(&format!("p.csv:2: {says}")), "{e}");
        }
        std::fs::write(&file, "x,y,z,qw,qx,qy,qz,stroke,edge_distance\n").unwrap();
        let e = read_path_csv(&file).unwrap_err().to_string();
        assert!(e.contains("header must be"), "{e}");
        std::fs::write(&file, format!("{header}0,0,0,1,0,0,0,0,0.25,inf\n")).unwrap();
        let w = read_path_csv(&file).unwrap();
        assert_eq!(
            w[0].proximity,
            Proximity {
                edge: 0.25,
                crossing: f32::INFINITY
            }
        );
    }

    #[test]
    fn large_files_read_on_every_core_as_on_one_and_errors_keep_their_line() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("big.csv");
        let down = Quat::from_axis_angle(&Vec3::x_axis(), std::f32::consts::PI);
        let waypoints: Vec<Waypoint> = (0..120_000)
            .map(|i| Waypoint {
                position: Vec3::new(0.002 * (i % 500) as f32, 0.02 * (i / 500) as f32, 0.15),
                orientation: down,
                stroke: (i / 500) as u16,
                segment: SegmentClass::Straight,
                proximity: Proximity::NONE,
            })
            .collect();
        crate::output::write_to(&file, |w| write_tagged(w, &waypoints)).unwrap();
        let text = std::fs::read_to_string(&file).unwrap();
        let mut one = String::from(text.lines().next().unwrap());
        one.push('\n');
        for w in &waypoints {
            let mut text = crate::text::Text::default();
            let mut line = text.line();
            push_pose(
                &mut Columns::default(),
                &mut line,
                &w.position,
                &w.orientation,
                w.stroke,
            );
            one.push_str(std::str::from_utf8(line.as_bytes()).unwrap());
            one.push_str(",straight\n");
        }
        assert_eq!(text, one, "formatted on every core as row by row");
        let back = read_path_csv(&file).unwrap();
        assert_eq!(back.len(), waypoints.len());
        assert!(back
            .iter()
            .zip(&waypoints)
            .all(|(b, w)| b.position == w.position));
        // A bad row late in the file is named by its own line.
        let mut lines: Vec<&str> = text.lines().collect();
        lines[100_001] = "0,0,oops,1,0,0,0,0,straight";
        std::fs::write(&file, lines.join("\n")).unwrap();
        let e = read_path_csv(&file).unwrap_err().to_string();
        assert!(e.contains("big.csv:100002: column 3 (z)"), "{e}");
    }

    #[test]
    fn rows_of_other_tools_read_and_bad_rows_are_named() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("p.csv");
        std::fs::write(
            &file,
            "\u{feff}\"x\",\"y\",\"z\",qw,qx,qy,qz,stroke\r\n0, 0 ,0,1,0,0,0,0\r\n\r\n0.1,0,0,1,0,0,0,0\r\n",
        )
        .unwrap();
        assert_eq!(read_path_csv(&file).unwrap().len(), 2);
        std::fs::write(&file, "x,y,z,qw,qx,qy,qz,stroke\n0,0,0,1,0,0,0\n").unwrap();
        let e = read_path_csv(&file).unwrap_err().to_string();
        assert!(e.contains("p.csv:2: expected 8 fields"), "{e}");
        std::fs::write(&file, "x,y,z,qw,qx,qy,qz,stroke\n0,0,zz,1,0,0,0,0\n").unwrap();
        let e = read_path_csv(&file).unwrap_err().to_string();
        assert!(
            e.ends_with("p.csv:2: column 3 (z): expected a number, found \"zz\""),
            "{e}"
        );
    }
}
