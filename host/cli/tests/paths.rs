//! Paths as robot programs and CAD tools give them, through the `knack` binary: sparse corner
//! points, millimetres, duplicates, stroke order and capacity, the same for every command.

use std::path::Path;
use std::process::{Command, Output};

fn knack(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_knack"))
        .args(args)
        .output()
        .expect("knack runs")
}

fn write(dir: &Path, name: &str, text: &str) -> String {
    let file = dir.join(name);
    std::fs::write(&file, text).unwrap();
    file.to_string_lossy().into_owned()
}

fn stderr(run: &Output) -> String {
    String::from_utf8_lossy(&run.stderr).into_owned()
}

const HEADER: &str = "x,y,z,qw,qx,qy,qz,stroke";

/// A path CSV of `(x, y, stroke)` rows at z = `z`, tool pointing down.
fn path_csv(rows: &[(f64, f64, u16)], z: f64) -> String {
    let mut text = format!("{HEADER}\n");
    for (x, y, stroke) in rows {
        text.push_str(&format!("{x},{y},{z},0,1,0,0,{stroke}\n"));
    }
    text
}

/// A raster as a MoveL program gives it: its six corner points only, three passes of 0.2 m
/// joined by two hairpins of pitch 40 mm, scaled by `unit` (1: metres, 1000: millimetres).
fn move_l_raster(unit: f64) -> String {
    let corners = [
        (0.0, 0.0),
        (0.2, 0.0),
        (0.2, 0.04),
        (0.0, 0.04),
        (0.0, 0.08),
        (0.2, 0.08),
    ];
    let rows: Vec<(f64, f64, u16)> = corners
        .iter()
        .map(|(x, y)| (x * unit, y * unit, 0))
        .collect();
    path_csv(&rows, 0.15 * unit)
}

/// The tagged rows `knack segment` wrote: (x, y, class).
fn tagged_rows(file: &Path) -> Vec<(f32, f32, String)> {
    let text = std::fs::read_to_string(file).unwrap();
    text.lines()
        .skip(1)
        .map(|l| {
            let c: Vec<&str> = l.split(',').collect();
            (
                c[0].parse().unwrap(),
                c[1].parse().unwrap(),
                c[8].to_owned(),
            )
        })
        .collect()
}

#[test]
fn a_raster_given_by_its_corner_points_segments_with_corners_at_its_bends() {
    // Invariant: a path given by its corner points is resampled to 2 mm (with a notice), so
    // the corner rules find its four bends: corners within 14 mm of a bend, straight far away.
    let dir = tempfile::tempdir().unwrap();
    let path = write(dir.path(), "movel.csv", &move_l_raster(1.0));
    let out = dir.path().join("tagged.csv");
    let run = knack(&["segment", "--path", &path, "--out", out.to_str().unwrap()]);
    assert!(run.status.success(), "{}", stderr(&run));
    let err = stderr(&run);
    assert!(
        err.contains(
            "segment: notice: resampled 5 sparse steps: 341 waypoints from 6 (spacing ≤ 2 mm)"
        ),
        "{err}"
    );
    let rows = tagged_rows(&out);
    assert_eq!(rows.len(), 341);
    let bends = [(0.2, 0.0), (0.2, 0.04), (0.0, 0.04), (0.0, 0.08)];
    let to_bend = |x: f32, y: f32| {
        bends
            .iter()
            .map(|(bx, by)| (x - bx).abs() + (y - by).abs())
            .fold(f32::INFINITY, f32::min)
    };
    let corners = rows.iter().filter(|r| r.2 == "corner").count();
    assert!(corners >= 4 * 8, "{corners} corners: {err}");
    for (x, y, class) in &rows {
        let d = to_bend(*x, *y);
        if d > 0.03 {
            assert_eq!(class, "straight", "({x}, {y}) is {d} m from a bend");
        }
        if d < 0.004 {
            assert_eq!(class, "corner", "({x}, {y}) is at a bend");
        }
    }
}

