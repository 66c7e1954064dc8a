//! The `knack` binary on real files: good input runs, bad input is refused with the file, line
//! and column named, and nothing is written.

mod common;

use common::l_path_csv;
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

const RULES: &str = r#"{"rules":[{"kind":"velocity_scale","target":"straight","value":2.0},
                     {"kind":"orientation_offset","target":"corner","value":-0.3}]}"#;

#[test]
fn simulate_writes_a_trajectory_that_follows_the_rules() {
    let dir = tempfile::tempdir().unwrap();
    let path = l_path_csv(dir.path());
    let rules = write(dir.path(), "rules.json", RULES);
    let out = dir.path().join("traj.csv");
    let run = knack(&[
        "simulate",
        "--path",
        &path,
        "--rules",
        &rules,
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let text = std::fs::read_to_string(&out).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next(),
        Some("t,x,y,z,qw,qx,qy,qz,vx,vy,vz,speed,segment,stroke")
    );
    let rows: Vec<Vec<String>> = lines
        .map(|l| l.split(',').map(str::to_owned).collect())
        .collect();
    let straight: Vec<f32> = rows
        .iter()
        .filter(|r| {
            r[12] == "straight"
                && r[1].parse::<f32>().unwrap() > 0.05
                && r[1].parse::<f32>().unwrap() < 0.15
        })
        .map(|r| r[11].parse().unwrap())
        .collect();
    let mean = straight.iter().sum::<f32>() / straight.len() as f32;
    assert!(
        (mean - 0.08).abs() < 0.08 * 0.03,
        "straight speed {mean}, expected 2 x 0.04"
    );
    let last = rows.last().unwrap();
    assert!(
        (last[1].parse::<f32>().unwrap() - 0.2).abs() < 0.001
            && (last[2].parse::<f32>().unwrap() - 0.2).abs() < 0.001
    );
}

#[test]
fn bad_input_is_named_and_nothing_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let path = l_path_csv(dir.path());
    let rules = write(dir.path(), "rules.json", RULES);
    let out = dir.path().join("traj.csv");
    let out = out.to_str().unwrap();
    let cases = [
        (path.clone(), write(dir.path(), "r1.json", r#"{"rules":[{"kind":"velocity_scale","target":"straight","value":4}]}"#), "rule 0 (velocity_scale): value 4 is outside 0.1..=3"),
        (path.clone(), write(dir.path(), "r2.json", r#"{"rules":[{"kind":"tilt","target":"straight","value":0.1}]}"#), "r2.json:1: column"),
        (path.clone(), write(dir.path(), "r3.json", r#"{"rules":[{"kind":"orientation_offset","target":"corner","value":0.1}"#), "r3.json:1: column"),
        (path.clone(), write(dir.path(), "r4.json", r#"{"rules":[{"kind":"orientation_offset","target":"straight","value":0.6},{"kind":"orientation_offset","target":"straight","value":0.6}]}"#), "rule 1 (orientation_offset): rule 0 already acts on straight"),
        (path.clone(), write(dir.path(), "r5.json", r#"{"rules":[{"kind":"velocity_scale","target":"straight","value":2,"valeu":0.5}]}"#), "unknown field `valeu`"),
        (write(dir.path(), "p1.csv", "x,y,z,qw,qx,qy,qz,stroke,segment\n0,0,0,1,0,0,0,0,straight\n0.1,0,nan,1,0,0,0,0,straight\n"), rules.clone(), "p1.csv:3: column 3 (z): nan is not finite"),
        (write(dir.path(), "p2.csv", "x,y,z,qw,qx,qy,qz,stroke,segment\n0,0,0,1,0,0,0,0,straight\n0.1,0,0,1,0,0,0,0,bend\n"), rules.clone(), "p2.csv:3: column 9 (segment): expected straight or corner"),
        (write(dir.path(), "p3.csv", "x,y,z,qw,qx,qy,qz\n0,0,0,1,0,0,0\n"), rules.clone(), "p3.csv:1: header must be"),
        (write(dir.path(), "p4.csv", "x,y,z,qw,qx,qy,qz,stroke,segment\n0,0,0,1,0,0,0,0,straight\n0.1,0,0,2,0,0,0,0,straight\n"), rules.clone(), "p4.csv:3: columns 4-7: quaternion norm 2 is not 1"),
        (write(dir.path(), "p5.csv", "x,y,z,qw,qx,qy,qz,stroke,segment\n0,0,0,1,0,0,0,1,straight\n0.1,0,0,1,0,0,0,0,straight\n"), rules.clone(), "p5.csv:3: waypoint 1: stroke id is lower"),
    ];
    for (p, r, expected) in cases {
        let run = knack(&["simulate", "--path", &p, "--rules", &r, "--out", out]);
        let err = String::from_utf8_lossy(&run.stderr);
        assert!(!run.status.success(), "{p} {r} should fail");
        assert!(err.contains(expected), "expected {expected:?} in {err:?}");
        assert_eq!(err.lines().count(), 1, "one-line reason: {err}");
        assert!(!Path::new(out).exists(), "nothing written for {expected}");
    }
    let leftovers: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().contains(".tmp-"))
        .collect();
    assert!(leftovers.is_empty());
}

#[test]
fn segment_tags_an_untagged_path_and_simulate_segments_by_itself() {
    let dir = tempfile::tempdir().unwrap();
    let tagged = l_path_csv(dir.path());
    // Drop the segment column.
    let text: String = std::fs::read_to_string(&tagged)
        .unwrap()
        .lines()
        .map(|l| l.rsplit_once(',').unwrap().0.to_owned() + "\n")
        .collect();
    let plain = write(dir.path(), "plain.csv", &text);
    let out = dir.path().join("tagged.csv");
    let run = knack(&["segment", "--path", &plain, "--out", out.to_str().unwrap()]);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let rows: Vec<String> = std::fs::read_to_string(&out)
        .unwrap()
        .lines()
        .skip(1)
        .map(str::to_owned)
        .collect();
    assert_eq!(rows.len(), 201);
    let corners: Vec<usize> = (0..rows.len())
        .filter(|&i| rows[i].ends_with(",corner"))
        .collect();
    // Corners within 14 mm (7 waypoints) of the bend, give or take the 8 mm half-width of
    // the direction estimate; the bend itself and its neighbours always.
    assert!(
        (97..=103).all(|i| corners.contains(&i)) && corners.iter().all(|&i| i.abs_diff(100) <= 11),
        "{corners:?}"
    );
    let rules = write(dir.path(), "rules.json", RULES);
    let traj = dir.path().join("traj.csv");
    let run = knack(&[
        "simulate",
        "--path",
        &plain,
        "--rules",
        &rules,
        "--out",
        traj.to_str().unwrap(),
    ]);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    assert!(std::fs::read_to_string(&traj).unwrap().contains(",corner,"));
}

#[test]
fn numbers_out_of_reach_are_refused_by_name_not_carried_through() {
    // Invariant: a demonstration coordinate or a mesh vertex beyond ±1000 m, a demonstration
    // time beyond 1e9 s, or a wait no Duration holds is refused with a one-line reason naming
    // what is wrong; nothing panics and no rules come out.
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let model = concat!(env!("CARGO_MANIFEST_DIR"), "/../../models/lshape.onnx");
    let triangle = write(d, "part.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    let far_part = write(d, "far.obj", "v 0 0 0\nv 1e30 0 0\nv 0 1 0\nf 1 2 3\n");
    let header = "t,x,y,z,qw,qx,qy,qz\n";
    let rows = |x: &str, t: &str| {
        format!(
            "{header}0,0,0,0,1,0,0,0\n{t},{x},0,0,1,0,0,0\n2,0.2,0,0,1,0,0,0\n3,0.3,0,0,1,0,0,0\n"
        )
    };
    let good = write(d, "good.csv", &rows("0.1", "1"));
    let far = write(d, "far.csv", &rows("1e30", "1"));
    let late = write(
        d,
        "late.csv",
        &format!("{header}0,0,0,0,1,0,0,0\n1,0.1,0,0,1,0,0,0\n2e12,0.2,0,0,1,0,0,0\n"),
    );
    let cases: [(Vec<&str>, &str); 4] = [
        (
            vec![
                "infer", "--model", model, "--traj", &far, "--cad", &triangle,
            ],
            "far.csv: sample 2: a coordinate beyond ±1000 m",
        ),
        (
            vec![
                "infer", "--model", model, "--traj", &late, "--cad", &triangle,
            ],
            "late.csv: sample 3: more than 1e9 s after the first sample",
        ),
        (
            vec![
                "infer", "--model", model, "--traj", &good, "--cad", &far_part,
            ],
            "far.obj: vertex 2: a coordinate beyond ±1000 m",
        ),
        (
            vec![
                "host",
                "--model",
                model,
                "--demo",
                &good,
                "--demo-cad",
                &triangle,
                "--path",
                &good,
                "--service",
                "x",
                "--timeout",
                "1e300",
            ],
            "longer than the longest wait",
        ),
    ];
    for (args, expected) in cases {
        let run = knack(&args);
        let err = String::from_utf8_lossy(&run.stderr);
        assert!(!run.status.success(), "{args:?} should fail");
        assert!(err.contains(expected), "expected {expected:?} in {err:?}");
        assert!(!err.contains("panicked"), "{err}");
        assert!(
            run.stdout.is_empty(),
            "no rules: {}",
            String::from_utf8_lossy(&run.stdout)
        );
    }
}

#[test]
fn a_reader_that_goes_away_ends_a_command_quietly() {
    // Invariant: when standard output's reader has gone (`knack … | head`), a command ends
    // without a panic or an error message, with status 0 or 141 (SIGPIPE's).
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let p = |f: &str| d.join(f).display().to_string();
    let workpiece = knack(&[
        "workpiece",
        "--family",
        "lshape",
        "--seed",
        "0",
        "--out",
        &p("l"),
    ]);
    assert!(workpiece.status.success());
    let model = concat!(env!("CARGO_MANIFEST_DIR"), "/../../models/lshape.onnx");
    let rules = write(d, "rules.json", RULES);
    let demo = knack(&[
        "simulate",
        "--path",
        &p("l/path.csv"),
        "--rules",
        &rules,
        "--out",
        &p("demo.csv"),
    ]);
    assert!(demo.status.success());
    let commands: [Vec<String>; 3] = [
        ["simulate", "--path", &p("l/path.csv"), "--out", "-"]
            .map(String::from)
            .to_vec(),
        [
            "infer",
            "--model",
            model,
            "--traj",
            &p("demo.csv"),
            "--cad",
            &p("l/part.obj"),
        ]
        .map(String::from)
        .to_vec(),
        ["segment", "--path", &p("l/path.csv"), "--out", "-"]
            .map(String::from)
            .to_vec(),
    ];
    for args in commands {
        let mut child = Command::new(env!("CARGO_BIN_EXE_knack"))
            .args(&args)
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        drop(child.stdout.take());
        let out = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        let code = out.status.code();
        assert!(
            code == Some(0) || code == Some(141),
            "{args:?}: {:?} {err}",
            out.status
        );
        assert!(
            !err.contains("panicked") && !err.contains("Broken pipe"),
            "{args:?}: {err}"
        );
    }
}

#[test]
fn a_set_generated_onto_a_mount_point_is_made_inside_it_and_replaced_whole() {
    // Invariant: `generate --out DIR` where DIR is a mount point (a rename cannot move it, so
    // the set is made inside it) replaces the set's four files, keeps the user's other files
    // and leaves nothing hidden in DIR. The mount is a tmpfs in a private mount namespace
    // (`unshare -rm`), so the test touches nothing outside its own folder.
    let root = tempfile::tempdir().unwrap();
    let mnt = root.path().join("mnt");
    std::fs::create_dir(&mnt).unwrap();
    let script = format!(
        "set -e; mount -t tmpfs knack-test '{m}'; echo '{{\"old\": true}}' > '{m}/manifest.json'; \
         echo mine > '{m}/notes.txt'; '{knack}' generate --family lshape --count 6 --demos-per-object 2 --seed 3 --out '{m}'; \
         echo LISTING; ls -A '{m}'; echo FAMILY; grep -c '\"family\": \"lshape\"' '{m}/manifest.json'; cat '{m}/notes.txt'",
        m = mnt.display(),
        knack = env!("CARGO_BIN_EXE_knack"),
    );
    let out = Command::new("unshare")
        .args(["-rm", "sh", "-c", &script])
        .output()
        .expect("run unshare (util-linux)");
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{text}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let listing: Vec<&str> = text
        .split("LISTING\n")
        .nth(1)
        .and_then(|t| t.split("FAMILY\n").next())
        .unwrap_or_default()
        .lines()
        .collect();
    assert_eq!(
        listing,
        [
            "manifest.json",
            "notes.txt",
            "test.npz",
            "train.npz",
            "val.npz"
        ],
        "{text}"
    );
    assert!(text.ends_with("FAMILY\n1\nmine\n"), "{text}");
    assert_eq!(
        std::fs::read_dir(&mnt).unwrap().count(),
        0,
        "the mount was private"
    );
}

/// A PaintNet object folder as the data set lays it out: `NAME.obj` in millimetres, its
/// normalised copy `NAME_norm.obj`, and `trajectory.txt` with PaintNet's header line: an L of
/// two 100 mm legs at 1 mm spacing, 150 mm above a 300 × 300 mm plate, spraying down.
fn paintnet_object(dir: &Path) -> std::path::PathBuf {
    let object = dir.join("cuboid_0007");
    std::fs::create_dir_all(&object).unwrap();
    let plate = "v 0 0 0\nv 300 0 0\nv 300 300 0\nv 0 300 0\nf 1 2 3\nf 1 3 4\n";
    std::fs::write(object.join("cuboid_0007.obj"), plate).unwrap();
    std::fs::write(
        object.join("cuboid_0007_norm.obj"),
        "v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 3\n",
    )
    .unwrap();
    let mut rows = vec!["X;Y;Z;A;B;C;strokeId".to_string()];
    for i in 0..=100 {
        rows.push(format!("{};50;150;0;90;0;0", 50 + i));
    }
    for i in 1..=100 {
        rows.push(format!("150;{};150;0;90;0;0", 50 + i));
    }
    std::fs::write(object.join("trajectory.txt"), rows.join("\n") + "\n").unwrap();
    object
}

#[test]
fn a_paintnet_object_folder_imports_as_a_part_in_metres_and_segmented() {
    // Invariant: `import-maskplanner DIR` reads PaintNet's layout as it is (header line, the
    // object's mesh beside its `_norm` copy), writes part.obj in metres and path.csv; with
    // `--segment` every waypoint is tagged and the L's bend is a corner. A folder with two
    // candidate meshes, or without its trajectory, is refused by name and nothing is written.
    let dir = tempfile::tempdir().unwrap();
    let object = paintnet_object(dir.path());
    let part = dir.path().join("part");
    let out = knack(&[
        "import-maskplanner",
        object.to_str().unwrap(),
        "--out",
        part.to_str().unwrap(),
        "--segment",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let mesh = knack_formats::read_mesh(&part.join("part.obj")).unwrap();
    let reach = mesh
        .vertices
        .iter()
        .flatten()
        .fold(0.0f64, |m, c| m.max(c.abs()));
    assert!((reach - 0.3).abs() < 1e-6, "the plate in metres: {reach}");
    let path = std::fs::read_to_string(part.join("path.csv")).unwrap();
    let mut lines = path.lines();
    assert_eq!(lines.next(), Some("x,y,z,qw,qx,qy,qz,stroke,segment"));
    let rows: Vec<Vec<String>> = lines
        .map(|l| l.split(',').map(String::from).collect())
        .collect();
    assert!(rows.len() >= 100, "{} rows", rows.len());
    let corner = |x: f64, y: f64| {
        rows.iter().any(|r| {
            let (rx, ry): (f64, f64) = (r[0].parse().unwrap(), r[1].parse().unwrap());
            (rx - x).abs() < 0.003 && (ry - y).abs() < 0.003 && r[8] == "corner"
        })
    };
    assert!(corner(0.15, 0.05), "the bend is a corner");
    assert!(!corner(0.07, 0.05), "the first leg's middle is straight");
    let z: f64 = rows[0][2].parse().unwrap();
    assert!((z - 0.15).abs() < 1e-6, "positions in metres: {z}");

    let again = dir.path().join("again");
    let refusal = || {
        let out = knack(&[
            "import-maskplanner",
            object.to_str().unwrap(),
            "--out",
            again.to_str().unwrap(),
        ]);
        assert!(!out.status.success());
        String::from_utf8_lossy(&out.stderr).into_owned()
    };
    std::fs::write(object.join("spare.stl"), "solid x\nendsolid x\n").unwrap();
    let text = refusal();
    assert!(
        text.contains("more than one mesh") && text.contains("spare.stl"),
        "{text}"
    );
    std::fs::remove_file(object.join("trajectory.txt")).unwrap();
    let text = refusal();
    assert!(text.contains("trajectory.txt"), "{text}");
    assert!(!again.exists(), "nothing written");
}

/// Runs `knack` with `args`, which must succeed (its standard error is shown if not).
fn knack_ok(args: &[&str]) {
    let run = knack(args);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
}

/// `knack infer` of the demonstration `traj` on the part `cad` by the shipped L-shape model.
fn infer_lshape(traj: &str, cad: &str) -> Output {
    let model = concat!(env!("CARGO_MANIFEST_DIR"), "/../../models/lshape.onnx");
    knack(&["infer", "--model", model, "--traj", traj, "--cad", cad])
}

/// Columns of a CSV file by name, every row parsed as numbers; a segment class as its code (0
/// straight, 1 corner, 2 none).
fn columns(file: &Path) -> std::collections::HashMap<String, Vec<f64>> {
    let text = std::fs::read_to_string(file).unwrap();
    let mut lines = text.lines();
    let names: Vec<String> = lines
        .next()
        .unwrap()
        .split(',')
        .map(str::to_owned)
        .collect();
    let mut out: std::collections::HashMap<String, Vec<f64>> =
        names.iter().map(|n| (n.clone(), Vec::new())).collect();
    for line in lines {
        for (name, cell) in names.iter().zip(line.split(',')) {
            let class = ["straight", "corner", "none"]
                .iter()
                .position(|&c| c == cell);
            let value = class.map_or_else(|| cell.parse().unwrap(), |c| c as f64);
            out.get_mut(name).unwrap().push(value);
        }
    }
    out
}

/// A window's path comes tagged with its distances to the skeleton's nodes; simulated with a
/// proximity rule on crossings, the tool runs at the rule's factor (×0.5) where the distance the
/// tick read is under the threshold, and exactly as without the rule where it is beyond reach
/// (by more than the settling distance). The trajectory carries the distances it read.
#[test]
fn a_windows_crossings_slow_the_tool_under_a_proximity_rule() {
    let dir = tempfile::tempdir().unwrap();
    let part = dir.path().join("part");
    knack_ok(&[
        "workpiece",
        "--family",
        "window",
        "--seed",
        "3",
        "--out",
        part.to_str().unwrap(),
    ]);
    let path = part.join("path.csv");
    let header = std::fs::read_to_string(&path).unwrap();
    assert!(
        header.starts_with("x,y,z,qw,qx,qy,qz,stroke,edge_distance,crossing_distance\n"),
        "{}",
        header.lines().next().unwrap()
    );
    let near = columns(&path)["crossing_distance"].clone();
    assert!(
        near.iter().any(|&d| d < 0.01),
        "a window's strokes pass its crossings"
    );
    let simulate = |rules: &str, name: &str| {
        let rules = write(dir.path(), &format!("{name}.json"), rules);
        let out = dir.path().join(format!("{name}.csv"));
        knack_ok(&[
            "simulate",
            "--path",
            path.to_str().unwrap(),
            "--rules",
            &rules,
            "--out",
            out.to_str().unwrap(),
        ]);
        columns(&out)
    };
    let base = simulate(r#"{"rules":[]}"#, "none");
    let slow = simulate(
        r#"{"rules":[{"kind":"proximity_scale","target":"crossing","value":0.5,"threshold":0.04}]}"#,
        "crossing",
    );
    let nominal = 0.04;
    let read = &slow["crossing_distance"];
    assert!(
        read.iter().any(|&d| d < 0.04),
        "the trajectory carries the distances read"
    );
    // On straights, settled well inside the reach: 0.5 × nominal; beyond it (by twice the
    // reach) both runs move alike.
    let mean_speed = |run: &std::collections::HashMap<String, Vec<f64>>,
                      keep: &dyn Fn(f64) -> bool| {
        let speeds: Vec<f64> = (0..run["speed"].len())
            .filter(|&i| keep(run["crossing_distance"][i]) && run["segment"][i] == 0.0)
            .map(|i| run["speed"][i])
            .collect();
        assert!(speeds.len() > 1000, "{} samples", speeds.len());
        speeds.iter().sum::<f64>() / speeds.len() as f64
    };
    // (Within 10 mm of a crossing the strokes turn, and the base run slows down too.)
    let band = |d: f64| (0.01..0.025).contains(&d);
    let inside = mean_speed(&slow, &band) / mean_speed(&base, &band);
    assert!(
        (inside - 0.5).abs() < 0.03,
        "{inside} of the speed without the rule near crossings"
    );
    let (far_slow, far_base) = (
        mean_speed(&slow, &|d| d > 0.08 && d.is_finite()),
        mean_speed(&base, &|d| d > 0.08 && d.is_finite()),
    );
    assert!(
        (far_slow / far_base - 1.0).abs() < 0.01,
        "{far_slow} against {far_base} m/s away from crossings"
    );
    assert!(
        (mean_speed(&base, &band) / nominal - 1.0).abs() < 0.03,
        "no rule, no slowing"
    );
}

/// `segment --cad` tags a path from the mesh alone: on parts of every family with bars, drawn
/// at random seeds, each waypoint's distances from the mesh's skeleton are within 3 mm of those
/// `workpiece` tagged from the generator's plan (infinite on both where a part has no node of
/// a type); the plot shows skeleton and distances. A mesh with no skeleton is named.
#[test]
fn segment_with_a_mesh_tags_the_distances_the_plan_gives() {
    let dir = tempfile::tempdir().unwrap();
    let mut seeds = knack_core::Fnv64::new();
    for family in ["lshape", "window", "ushape", "tshape"] {
        for k in 0..2u8 {
            seeds.write(family.as_bytes());
            seeds.write(&[k]);
            let seed = (seeds.finish() % 100_000).to_string();
            let part = dir.path().join(format!("{family}-{seed}"));
            knack_ok(&[
                "workpiece",
                "--family",
                family,
                "--seed",
                &seed,
                "--out",
                part.to_str().unwrap(),
            ]);
            let tagged = part.join("tagged.csv");
            let plot = part.join("segments.png");
            knack_ok(&[
                "segment",
                "--path",
                part.join("path.csv").to_str().unwrap(),
                "--cad",
                part.join("part.obj").to_str().unwrap(),
                "--out",
                tagged.to_str().unwrap(),
                "--plot",
                plot.to_str().unwrap(),
            ]);
            assert!(std::fs::metadata(&plot).unwrap().len() > 10_000);
            let (plan, mesh) = (columns(&part.join("path.csv")), columns(&tagged));
            for name in ["edge_distance", "crossing_distance"] {
                let worst = plan[name]
                    .iter()
                    .zip(&mesh[name])
                    .map(|(a, b)| if a == b { 0.0 } else { (a - b).abs() })
                    .fold(0.0, f64::max);
                assert!(worst <= 0.003, "{family} {seed}: {name} off by {worst} m");
            }
        }
    }
    let tiny = write(
        dir.path(),
        "tiny.obj",
        "v 0 0 0\nv 0.001 0 0\nv 0 0.001 0\nf 1 2 3\n",
    );
    let path = l_path_csv(dir.path());
    let out = knack(&["segment", "--path", &path, "--cad", &tiny, "--out", "-"]);
    assert!(!out.status.success());
    let said = String::from_utf8_lossy(&out.stderr);
    assert!(
        said.contains("tiny.obj: no skeleton") && said.contains("too small"),
        "{said}"
    );
}

/// An L-shape workpiece of `seed` in `dir/l` and its demonstration under [`RULES`], simulated
/// and kept at every 50th tick (20 Hz), in `dir/demo.csv`: the demonstration's file name.
fn lshape_demo(dir: &Path, seed: &str) -> String {
    let p = |name: &str| dir.join(name).to_string_lossy().into_owned();
    lshape_part(dir, seed);
    let rules = write(dir, "rules.json", RULES);
    knack_ok(&[
        "simulate",
        "--path",
        &p("l/path.csv"),
        "--rules",
        &rules,
        "--every",
        "50",
        "--out",
        &p("demo.csv"),
    ]);
    p("demo.csv")
}

/// An L-shape workpiece of `seed` in `dir/l`.
fn lshape_part(dir: &Path, seed: &str) {
    let out = dir.join("l").to_string_lossy().into_owned();
    knack_ok(&[
        "workpiece",
        "--family",
        "lshape",
        "--seed",
        seed,
        "--out",
        &out,
    ]);
}

/// The CSV `text` with each data row's cells rewritten by `edit(row number from 1, cells)`.
fn rewrite_rows(text: &str, mut edit: impl FnMut(usize, &mut [String])) -> String {
    text.lines()
        .enumerate()
        .map(|(i, line)| {
            if i == 0 {
                return format!("{line}\n");
            }
            let mut cells: Vec<String> = line.split(',').map(String::from).collect();
            edit(i, &mut cells);
            format!("{}\n", cells.join(","))
        })
        .collect()
}

#[test]
fn a_noisy_recording_is_told_with_its_noise_and_a_clean_one_is_not() {
    // Invariant: `knack infer` on a demonstration recorded at 20 Hz with Gaussian position
    // noise of σ drawn from 0.3 to 2 mm says on stderr that it took out noise of about σ
    // (within 25 %) and still prints its rules; the same demonstration recorded cleanly at
    // 20 Hz gets no such line.
    use rand::{Rng, SeedableRng};
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let p = |name: &str| d.join(name).to_string_lossy().into_owned();
    let demo = lshape_demo(d, "3");
    let text = std::fs::read_to_string(&demo).unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
    let sigma: f64 = rng.random_range(3e-4..2e-3);
    let noisy = rewrite_rows(&text, |_, cells| {
        for cell in &mut cells[1..4] {
            let (u, v): (f64, f64) = (1.0 - rng.random::<f64>(), rng.random());
            let n = (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos();
            *cell = format!("{}", cell.parse::<f64>().unwrap() + sigma * n);
        }
    });
    let noisy_file = write(d, "noisy.csv", &noisy);
    let infer = |traj: &str| {
        let run = infer_lshape(traj, &p("l/part.obj"));
        assert!(
            run.status.success(),
            "{}",
            String::from_utf8_lossy(&run.stderr)
        );
        assert!(String::from_utf8_lossy(&run.stdout).contains("velocity_scale"));
        String::from_utf8_lossy(&run.stderr).into_owned()
    };
    let clean = infer(&demo);
    assert!(!clean.contains("noise"), "{clean}");
    let told = infer(&noisy_file);
    let mm: f64 = told
        .split("position noise of about ")
        .nth(1)
        .and_then(|rest| rest.split(' ').next())
        .and_then(|x| x.parse().ok())
        .unwrap_or_else(|| panic!("no noise line: {told}"));
    assert!((mm / (sigma * 1e3) - 1.0).abs() < 0.25, "σ {sigma}: {told}");
}

/// The rules of a `knack infer` output as (kind, target, value).
fn inferred_rules(stdout: &[u8]) -> Vec<(String, String, f64)> {
    let json: serde_json::Value = serde_json::from_slice(stdout).unwrap();
    json["rules"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| {
            (
                r["kind"].as_str().unwrap().to_owned(),
                r["target"].as_str().unwrap().to_owned(),
                r["value"].as_f64().unwrap(),
            )
        })
        .collect()
}

#[test]
fn a_tracking_glitch_is_dropped_and_epoch_time_stamps_are_read() {
    // Invariant: a 20 Hz demonstration stamped in epoch seconds, with one sample (anywhere but
    // its ends) thrown 8 to 30 mm off the path in a random direction, gets the clean
    // recording's rules (the same classes, values within 0.02), and a warning naming the
    // sample; the clean one gets no such warning.
    use rand::{Rng, SeedableRng};
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let p = |name: &str| d.join(name).to_string_lossy().into_owned();
    let demo = lshape_demo(d, "5");
    let text = std::fs::read_to_string(&demo).unwrap();
    let rows = text.lines().count() - 1;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(21);
    for _ in 0..3 {
        let thrown = rng.random_range(4..rows - 4);
        let away: [f64; 3] = std::array::from_fn(|_| rng.random_range(-1.0..1.0));
        let norm = away.iter().map(|x| x * x).sum::<f64>().sqrt();
        let offset = rng.random_range(0.008..0.03);
        let glitched = rewrite_rows(&text, |i, cells| {
            cells[0] = format!("{}", cells[0].parse::<f64>().unwrap() + 1.7e9);
            if i == thrown {
                for (cell, a) in cells[1..4].iter_mut().zip(away) {
                    *cell = format!("{}", cell.parse::<f64>().unwrap() + a / norm * offset);
                }
            }
        });
        let run = infer_lshape(&write(d, "glitched.csv", &glitched), &p("l/part.obj"));
        let err = String::from_utf8_lossy(&run.stderr);
        assert!(run.status.success(), "{err}");
        assert!(
            err.contains(&format!("(the first: sample {thrown} at")),
            "sample {thrown}: {err}"
        );
        let clean = infer_lshape(&demo, &p("l/part.obj"));
        assert!(!String::from_utf8_lossy(&clean.stderr).contains("glitch"));
        let (want, got) = (inferred_rules(&clean.stdout), inferred_rules(&run.stdout));
        assert_eq!(want.len(), got.len());
        for (w, g) in want.iter().zip(&got) {
            assert_eq!((&w.0, &w.1), (&g.0, &g.1), "{want:?} {got:?}");
            assert!((w.2 - g.2).abs() <= 0.02, "{want:?} {got:?}");
        }
    }
}

#[test]
fn a_demonstration_that_jumps_kilometres_is_refused_by_name_not_resampled() {
    // Invariant: a demonstration whose samples travel more than knack prepares (1,000 m: here
    // jumps of 0.9, 1.8 and 1.8 km, each coordinate within the readers' ±1,000 m) is refused with
    // its length, instead of being resampled into a million 4 mm samples.
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let p = |name: &str| d.join(name).to_string_lossy().into_owned();
    lshape_part(d, "3");
    let rows: String = [0.0, 900.0, -900.0, 900.0]
        .iter()
        .enumerate()
        .map(|(i, x)| format!("{i},{x},0,0.1,0,0,1,0\n"))
        .collect();
    let traj = write(d, "far.csv", &format!("t,x,y,z,qw,qx,qy,qz\n{rows}"));
    let run = infer_lshape(&traj, &p("l/part.obj"));
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(!run.status.success(), "{err}");
    assert!(
        err.contains("travel 4500 m") && err.contains("1000 m"),
        "{err}"
    );
}

#[test]
fn a_part_in_another_frame_is_told_and_an_unlearnt_proximity_head_is_not_asked() {
    // Invariant: `knack infer` warns when the part cannot be where its demonstration is: moved
    // by 1 to 100 m in a random direction, or its vertices read in millimetres as metres; the
    // part as generated gets no such warning. The general model (its metadata says its
    // training demonstrations had no proximity rule) prints the two class rules only.
    use rand::{Rng, SeedableRng};
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let p = |name: &str| d.join(name).to_string_lossy().into_owned();
    let demo = lshape_demo(d, "5");
    let obj = std::fs::read_to_string(p("l/part.obj")).unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    let distance: f64 = 10f64.powf(rng.random_range(0.0..2.0));
    let direction: [f64; 3] = std::array::from_fn(|_| rng.random_range(-1.0..1.0));
    let norm = direction.iter().map(|x| x * x).sum::<f64>().sqrt();
    let edit = |f: &dyn Fn(usize, f64) -> f64| -> String {
        obj.lines()
            .map(|line| match line.strip_prefix("v ") {
                Some(xyz) => {
                    let v: Vec<String> = xyz
                        .split_whitespace()
                        .enumerate()
                        .map(|(k, x)| format!("{}", f(k, x.parse().unwrap())))
                        .collect();
                    format!("v {}\n", v.join(" "))
                }
                None => format!("{line}\n"),
            })
            .collect()
    };
    let moved = write(
        d,
        "moved.obj",
        &edit(&|k, x| x + distance * direction[k] / norm),
    );
    let millimetres = write(d, "mm.obj", &edit(&|_, x| x * 1e3));
    let told = |cad: &str| {
        let run = infer_lshape(&demo, cad);
        assert!(
            run.status.success(),
            "{}",
            String::from_utf8_lossy(&run.stderr)
        );
        String::from_utf8_lossy(&run.stderr).contains("same frame and units")
    };
    assert!(!told(&p("l/part.obj")));
    assert!(told(&moved), "moved by {distance} m");
    assert!(told(&millimetres));
    let general = concat!(env!("CARGO_MANIFEST_DIR"), "/../../models/general.onnx");
    let run = knack(&[
        "infer",
        "--model",
        general,
        "--traj",
        &demo,
        "--cad",
        &p("l/part.obj"),
    ]);
    assert!(run.status.success());
    let kinds: Vec<String> = inferred_rules(&run.stdout)
        .into_iter()
        .map(|r| r.0)
        .collect();
    assert_eq!(kinds, ["velocity_scale", "orientation_offset"]);
}
