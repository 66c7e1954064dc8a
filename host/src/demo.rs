//! `knack demo`: the whole system in one command. A demonstration on an L-shape (simulated with
//! known rules), rules inferred from it by the bundled model, a window's path segmented, a
//! controller process started, the rules and the path streamed to it over shared memory, the
//! refined run compared with the truth, and the controller's record replayed offline.

use anyhow::{ensure, Context, Result};
use knack_core::{ControlParams, Rule, RuleKind, RuleSet, Target, Waypoint};
use knack_host::infer::RuleModel;
use knack_host::live::controller::Report;
use knack_host::live::host::{self, Feed};
use knack_host::live::record::Record;
use knack_host::segment::Segmenter;
use knack_host::simulate::simulate;
use knack_host::transfer::{fidelity, profile, samples};
use knack_host::workpiece::{workpiece, Family};
use knack_host::{features, io, mesh};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::AtomicBool;
use std::time::Duration;

/// The expert's rules the demonstration is made with.
pub const TRUE_RULES: [Rule; 2] = [
    Rule {
        kind: RuleKind::VelocityScale,
        target: Target::Corner,
        value: 0.5,
    },
    Rule {
        kind: RuleKind::OrientationOffset,
        target: Target::Straight,
        value: 0.3,
    },
];
/// Workpiece seeds of the demonstration and of the new part.
const SEEDS: (u64, u64) = (3, 3);
/// The new part's path is cut where it reaches this length, metres, so that the live run
/// lasts about half a minute at 1 kHz in real time.
const LIVE_PATH_M: f32 = 1.3;

/// The bundled model (committed in `models/`).
pub fn bundled_model() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/lshape.onnx")
}

