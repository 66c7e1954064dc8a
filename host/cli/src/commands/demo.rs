//! `knack demo`: the whole system in one command. A demonstration on an L-shape (simulated with
//! known rules), rules inferred from it by the bundled model, a window's path segmented, a
//! controller process started, the rules and the path streamed to it over shared memory, the
//! refined run compared with the truth, and the controller's record replayed offline. Then,
//! offline, the same demonstration as a teaching device records it (20 Hz, 1 mm of noise),
//! inferred by the general model trained on such recordings, and a proximity rule: a window demonstrated slowing near its crossings, the rules
//! inferred by the bundled window model and injected into another window, tagged from its
//! mesh's skeleton.

use crate::plot::{self, Trace};
use anyhow::{ensure, Context, Result};
use knack_core::Output;
use knack_core::{Rule, RuleKind, RuleSet, Target, Waypoint};
use knack_formats::trajectory_csv::{Row, TrajectoryWriter};
use knack_formats::{output, path_csv, rules_to_json, write_obj};
use knack_geometry::{workpiece, Family, Segmenter};
use knack_learning::features::Pace;
use knack_learning::recording::Recording;
use knack_learning::transfer::{samples, Fidelity};
use knack_learning::RuleModel;
use knack_live::controller::Report;
use knack_live::host::{self, Feed};
use knack_live::host_path;
use knack_live::record::RecordFile;
use knack_live::simulate::simulate_all;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::Ordering;
use std::time::Duration;

/// The expert's rules the demonstration is made with.
pub const TRUE_RULES: [Rule; 2] = [
    Rule {
        kind: RuleKind::VelocityScale,
        target: Target::Corner,
        value: 0.5,
        threshold: 0.0,
    },
    Rule {
        kind: RuleKind::OrientationOffset,
        target: Target::Straight,
        value: 0.3,
        threshold: 0.0,
    },
];
/// The rules the window demonstration of the proximity step is made with: slow down within
/// 50 mm of a crossing, push on corners.
pub const PROXIMITY_RULES: [Rule; 3] = [
    Rule::new(RuleKind::VelocityScale, Target::None, 1.0),
    Rule::new(RuleKind::OrientationOffset, Target::Corner, 0.2),
    Rule::proximity(Target::Crossing, 0.6, 0.05),
];
/// Workpiece seeds of the proximity step's demonstration and new part.
const PROXIMITY_SEEDS: (u64, u64) = (5, 6);
/// The window model with the proximity head (`models/window_proximity.onnx`), built in for
/// the proximity step.
const BUNDLED_WINDOW_MODEL: &[u8] = include_bytes!("../../../../models/window_proximity.onnx");

/// The general model trained on recordings of every quality (`models/general_recorded.onnx`),
/// built in for the recorded step.
const BUNDLED_RECORDED_MODEL: &[u8] = include_bytes!("../../../../models/general_recorded.onnx");
/// How the recorded step's teaching device records the L-shape demonstration: 20 samples a
/// second with 1 mm of position noise.
const DEVICE: Recording = Recording {
    rate_hz: Some(20.0),
    position_noise: 0.001,
    orientation_noise: 0.0,
    tremor: 0.0,
    time_jitter: 0.0,
    varied: false,
};

/// Workpiece seeds of the demonstration and of the new part.
const SEEDS: (u64, u64) = (3, 3);
/// The new part's path is cut where it reaches this length, metres, so that the live run
/// lasts about half a minute at 1 kHz in real time.
const LIVE_PATH_M: f32 = 1.3;

/// The L-shape model of `models/`, built into the binary so that `knack demo` runs wherever
/// the binary is.
const BUNDLED_MODEL: &[u8] = include_bytes!("../../../../models/lshape.onnx");

/// The whole system at once: infer rules from an L-shape demonstration with the bundled
/// model, start a controller process, stream the rules and a window's path to it over shared
/// memory, and report inferred against true rules, transfer fidelity and loop jitter.
#[derive(clap::Args)]
pub struct Args {
    /// Folder for the demo's files and plots (made if missing).
    #[arg(long, default_value = "out/demo", value_name = "DIR")]
    out: PathBuf,
    /// Rule-inference model (ONNX) [default: the L-shape model built into knack].
    #[arg(long, value_name = "MODEL.onnx")]
    model: Option<PathBuf>,
    /// The robot that makes the demonstration and runs the controller.
    #[command(flatten)]
    robot: crate::args::RobotArg,
}

fn write_trajectory(file: &Path, outputs: &[Output], rate_hz: u32) -> Result<()> {
    output::write_to(file, |w| {
        let distances = outputs.iter().any(|o| o.proximity.is_tagged());
        let mut csv = TrajectoryWriter::new(w, rate_hz, 1, distances)?;
        outputs.iter().try_for_each(|o| csv.row(&Row::from(o)))?;
        csv.finish().map(drop)
    })?;
    Ok(())
}

