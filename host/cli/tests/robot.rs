//! Robot files through the binaries: the robot given is the robot that runs, a bad file is
//! refused by field and line before any work, its rate checked with its gains, and a
//! demonstration is read in the units and against the robot it is declared with.

use std::path::Path;
use std::process::{Command, Output};

fn run(binary: &str, args: &[&str]) -> Output {
    Command::new(binary)
        .args(args)
        .output()
        .expect("the binary runs")
}

fn knack(args: &[&str]) -> Output {
    run(env!("CARGO_BIN_EXE_knack"), args)
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

fn preset(name: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../robots")
        .join(name)
        .to_string_lossy()
        .into_owned()
}

/// Ticks `knack simulate` reports for `path` with extra arguments.
fn ticks(path: &str, extra: &[&str]) -> u64 {
    let mut args = vec!["simulate", "--path", path, "--out", "/dev/null"];
    args.extend(extra);
    let out = knack(&args);
    assert!(out.status.success(), "{}", stderr(&out));
    let text = stderr(&out);
    let line = text
        .lines()
        .find(|l| l.contains(" ticks,"))
        .unwrap_or_default();
    line.split_whitespace()
        .nth(1)
        .and_then(|t| t.parse().ok())
        .unwrap_or_else(|| panic!("no tick count in {text}"))
}

#[test]
fn the_paint_line_robot_runs_a_path_several_times_faster_than_the_default() {
    // Invariant: --robot changes the robot that runs (0.5 against 0.04 m/s nominal), and the
    // default file is the default robot exactly.
    let dir = tempfile::tempdir().unwrap();
    let out = knack(
        &["workpiece", "--family", "lshape", "--seed", "2", "--out"]
            .iter()
            .copied()
            .chain([dir.path().to_str().unwrap()])
            .collect::<Vec<_>>(),
    );
    assert!(out.status.success(), "{}", stderr(&out));
    let path = dir.path().join("path.csv");
    let path = path.to_str().unwrap();
    let default = ticks(path, &[]);
    assert_eq!(ticks(path, &["--robot", &preset("default.toml")]), default);
    let paint = ticks(path, &["--robot", &preset("paint-line.toml")]);
    assert!(
        paint * 4 < default,
        "paint-line {paint} ticks, default {default}"
    );
}

#[test]
fn a_bad_robot_file_is_refused_by_field_and_line_in_every_command() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.toml");
    std::fs::write(&bad, "rate_hz = 1000\n\n[body]\nmas = 5.0\n").unwrap();
    let bad = bad.to_str().unwrap();
    let out = knack(
        &[
            "generate", "--family", "lshape", "--count", "30", "--robot", bad, "--out",
        ]
        .iter()
        .copied()
        .chain([dir.path().join("data").to_str().unwrap()])
        .collect::<Vec<_>>(),
    );
    assert!(!out.status.success());
    assert!(
        stderr(&out).contains("bad.toml:4: unknown field `mas`"),
        "{}",
        stderr(&out)
    );
    assert!(!dir.path().join("data").exists(), "nothing written");
    let lean = Path::new(env!("CARGO_BIN_EXE_knack")).with_file_name("knack-controller");
    let out = run(
        lean.to_str().unwrap(),
        &["--service", "robot-test", "--robot", bad],
    );
    assert!(!out.status.success());
    assert!(
        stderr(&out).contains("unknown field `mas`"),
        "{}",
        stderr(&out)
    );
}

#[test]
fn a_rate_too_low_for_the_robot_names_the_stiff_mode() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("p.csv");
    std::fs::write(
        &path,
        "x,y,z,qw,qx,qy,qz,stroke\n0,0,0,0,1,0,0,0\n0.1,0,0,0,1,0,0,0\n",
    )
    .unwrap();
    let slow = dir.path().join("slow.toml");
    let paint_line = std::fs::read_to_string(preset("paint-line.toml")).unwrap();
    std::fs::write(&slow, paint_line.replace("rate_hz = 1000", "rate_hz = 20")).unwrap();
    let out = knack(&[
        "simulate",
        "--path",
        path.to_str().unwrap(),
        "--robot",
        slow.to_str().unwrap(),
    ]);
    assert!(!out.status.success());
    let text = stderr(&out);
    assert!(
        text.contains("slow.toml") && text.contains("too stiff for rate_hz"),
        "{text}"
    );
}