pub fn run(out: &Path, model_file: &Path) -> Result<()> {
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let model = RuleModel::load(model_file)?;
    let truth = RuleSet::new(&TRUE_RULES)?;
    let params = ControlParams::default();
    let segmenter = Segmenter::default();

    let demo_part = workpiece(Family::Lshape, SEEDS.0);
    let demo_path = io::to_path(out, &segmenter.tag(&demo_part.path()))?;
    let demo = simulate(&*demo_path, &truth, params, 3600.0)?;
    io::write_trajectory_csv(&out.join("demo_lshape.csv"), &demo, params.rate_hz)?;
    mesh::write_obj(&out.join("lshape.obj"), &demo_part.mesh)?;
    let cloud = model.cloud_spec().cloud(&demo_part.mesh, 0);
    let demo_features = features::features(&features::resample(samples(&demo, params.rate_hz)));
    let inferred = model.infer(&demo_features, &cloud)?;
    let rules = RuleSet::new(&inferred.rules)?;
    let json = io::rules_to_json(&inferred.rules, Some(&inferred.confidence));
    io::write_atomically(&out.join("inferred_rules.json"), |w| {
        w.write_all(json.as_bytes())
    })?;

    let part = workpiece(Family::Window, SEEDS.1);
    mesh::write_obj(&out.join("window.obj"), &part.mesh)?;
    let path = first_strokes(&segmenter.tag(&part.path()), LIVE_PATH_M);
    io::write_path_csv(&out.join("window_path.csv"), &path)?;
    let tagged = io::to_path(out, &path)?;

    let service = format!("demo-{}", std::process::id());
    let record_file = out.join("record.json");
    let exe = std::env::current_exe()?;
    let controller = Command::new(exe)
        .args([
            "controller",
            "--rate-hz",
            "1000",
            "--service",
            &service,
            "--record",
        ])
        .arg(&record_file)
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .context("starting the controller process")?;
    let seconds = f64::from(tagged.length()) / f64::from(params.nominal_speed());
    println!(
        "demo: controller started (pid {}, bus {service}); streaming {} waypoints of a window and the inferred rules (about {seconds:.0} s of motion)",
        controller.id(),
        path.len()
    );
    let feed = Feed {
        service: service.clone(),
        path: path.clone(),
        rules,
        update: None,
        until_done: true,
        timeout: Duration::from_secs_f64(seconds * 3.0 + 30.0),
    };
    let fed = host::run(&feed, &AtomicBool::new(false));
    let report = stop(controller)?;
    let fed = fed?;
    ensure!(
        fed.done,
        "the controller did not finish the path in {:?}",
        feed.timeout
    );

    let record = Record::read(&record_file)?;
    let mut live = Vec::new();
    let digest = record.replay(|o| live.push(*o))?;
    let replayed = format!("{digest:#018x}") == report.digest;
    let ground = simulate(&*tagged, &truth, params, 3600.0)?;
    let nominal = simulate(&*tagged, &RuleSet::empty(), params, 3600.0)?;
    let (speed_rmse, tilt_rmse) = fidelity(&profile(&live), &profile(&ground));
    host::write_telemetry_csv(&out.join("window_live.csv"), &fed.telemetry, params.rate_hz)?;
    knack_host::plot::speed_and_tilt(
        &out.join("transfer.png"),
        "window: live over shared memory (black), truth (blue), nominal (red)",
        &[("live", &live), ("truth", &ground), ("nominal", &nominal)],
    )?;
    knack_host::plot::speed_and_tilt(
        &out.join("demonstration.png"),
        "L-shape demonstration (true rules)",
        &[("demonstration", &demo)],
    )?;

    println!("\nrules        true                     inferred (confidence)");
    for (k, (t, i)) in TRUE_RULES.iter().zip(&inferred.rules).enumerate() {
        println!(
            "  {:<20} {:<8} {:>6.3}   {:<8} {:>6.3}  ({:.3})",
            t.kind.name(),
            t.target.name(),
            t.value,
            i.target.name(),
            i.value,
            inferred.confidence.get(k).copied().unwrap_or(0.0)
        );
    }
    let nominal_speed = params.nominal_speed();
    println!(
        "transfer fidelity on the window (live run against the truth): speed RMSE {:.2} % of nominal, tilt RMSE {:.4} rad",
        100.0 * speed_rmse / nominal_speed,
        tilt_rmse
    );
    let j = &report.jitter;
    println!(
        "controller loop: {} ticks at {} Hz, wake-up jitter p50 {:.0} us, p99 {:.0} us, p99.9 {:.0} us, max {:.0} us, {} overruns",
        j.ticks, report.rate_hz, j.p50_us, j.p99_us, j.p999_us, j.max_us, j.overruns
    );
    println!("controller real-time setup: {}", report.realtime.join("; "));
    if let Some(rtt) = fed.round_trips.first().and_then(|r| r.1) {
        println!(
            "first rules published -> seen in telemetry: {:.1} ms (includes connecting; steady-state figures in BENCHMARKS.md); rejected messages: {}",
            rtt / 1000.0,
            report.rejected
        );
    }
    println!(
        "replay of the controller's record through knack-core: {} ({})",
        if replayed {
            "bit-identical"
        } else {
            "DIFFERENT"
        },
        report.digest
    );
    println!("files: {}", out.display());
    ensure!(replayed, "the offline replay differs from the live run");
    Ok(())
}

/// The path's start, cut where its length reaches `metres` (mid-stroke if need be).
fn first_strokes(path: &[Waypoint], metres: f32) -> Vec<Waypoint> {
    let mut length = 0.0;
    let mut out: Vec<Waypoint> = Vec::new();
    for w in path {
        if let Some(last) = out.last() {
            if last.stroke == w.stroke {
                length += (w.position - last.position).norm();
            }
        }
        if length > metres {
            break;
        }
        out.push(*w);
    }
    out
}

/// Asks the controller to stop (SIGTERM) and reads its report.
pub fn stop(child: std::process::Child) -> Result<Report> {
    let pid = nix::unistd::Pid::from_raw(child.id() as i32);
    nix::sys::signal::kill(pid, nix::sys::signal::Signal::SIGTERM)
        .context("stopping the controller")?;
    let output = child.wait_with_output()?;
    ensure!(
        output.status.success(),
        "the controller exited with {}",
        output.status
    );
    serde_json::from_slice(&output.stdout).context("reading the controller's report")
}
