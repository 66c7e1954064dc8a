//! End-to-end throughput and peak memory of `knack segment`, `simulate`, `generate` and `eval`
//! at three sizes each, for one or more `knack` binaries side by side (today's against an
//! older build), with the growth exponent of time and memory over size.
//!
//! `scaling [--runs N] [--quick] KNACK [KNACK ...]` prints a Markdown table. Every command is
//! run as its own process, timed by wall clock, its peak resident memory taken from
//! `getrusage(RUSAGE_CHILDREN)` by a fresh measuring process (`scaling measure -- CMD...`), so
//! each figure is that one process's. Medians over the runs; the binaries alternate within each
//! run, so machine noise hits them alike.

use anyhow::{ensure, Context, Result};
use knack_core::{Proximity, Quat, SegmentClass, Vec3, Waypoint};
use knack_formats::{output, path_csv};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

fn main() -> Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.first().map(String::as_str) == Some("measure") {
        return measure(&args[2..]);
    }
    let mut runs = 3;
    let mut quick = false;
    let mut binaries = Vec::new();
    let mut it = args.iter();
    while let Some(a) = it.next() {
        match a.as_str() {
            "--runs" => runs = it.next().context("--runs N")?.parse()?,
            "--quick" => quick = true,
            b => binaries.push(PathBuf::from(b)),
        }
    }
    ensure!(
        !binaries.is_empty(),
        "usage: scaling [--runs N] [--quick] KNACK [KNACK ...]"
    );
    let dir = std::env::temp_dir().join(format!("knack-scaling-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    let scale = if quick { 10 } else { 1 };
    let mut rows = Vec::new();
    for case in cases(&dir, scale, &binaries[0])? {
        for (b, bin) in binaries.iter().enumerate() {
            let mut times = Vec::new();
            let mut memory = Vec::new();
            for _ in 0..runs {
                let (t, kb) = run(bin, &case.args(&dir, b))?;
                times.push(t);
                memory.push(kb);
            }
            times.sort_by(f64::total_cmp);
            memory.sort_unstable();
            let name = format!("{} ({})", case.name, case.unit);
            rows.push((name, case.size, b, times[runs / 2], memory[runs / 2]));
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
    report(&binaries, &rows);
    Ok(())
}

/// Runs `cmd` as a child, waits, and prints its wall time (s) and peak RSS (KiB).
fn measure(cmd: &[String]) -> Result<()> {
    let (program, rest) = cmd.split_first().context("measure -- CMD ...")?;
    let started = Instant::now();
    let status = Command::new(program)
        .args(rest)
        .stdout(std::process::Stdio::null())
        .status()?;
    let seconds = started.elapsed().as_secs_f64();
    ensure!(status.success(), "{cmd:?} failed: {status}");
    let usage = nix::sys::resource::getrusage(nix::sys::resource::UsageWho::RUSAGE_CHILDREN)?;
    println!("{seconds} {}", usage.max_rss());
    Ok(())
}

fn run(bin: &Path, args: &[String]) -> Result<(f64, i64)> {
    let me = std::env::current_exe()?;
    let out = Command::new(me)
        .arg("measure")
        .arg("--")
        .arg(bin)
        .args(args)
        .output()?;
    ensure!(
        out.status.success(),
        "{} {args:?}: {}",
        bin.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout)?;
    let mut parts = text.split_whitespace();
    let t = parts.next().context("time")?.parse()?;
    let kb = parts.next().context("rss")?.parse()?;
    Ok((t, kb))
}

struct Case {
    name: String,
    /// Points, ticks, demonstrations or samples.
    size: u64,
    unit: &'static str,
    kind: Kind,
}

enum Kind {
    Segment(PathBuf),
    Simulate(PathBuf, PathBuf),
    Generate(u64),
    Eval(PathBuf),
}

impl Case {
    fn args(&self, dir: &Path, binary: usize) -> Vec<String> {
        let s = |p: &Path| p.display().to_string();
        let out = dir.join(format!("out-{binary}"));
        match &self.kind {
            Kind::Segment(path) => vec![
                "segment".into(),
                "--path".into(),
                s(path),
                "--out".into(),
                s(&out.with_extension("csv")),
            ],
            Kind::Simulate(path, rules) => vec![
                "simulate".into(),
                "--path".into(),
                s(path),
                "--rules".into(),
                s(rules),
                "--out".into(),
                s(&out.with_extension("csv")),
            ],
            Kind::Generate(count) => vec![
                "generate".into(),
                "--family".into(),
                "lshape".into(),
                "--count".into(),
                count.to_string(),
                "--seed".into(),
                "7".into(),
                "--out".into(),
                s(&out.with_extension("data")),
            ],
            Kind::Eval(data) => {
                let model = Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/lshape.onnx");
                vec![
                    "eval".into(),
                    "--model".into(),
                    s(&model),
                    "--data".into(),
                    s(data),
                    "--split".into(),
                    "train".into(),
                ]
            }
        }
    }
}

/// A raster of `points` waypoints at 2 mm: passes of 0.5 m joined by 20 mm turns.
fn raster(points: usize, passes_per_stroke: usize) -> Vec<Waypoint> {
    let down = Quat::from_axis_angle(&Vec3::x_axis(), std::f32::consts::PI);
    let per_pass = 250;
    (0..points)
        .map(|i| {
            let pass = i / per_pass;
            let along = (i % per_pass) as f32 * 0.002;
            let x = if pass % 2 == 0 { along } else { 0.5 - along };
            let stroke = pass / passes_per_stroke;
            Waypoint {
                position: Vec3::new(x, 0.02 * (pass % passes_per_stroke) as f32, 0.1),
                orientation: down,
                stroke: stroke as u16,
                segment: SegmentClass::Straight,
                proximity: Proximity::NONE,
            }
        })
        .collect()
}

fn write_untagged(file: &Path, waypoints: &[Waypoint]) -> Result<()> {
    let planned: Vec<knack_formats::PlannedWaypoint> = waypoints
        .iter()
        .map(|w| knack_formats::PlannedWaypoint {
            position: w.position,
            orientation: w.orientation,
            stroke: w.stroke,
            segment: None,
            proximity: knack_core::Proximity::NONE,
        })
        .collect();
    output::write_to(file, |o| path_csv::write_planned(o, &planned))?;
    Ok(())
}

fn cases(dir: &Path, scale: u64, maker: &Path) -> Result<Vec<Case>> {
    let mut cases = Vec::new();
    // Up to the controller's path capacity (16,384 waypoints): `knack segment` refuses longer
    // paths, as `knack simulate` does; `segment_pipeline` times its library calls on longer ones.
    for points in [1_600u64, 4_000, 16_000].map(|p| p / scale) {
        let file = dir.join(format!("raster-{points}.csv"));
        write_untagged(&file, &raster(points as usize, 1))?;
        cases.push(Case {
            name: "segment".into(),
            size: points,
            unit: "points",
            kind: Kind::Segment(file),
        });
    }
    // Straight strokes of up to 16,000 waypoints (32 m) at 2 mm; the slowest case runs at a
    // quarter of the nominal speed.
    for (waypoints, factor) in [(2_000usize, 1.0f32), (8_000, 1.0), (8_000, 0.25)] {
        let waypoints = (waypoints as u64 / scale) as usize;
        let file = dir.join(format!("line-{waypoints}-{factor}.csv"));
        let down = Quat::from_axis_angle(&Vec3::x_axis(), std::f32::consts::PI);
        let line: Vec<Waypoint> = (0..waypoints)
            .map(|i| Waypoint {
                position: Vec3::new(0.002 * i as f32, 0.0, 0.1),
                orientation: down,
                stroke: 0,
                segment: SegmentClass::Straight,
                proximity: Proximity::NONE,
            })
            .collect();
        write_untagged(&file, &line)?;
        let rules = dir.join(format!("rules-{factor}.json"));
        std::fs::write(
            &rules,
            format!(
                r#"{{"rules":[{{"kind":"velocity_scale","target":"straight","value":{factor}}}]}}"#
            ),
        )?;
        let ticks = (0.002 * waypoints as f64 / (0.04 * f64::from(factor)) * 1000.0) as u64;
        cases.push(Case {
            name: "simulate".into(),
            size: ticks,
            unit: "ticks",
            kind: Kind::Simulate(file, rules),
        });
    }
    let counts = [100u64, 400, 1_600].map(|c| (c / scale).max(30));
    for count in counts {
        cases.push(Case {
            name: "generate".into(),
            size: count,
            unit: "demonstrations",
            kind: Kind::Generate(count),
        });
    }
    for count in counts {
        let data = dir.join(format!("data-{count}"));
        let status = Command::new(maker)
            .args(["generate", "--family", "lshape", "--seed", "9", "--count"])
            .arg(count.to_string())
            .arg("--out")
            .arg(&data)
            .stderr(std::process::Stdio::null())
            .status()?;
        ensure!(status.success(), "generating {}", data.display());
        cases.push(Case {
            name: "eval".into(),
            size: count * 8 / 10,
            unit: "samples (train split)",
            kind: Kind::Eval(data),
        });
    }
    Ok(cases)
}

fn report(binaries: &[PathBuf], rows: &[(String, u64, usize, f64, i64)]) {
    let names: Vec<String> = binaries.iter().map(|b| b.display().to_string()).collect();
    println!("binaries: {}", names.join(", "));
    println!();
    println!("| command | size | binary | wall time | per unit | peak RSS |");
    println!("| --- | --- | --- | --- | --- | --- |");
    for (name, size, b, t, kb) in rows {
        println!(
            "| {name} | {size} | {b} | {t:.3} s | {:.3} µs | {:.1} MiB |",
            t * 1e6 / *size as f64,
            *kb as f64 / 1024.0
        );
    }
    println!();
    println!("| command | binary | time exponent | memory exponent |");
    println!("| --- | --- | --- | --- |");
    let mut seen = Vec::new();
    for (name, _, b, _, _) in rows {
        if seen.contains(&(name.clone(), *b)) {
            continue;
        }
        seen.push((name.clone(), *b));
        let mine: Vec<_> = rows.iter().filter(|r| &r.0 == name && r.2 == *b).collect();
        if let (Some(first), Some(last)) = (mine.first(), mine.last()) {
            let ratio = (last.1 as f64 / first.1 as f64).ln();
            println!(
                "| {name} | {b} | {:.2} | {:.2} |",
                (last.3 / first.3).ln() / ratio,
                (last.4 as f64 / first.4 as f64).ln() / ratio
            );
        }
    }
}
