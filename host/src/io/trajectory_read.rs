//! Reading a demonstration: a trajectory CSV whose first columns are `t,x,y,z,qw,qx,qy,qz`
//! (knack's own trajectory CSV qualifies; further columns are ignored).

use super::{finite_columns, open_csv, IoError};
use crate::features::Sample;
use knack_core::{Quat, Vec3};
use nalgebra::Quaternion;
use std::path::Path;

const COLUMNS: [&str; 8] = ["t", "x", "y", "z", "qw", "qx", "qy", "qz"];

pub fn read_trajectory_csv(file: &Path) -> Result<Vec<Sample>, IoError> {
    let invalid = |line: u64, what: String| IoError::Invalid {
        file: file.to_path_buf(),
        line,
        what,
    };
    let (mut reader, header) = open_csv(file)?;
    if header.iter().take(8).ne(COLUMNS) {
        return Err(invalid(
            1,
            format!("header must start with {}", COLUMNS.join(",")),
        ));
    }
    let mut out: Vec<Sample> = Vec::new();
    for record in reader.records() {
        let record =
            record.map_err(|e| invalid(e.position().map_or(0, |p| p.line()), e.to_string()))?;
        let line = record.position().map_or(0, |p| p.line());
        let v = finite_columns(file, line, COLUMNS, record.iter())?;
        if out.last().is_some_and(|s| v[0] <= s.t) {
            return Err(invalid(line, "column 1 (t): time must increase".into()));
        }
        let q = Quaternion::new(v[4], v[5], v[6], v[7]).cast::<f32>();
        if (q.norm() - 1.0).abs() > 1e-3 {
            return Err(invalid(
                line,
                "columns 5-8: quaternion norm is not 1".into(),
            ));
        }
        out.push(Sample {
            t: v[0],
            position: Vec3::new(v[1] as f32, v[2] as f32, v[3] as f32),
            orientation: Quat::new_normalize(q),
        });
    }
    if out.len() < 3 {
        return Err(IoError::Unusable {
            file: file.to_path_buf(),
            what: "fewer than 3 samples".into(),
        });
    }
    Ok(out)
}