pub fn run(args: Args) -> Result<()> {
    let out = args.out.as_path();
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let model = match &args.model {
        Some(file) => RuleModel::load(file)?,
        None => RuleModel::from_bytes(BUNDLED_MODEL, Path::new("<bundled lshape.onnx>"))?,
    };
    let truth = RuleSet::new(&TRUE_RULES)?;
    let params = args.robot.params("demo")?;
    let segmenter = Segmenter::default();

    let demo_part = workpiece(Family::Lshape, SEEDS.0);
    let demo_path = host_path(&segmenter.tag(&demo_part.path()))?;
    let demo = simulate_all(&*demo_path, &truth, params, None)?;
    write_trajectory(&out.join("demo_lshape.csv"), &demo, params.rate_hz)?;
    write_obj(&out.join("lshape.obj"), &demo_part.mesh)?;
    let inferred = model.infer_demonstration(
        &samples(&demo, params.rate_hz),
        &demo_part.mesh,
        Pace::of(&params),
    )?;
    let rules = RuleSet::new(&inferred.rules)?;
    let json = rules_to_json(&inferred.rules, Some(&inferred.confidence));
    output::write_to(&out.join("inferred_rules.json"), |w| {
        w.write_all(json.as_bytes())
    })?;

    let part = workpiece(Family::Window, SEEDS.1);
    write_obj(&out.join("window.obj"), &part.mesh)?;
    let path = first_strokes(&segmenter.tag(&part.path()), LIVE_PATH_M);
    output::write_to(&out.join("window_path.csv"), |w| {
        path_csv::write_tagged(w, &path)
    })?;
    let tagged = host_path(&path)?;

    let service = format!("demo-{}", std::process::id());
    let record_file = out.join("record.mcap");
    // From here on SIGINT and SIGTERM end the live run, then the controller, then the demo:
    // no child outlives it.
    let interrupted = crate::stop_on_signals()?;
    let mut controller = Command::new(super::controller::binary()?);
    if let Some(robot) = &args.robot.robot {
        controller.arg("--robot").arg(robot);
    }
    let controller = controller
        .args(["--service", &service, "--record"])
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
        robot: params,
        update: None,
        until_done: true,
        timeout: Duration::from_secs_f64(seconds * 3.0 + 30.0),
    };
    let fed = host::run(&feed, &interrupted);
    let report = stop(controller)?;
    ensure!(
        !interrupted.load(Ordering::Relaxed),
        "interrupted: the live run and its controller were stopped"
    );
    let fed = fed?;
    ensure!(
        fed.done,
        "the controller did not finish the path in {:?}",
        feed.timeout
    );

    let record = RecordFile::read(&record_file)?;
    let mut live = Vec::new();
    let digest = record.replay(|o| live.push(*o))?;
    let replayed = format!("{digest:#018x}") == report.digest;
    let ground = simulate_all(&*tagged, &truth, params, None)?;
    let nominal = simulate_all(&*tagged, &RuleSet::empty(), params, None)?;
    let fidelity = Fidelity::of(&live, &ground, params.nominal_speed());
    output::write_to(&out.join("window_live.csv"), |w| {
        host::write_telemetry(w, fed.runs().first().copied().unwrap_or(&[]))
    })?;
    plot::speed_and_tilt(
        &out.join("transfer.png"),
        "window: live over shared memory (black), truth (blue), nominal (red)",
        &[
            ("live", &Trace::of(&live)),
            ("truth", &Trace::of(&ground)),
            ("nominal", &Trace::of(&nominal)),
        ],
    )?;
    plot::speed_and_tilt(
        &out.join("demonstration.png"),
        "L-shape demonstration (true rules)",
        &[("demonstration", &Trace::of(&demo))],
    )?;

    println!("\nrules        true                     inferred (confidence)");
    print_rules(&inferred);
    println!(
        "transfer fidelity on the window (live run against the truth): speed RMSE {:.2} % of nominal, tilt RMSE {:.4} rad",
        100.0 * fidelity.speed_rmse_of_nominal,
        fidelity.tilt_rmse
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
    recorded_step(&demo, &demo_part.mesh, params)?;
    proximity_step(out, params)?;
    see_the_run(out, &record_file);
    ensure!(replayed, "the offline replay differs from the live run");
    Ok(())
}

