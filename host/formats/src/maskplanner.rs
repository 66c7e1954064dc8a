//! MaskPlanner / PaintNet `trajectory.txt`: `X;Y;Z;A;B;C;strokeId` per line, millimetres and
//! Euler degrees, spray direction R·[1,0,0] with R = from_euler('yzx', [B, C, A]) (scipy's
//! lower-case, extrinsic convention: about fixed y by B, then z by C, then x by A, so
//! R = Rx(A) Rz(C) Ry(B)).
//!
//! knack's tool frame has +Z as the spray direction, so the imported orientation is R·P with P
//! the cyclic permutation taking z to x: tool +Z = R·[1,0,0] (spray), tool +X = R·[0,1,0],
//! tool +Y = R·[0,0,1].

use crate::text::quoted;
use crate::trajectory_csv::finite_columns;
use crate::{FileError, PlannedWaypoint};
use knack_core::{Proximity, Quat, Vec3};
use nalgebra::{Matrix3, Rotation3, Vector3};
use std::path::Path;

const COLUMNS: [&str; 7] = ["X", "Y", "Z", "A", "B", "C", "strokeId"];

fn rotation(a: f64, b: f64, c: f64) -> Matrix3<f64> {
    let (a, b, c) = (a.to_radians(), b.to_radians(), c.to_radians());
    let rx = Rotation3::from_axis_angle(&Vector3::x_axis(), a);
    let ry = Rotation3::from_axis_angle(&Vector3::y_axis(), b);
    let rz = Rotation3::from_axis_angle(&Vector3::z_axis(), c);
    (rx * rz * ry).into_inner()
}

/// Largest coordinate accepted, metres (the controller's own bound).
const MAX_COORDINATE_M: f64 = knack_core::MAX_COORDINATE_M as f64;

/// Reads a MaskPlanner trajectory as planned waypoints (metres, unsegmented). A first line
/// `X;Y;Z;A;B;C;strokeId`, as PaintNet's own writer puts there, is skipped.
pub fn read_maskplanner(file: &Path) -> Result<Vec<PlannedWaypoint>, FileError> {
    let text = crate::text::read_regular(file)?;
    let p = Matrix3::new(0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0);
    let mut out = Vec::new();
    for (line, row) in crate::text::lines_of(&text) {
        let invalid = |what: String| FileError::invalid(file, line, what);
        if row.trim_ascii().is_empty() || (line == 1 && is_header(row)) {
            continue;
        }
        let count = crate::text::fields(row, b';').count();
        if count != COLUMNS.len() {
            return Err(invalid(format!(
                "expected 7 fields X;Y;Z;A;B;C;strokeId, found {count}"
            )));
        }
        let v = finite_columns(row, b';', COLUMNS).map_err(invalid)?;
        let stroke = v[6];
        if stroke < 0.0 || stroke > f64::from(u16::MAX) || stroke.fract() != 0.0 {
            let cell = crate::text::fields(row, b';').nth(6).unwrap_or_default();
            return Err(invalid(format!(
                "column 7 (strokeId): expected an integer 0..=65535, found {}",
                quoted(cell)
            )));
        }
        let metres = [v[0], v[1], v[2]].map(|mm| mm / 1000.0);
        if let Some(k) = metres.iter().position(|m| m.abs() > MAX_COORDINATE_M) {
            return Err(invalid(format!(
                "column {} ({}): {} mm is more than {MAX_COORDINATE_M} m from the origin",
                k + 1,
                COLUMNS[k],
                v[k]
            )));
        }
        let r = rotation(v[3], v[4], v[5]) * p;
        let q = Quat::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r.cast::<f32>()));
        out.push(PlannedWaypoint {
            position: Vec3::new(metres[0] as f32, metres[1] as f32, metres[2] as f32),
            orientation: q,
            stroke: stroke as u16,
            segment: None,
            proximity: Proximity::NONE,
        });
    }
    if out.is_empty() {
        return Err(FileError::unusable(file, "no waypoints"));
    }
    Ok(out)
}

fn is_header(row: &[u8]) -> bool {
    crate::text::fields(row, b';').eq(COLUMNS.iter().map(|c| c.as_bytes()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_spray_direction_is_r_times_x_and_units_are_metres() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("trajectory.txt");
        // B = -90 about y turns x into +z... and A, C add roll and yaw.
        std::fs::write(
            &file,
            "100;200;300;0;-90;0;0\n110;200;300;30;20;10;0\n120;200;300;0;0;90;1\n",
        )
        .unwrap();
        let w = read_maskplanner(&file).unwrap();
        assert_eq!(w.len(), 3);
        assert!((w[0].position - Vec3::new(0.1, 0.2, 0.3)).norm() < 1e-6);
        assert_eq!(w[2].stroke, 1);
        for (row, (a, b, c)) in
            w.iter()
                .zip([(0.0, -90.0, 0.0), (30.0, 20.0, 10.0), (0.0, 0.0, 90.0)])
        {
            let spray = rotation(a, b, c) * Vector3::x();
            let z = row.orientation * Vec3::z();
            assert!(
                (z.cast::<f64>() - spray).norm() < 1e-5,
                "{z:?} vs {spray:?}"
            );
        }
        // Extrinsic y(B) then z(C): B = -90 sends x to +z.
        assert!((w[0].orientation * Vec3::z() - Vec3::z()).norm() < 1e-5);
    }

    #[test]
    fn malformed_lines_are_named() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("t.txt");
        std::fs::write(&file, "X;Y;Z;A;B;C;strokeId\n1;2;3;0;0;0;0\n").unwrap();
        assert_eq!(
            read_maskplanner(&file).unwrap().len(),
            1,
            "the header is skipped"
        );
        std::fs::write(&file, "1;2;3;0;0;0;0\n1;2;x;0;0;0;0\n").unwrap();
        let e = read_maskplanner(&file).unwrap_err().to_string();
        assert!(
            e.ends_with("t.txt:2: column 3 (Z): expected a finite number, found \"x\""),
            "{e}"
        );
        std::fs::write(&file, "1;2;3;0;0;0\n").unwrap();
        assert!(read_maskplanner(&file)
            .unwrap_err()
            .to_string()
            .contains(":1: expected 7 fields"));
        std::fs::write(&file, "1e300;2;3;0;0;0;0\n").unwrap();
        let e = read_maskplanner(&file).unwrap_err().to_string();
        assert!(
            e.contains(":1: column 1 (X)") && e.contains("from the origin"),
            "{e}"
        );
    }
}