#[test]
fn millimetres_are_refused_with_the_hint_and_run_when_declared() {
    // Invariant: a path whose numbers look like millimetres is refused by every command with
    // the hint to pass --units mm; declared, it is metres to every command: it segments with
    // corners and simulates to its end (in metres).
    let dir = tempfile::tempdir().unwrap();
    let path = write(dir.path(), "mm.csv", &move_l_raster(1000.0));
    let traj = dir.path().join("traj.csv");
    let traj = traj.to_str().unwrap();
    for command in ["segment", "simulate"] {
        let run = knack(&[command, "--path", &path, "--out", traj]);
        let err = stderr(&run);
        assert!(!run.status.success(), "{command}: {err}");
        assert!(
            err.contains("mm.csv: the numbers look like millimetres"),
            "{err}"
        );
        assert!(err.contains("pass --units mm"), "{err}");
        assert_eq!(err.lines().count(), 1, "{err}");
    }
    let out = dir.path().join("tagged.csv");
    let run = knack(&[
        "segment",
        "--path",
        &path,
        "--units",
        "mm",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(run.status.success(), "{}", stderr(&run));
    let rows = tagged_rows(&out);
    assert_eq!(rows.len(), 341);
    assert!(rows.iter().any(|r| r.2 == "corner"));
    assert!(
        rows.iter().all(|r| r.0 <= 0.2 + 1e-6 && r.1 <= 0.08 + 1e-6),
        "metres"
    );
    let run = knack(&["simulate", "--path", &path, "--units", "mm", "--out", traj]);
    assert!(run.status.success(), "{}", stderr(&run));
    let text = std::fs::read_to_string(traj).unwrap();
    let last: Vec<f32> = text
        .lines()
        .last()
        .unwrap()
        .split(',')
        .take(3)
        .map(|c| c.parse().unwrap())
        .collect();
    assert!(
        (last[1] - 0.2).abs() < 1e-3 && (last[2] - 0.08).abs() < 1e-3,
        "ends at the raster's last point: {last:?}"
    );
    assert!(text.contains(",corner,"));
}

#[test]
fn a_duplicate_is_dropped_with_a_notice_naming_its_line() {
    // Invariant: a waypoint repeated in its stroke is dropped, not refused, by segment and
    // simulate alike; the notice gives the count and the file line of the first (line 5 here:
    // the header and a blank line before it count).
    let dir = tempfile::tempdir().unwrap();
    let mut rows: Vec<(f64, f64, u16)> = (0..=100).map(|i| (i as f64 * 0.002, 0.0, 0)).collect();
    rows.insert(1, rows[1]);
    let text = path_csv(&rows, 0.15).replacen('\n', "\n\n", 1);
    let path = write(dir.path(), "dup.csv", &text);
    let out = dir.path().join("tagged.csv");
    let run = knack(&["segment", "--path", &path, "--out", out.to_str().unwrap()]);
    let err = stderr(&run);
    assert!(run.status.success(), "{err}");
    assert!(
        err.contains("segment: notice: dropped 1 duplicate waypoint") && err.contains("dup.csv:5"),
        "{err}"
    );
    assert_eq!(tagged_rows(&out).len(), 101);
    let traj = dir.path().join("traj.csv");
    let run = knack(&["simulate", "--path", &path, "--out", traj.to_str().unwrap()]);
    let err = stderr(&run);
    assert!(run.status.success(), "{err}");
    assert!(
        err.contains("simulate: notice: dropped 1 duplicate waypoint"),
        "{err}"
    );
}

#[test]
fn decreasing_stroke_ids_are_refused_by_segment_as_by_simulate() {
    // Invariant: what simulate refuses, segment refuses, with the same file line and words.
    let dir = tempfile::tempdir().unwrap();
    let rows = [
        (0.0, 0.0, 1),
        (0.002, 0.0, 1),
        (0.1, 0.1, 0),
        (0.102, 0.1, 0),
    ];
    let path = write(dir.path(), "order.csv", &path_csv(&rows, 0.15));
    let out = dir.path().join("out.csv");
    let mut errors = Vec::new();
    for command in ["segment", "simulate"] {
        let run = knack(&[command, "--path", &path, "--out", out.to_str().unwrap()]);
        let err = stderr(&run);
        assert!(!run.status.success(), "{command}: {err}");
        assert!(
            err.contains("order.csv:4: waypoint 2: stroke id is lower"),
            "{err}"
        );
        assert_eq!(err.lines().count(), 1, "{err}");
        errors.push(err);
        assert!(!out.exists(), "{command} wrote nothing");
    }
    assert_eq!(errors[0], errors[1]);
}

#[test]
fn a_path_too_long_for_the_controller_names_its_capacity() {
    // Invariant: no command takes a path over the controller's 16384 waypoints; the refusal
    // names the capacity, and, when resampling made it too long, says so with its length.
    let dir = tempfile::tempdir().unwrap();
    let sparse = write(
        dir.path(),
        "long.csv",
        &path_csv(&[(0.0, 0.0, 0), (40.0, 0.0, 0)], 0.15),
    );
    for command in ["segment", "simulate"] {
        let run = knack(&[command, "--path", &sparse, "--out", "-"]);
        let err = stderr(&run);
        assert!(!run.status.success(), "{err}");
        assert!(err.contains("16384 waypoints"), "{err}");
        assert!(
            err.contains("resampling its 2 waypoints") && err.contains("40.00 m"),
            "{err}"
        );
    }
    let rows: Vec<(f64, f64, u16)> = (0..16_385).map(|i| (i as f64 * 0.001, 0.0, 0)).collect();
    let text = path_csv(&rows, 0.15)
        .replace(",0\n", ",0,straight\n")
        .replacen(HEADER, &format!("{HEADER},segment"), 1);
    let tagged = write(dir.path(), "many.csv", &text);
    let run = knack(&["simulate", "--path", &tagged, "--out", "-"]);
    let err = stderr(&run);
    assert!(!run.status.success(), "{err}");
    assert!(
        err.contains("the path has 16385 waypoints") && err.contains("(16384 waypoints)"),
        "{err}"
    );
}