/// The L-shape demonstration as a teaching device records it ([`DEVICE`]), its rules inferred
/// by the built-in model trained on such recordings: what the denoising found, and the rules
/// against the truth.
fn recorded_step(
    demo: &[Output],
    mesh: &knack_formats::Mesh,
    params: knack_core::ControlParams,
) -> Result<()> {
    let model = RuleModel::from_bytes(
        BUNDLED_RECORDED_MODEL,
        Path::new("<bundled general_recorded.onnx>"),
    )?;
    let device = Recording {
        rate_hz: DEVICE.rate_hz.map(|hz| hz.min(f64::from(params.rate_hz))),
        ..DEVICE
    };
    let mut recorder = device.recorder(params.rate_hz, 7);
    let recorded: Vec<_> = samples(demo, params.rate_hz)
        .into_iter()
        .filter_map(|s| recorder.record(s))
        .collect();
    let inferred = model.infer_demonstration(&recorded, mesh, Pace::of(&params))?;
    println!(
        "\nrecorded: the L-shape demonstration as a teaching device records it ({} samples at {:.0} Hz, 1 mm position noise), inferred by the general model trained on such recordings",
        recorded.len(),
        device.rate_hz.unwrap_or(0.0)
    );
    for warning in &inferred.warnings {
        println!("  {warning}");
    }
    print_rules(&inferred);
    Ok(())
}

/// The true rules of the L-shape demonstration beside those inferred, a line each.
fn print_rules(inferred: &knack_learning::Inference) {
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
}

/// A proximity rule end to end, offline: demonstrated on a window, inferred by the bundled
/// window model, injected into another window whose path is tagged from its mesh's skeleton,
/// and compared with that window run under the true rules.
fn proximity_step(out: &Path, params: knack_core::ControlParams) -> Result<()> {
    let model = RuleModel::from_bytes(
        BUNDLED_WINDOW_MODEL,
        Path::new("<bundled window_proximity.onnx>"),
    )?;
    let truth = RuleSet::new(&PROXIMITY_RULES)?;
    let segmenter = Segmenter::default();
    let demo_part = workpiece(Family::Window, PROXIMITY_SEEDS.0);
    let demo_path = host_path(&segmenter.tag(&demo_part.path()))?;
    let demo = simulate_all(&*demo_path, &truth, params, None)?;
    let inferred = model.infer_demonstration(
        &samples(&demo, params.rate_hz),
        &demo_part.mesh,
        Pace::of(&params),
    )?;
    let part = workpiece(Family::Window, PROXIMITY_SEEDS.1);
    let mut waypoints: Vec<Waypoint> = segmenter.tag(&part.path());
    knack_learning::dataset::mesh_skeleton(&part.mesh).tag(&mut waypoints);
    let path = host_path(&waypoints)?;
    let refined = simulate_all(&*path, &RuleSet::new(&inferred.rules)?, params, None)?;
    let ground = simulate_all(&*path, &truth, params, None)?;
    let fidelity = Fidelity::of(&refined, &ground, params.nominal_speed());
    plot::speed_and_tilt(
        &out.join("proximity.png"),
        "window: crossing rule transferred (black), truth (blue)",
        &[
            ("transferred", &Trace::of(&refined)),
            ("truth", &Trace::of(&ground)),
        ],
    )?;
    println!("
proximity: a window demonstrated slowing near its crossings, inferred by the window model, injected into another window");
    if !model.infers_proximity() {
        println!("  (this window model has no proximity head: it infers the two class rules only)");
    }
    for (k, t) in PROXIMITY_RULES.iter().enumerate() {
        let reach = |r: &Rule| {
            if r.kind == RuleKind::ProximityScale && r.target != Target::None {
                format!(" within {:.0} mm", r.threshold * 1e3)
            } else {
                String::new()
            }
        };
        let got = inferred.rules.get(k);
        println!(
            "  {:<20} {:<8} {:>6.3}{:<15}  {:<8} {:>6.3}{}  ({:.3})",
            t.kind.name(),
            t.target.name(),
            t.value,
            reach(t),
            got.map_or("-", |r| r.target.name()),
            got.map_or(f32::NAN, |r| r.value),
            got.map(reach).unwrap_or_default(),
            inferred.confidence.get(k).copied().unwrap_or(0.0)
        );
    }
    println!(
        "  transfer fidelity on the other window: speed RMSE {:.2} % of nominal, tilt RMSE {:.4} rad (plot: proximity.png)",
        100.0 * fidelity.speed_rmse_of_nominal,
        fidelity.tilt_rmse
    );
    Ok(())
}

/// Where the demo's plots and run log are, and how to open them.
fn see_the_run(out: &Path, log: &Path) {
    let log = log.display();
    println!("\nfiles in {}:", out.display());
    println!("  plots: transfer.png (speed and tilt along the window: live, truth, nominal), demonstration.png, proximity.png (the crossing rule transferred)");
    println!("  run log: {log} (MCAP, ROS 2 messages: /tool/pose every tick, /path, /trajectory, speed, tilt, segment, rules)");
    println!("    Foxglove: open it as a local file; a 3D panel shows /path and /trajectory, a plot panel /tool/speed");
    println!("    Rerun 0.24 or later: rerun {log}");
    println!("    ROS 2: ros2 bag info {log}");
    println!("    again through knack-core: knack replay {log}");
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