/// The trajectory CSV `text` with its positions (columns 2-4) or times (column 1) scaled.
fn scaled(text: &str, columns: std::ops::Range<usize>, factor: f64) -> String {
    let mut lines = text.lines();
    let mut out = format!("{}\n", lines.next().unwrap());
    for line in lines {
        let fields: Vec<String> = line
            .split(',')
            .enumerate()
            .map(|(i, f)| match f.parse::<f64>() {
                Ok(x) if columns.contains(&i) => format!("{}", x * factor),
                _ => f.to_string(),
            })
            .collect();
        out += &fields.join(",");
        out.push('\n');
    }
    out
}

#[test]
fn a_demonstration_is_read_in_its_declared_units_with_a_hint_when_they_look_wrong() {
    // Invariant: the same demonstration written in millimetres or milliseconds gives the same
    // rules once its unit is declared; undeclared, it gets a warning naming both speeds and
    // the unit that would explain them, and the rules are still printed.
    let dir = tempfile::tempdir().unwrap();
    let p = |f: &str| dir.path().join(f).to_string_lossy().into_owned();
    let ok = |out: Output| {
        assert!(out.status.success(), "{}", stderr(&out));
        out
    };
    ok(knack(&[
        "workpiece",
        "--family",
        "lshape",
        "--seed",
        "2",
        "--out",
        &p("l"),
    ]));
    std::fs::write(
        p("rules.json"),
        r#"{"rules":[{"kind":"velocity_scale","target":"corner","value":0.6}]}"#,
    )
    .unwrap();
    ok(knack(&[
        "simulate",
        "--path",
        &p("l/path.csv"),
        "--rules",
        &p("rules.json"),
        "--out",
        &p("demo.csv"),
    ]));
    let demo = std::fs::read_to_string(p("demo.csv")).unwrap();
    std::fs::write(p("mm.csv"), scaled(&demo, 1..4, 1000.0)).unwrap();
    std::fs::write(p("ms.csv"), scaled(&demo, 0..1, 1000.0)).unwrap();
    let model = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models/lshape.onnx");
    let infer = |traj: &str, extra: &[&str]| {
        let mut args = vec![
            "infer",
            "--model",
            model.to_str().unwrap(),
            "--traj",
            traj,
            "--cad",
        ];
        let cad = p("l/part.obj");
        args.push(&cad);
        args.extend(extra);
        ok(knack(&args))
    };
    let base = infer(&p("demo.csv"), &[]);
    assert!(!stderr(&base).contains("warning"), "{}", stderr(&base));
    let mm = infer(&p("mm.csv"), &[]);
    assert!(
        stderr(&mm).contains("--units mm") && stderr(&mm).contains("0.0400 m/s"),
        "{}",
        stderr(&mm)
    );
    let ms = infer(&p("ms.csv"), &[]);
    assert!(stderr(&ms).contains("--time-unit ms"), "{}", stderr(&ms));
    let rules = |out: &Output| -> serde_json::Value {
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        v["rules"].clone()
    };
    for declared in [
        infer(&p("mm.csv"), &["--units", "mm"]),
        infer(&p("ms.csv"), &["--time-unit", "ms"]),
    ] {
        assert!(
            !stderr(&declared).contains("warning"),
            "{}",
            stderr(&declared)
        );
        let (a, b) = (rules(&declared), rules(&base));
        for k in 0..2 {
            assert_eq!(a[k]["target"], b[k]["target"], "{a} against {b}");
            let (x, y) = (
                a[k]["value"].as_f64().unwrap(),
                b[k]["value"].as_f64().unwrap(),
            );
            assert!((x - y).abs() < 1e-3, "{a} against {b}");
        }
    }
    // A demonstration of the paint-line robot read as the default robot's is 12.5 times too
    // fast: a warning that names the robot as the likely cause.
    ok(knack(&[
        "simulate",
        "--path",
        &p("l/path.csv"),
        "--robot",
        &preset("paint-line.toml"),
        "--out",
        &p("fast.csv"),
    ]));
    let fast = infer(&p("fast.csv"), &[]);
    assert!(stderr(&fast).contains("--robot"), "{}", stderr(&fast));
    // Declared, its pace is right; the one-robot model then says the robot is not its own, and
    // a model trained on many robots says nothing.
    let declared = infer(&p("fast.csv"), &["--robot", &preset("paint-line.toml")]);
    let said = stderr(&declared);
    assert!(!said.contains("nominal speed of"), "{said}");
    assert!(said.contains("trained on one robot"), "{said}");
    let many = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models/lshape_robots.onnx");
    let declared = ok(knack(&[
        "infer",
        "--model",
        many.to_str().unwrap(),
        "--traj",
        &p("fast.csv"),
        "--cad",
        &p("l/part.obj"),
        "--robot",
        &preset("paint-line.toml"),
    ]));
    assert!(
        !stderr(&declared).contains("warning"),
        "{}",
        stderr(&declared)
    );
}
