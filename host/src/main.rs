//! `knack`: the command-line face of knack (INTERFACE.md).

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use knack_core::{scenario, ControlParams, RuleSet, SegmentClass};
use knack_host::infer::RuleModel;
use knack_host::io;
use knack_host::segment::Segmenter;
use knack_host::simulate::simulate;
use knack_host::workpiece::{workpiece, Family};
use knack_host::{dataset, features, live, mesh, metrics, transfer};

mod demo;

/// Seed of the point cloud sampled from a CAD mesh at inference.
const CLOUD_SEED: u64 = 0;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "knack",
    version,
    about = "Expert execution rules injected into planned paths"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a tagged path and rules through the controller; write the trajectory CSV.
    Simulate {
        /// Path CSV (x,y,z,qw,qx,qy,qz,stroke[,segment]); segmented when `segment` is absent.
        #[arg(long)]
        path: PathBuf,
        /// Rules JSON.
        #[arg(long)]
        rules: PathBuf,
        /// Control rate, Hz.
        #[arg(long, default_value_t = 1000)]
        rate_hz: u32,
        /// Give up after this much simulated time, seconds.
        #[arg(long, default_value_t = 3600.0)]
        max_seconds: f64,
        /// Trajectory CSV to write.
        #[arg(long)]
        out: PathBuf,
        /// PNG of speed and tilt along the path, corners shaded.
        #[arg(long)]
        plot: Option<PathBuf>,
    },
    /// Infer the rules of a demonstration (trajectory CSV) on its workpiece (mesh); rules JSON
    /// with confidences on standard output.
    Infer {
        #[arg(long)]
        model: PathBuf,
        #[arg(long)]
        traj: PathBuf,
        #[arg(long)]
        cad: PathBuf,
    },
    /// Infer rules from a demonstration on one workpiece and inject them into a new path.
    Transfer {
        #[arg(long)]
        model: PathBuf,
        /// Demonstration trajectory CSV.
        #[arg(long)]
        demo: PathBuf,
        /// The demonstration's workpiece mesh.
        #[arg(long)]
        demo_cad: PathBuf,
        /// The new path CSV (segmented when it has no segment column).
        #[arg(long)]
        path: PathBuf,
        /// The new workpiece's mesh.
        #[arg(long)]
        cad: PathBuf,
        /// Refined trajectory CSV to write.
        #[arg(long)]
        out: PathBuf,
        /// Also run the new path with these (true) rules and report the transfer fidelity.
        #[arg(long)]
        true_rules: Option<PathBuf>,
        /// PNG comparing nominal and refined speed and tilt along the new path.
        #[arg(long)]
        plot: Option<PathBuf>,
    },
    /// Evaluate a model on a dataset split; metrics JSON on standard output.
    Eval {
        #[arg(long)]
        model: PathBuf,
        #[arg(long)]
        data: PathBuf,
        #[arg(long, default_value = "test")]
        split: String,
        /// PNG of predicted against actual rule values per target class (the paper's Fig. 2).
        #[arg(long)]
        plot: Option<PathBuf>,
    },
    /// Generate a dataset: DIR/{train,val,test}.npz and DIR/manifest.json.
    Generate {
        #[arg(long, value_enum)]
        family: Family,
        /// Demonstrations in all.
        #[arg(long)]
        count: usize,
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Demonstrations (rule draws) per workpiece; splits are by workpiece.
        #[arg(long, default_value_t = 10)]
        demos_per_object: usize,
        #[arg(long)]
        out: PathBuf,
    },
    /// Draw a workpiece of a family: write DIR/part.obj and DIR/path.csv.
    Workpiece {
        #[arg(long, value_enum)]
        family: Family,
        #[arg(long, default_value_t = 0)]
        seed: u64,
        #[arg(long)]
        out: PathBuf,
        /// Add the generator's ground-truth `segment` column to path.csv.
        #[arg(long)]
        with_truth: bool,
    },
    /// Tag every waypoint straight or corner (SVD sliding window); write the tagged path CSV.
    Segment {
        /// Path CSV; a `segment` column, if any, is replaced.
        #[arg(long)]
        path: PathBuf,
        /// Tagged path CSV to write (standard output when absent).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Fitting window, metres of arc length.
        #[arg(long, default_value_t = Segmenter::default().window)]
        window: f64,
        /// RMS distance from the window's principal line under which it is straight, metres.
        #[arg(long, default_value_t = Segmenter::default().threshold)]
        threshold: f64,
        /// PNG of the path from above, coloured by segment class.
        #[arg(long)]
        plot: Option<PathBuf>,
    },
    /// Convert a MaskPlanner / PaintNet trajectory.txt (X;Y;Z;A;B;C;strokeId, mm, degrees)
    /// into a path CSV.
    ImportMaskplanner {
        trajectory: PathBuf,
        /// Path CSV to write.
        #[arg(long)]
        out: PathBuf,
    },
    /// The whole system at once: infer rules from an L-shape demonstration with the bundled
    /// model, start a controller process, stream the rules and a window's path to it over shared
    /// memory, and report inferred against true rules, transfer fidelity and loop jitter.
    Demo {
        /// Directory for the demo's files and plots.
        #[arg(long, default_value = "out/demo")]
        out: PathBuf,
        #[arg(long, default_value_os_t = demo::bundled_model())]
        model: PathBuf,
    },
    /// The fixed-rate controller process: runs what the host publishes on bus `--service`;
    /// prints its report (JSON) on exit (SIGINT, SIGTERM or --ticks).
    Controller {
        #[arg(long, default_value_t = 1000)]
        rate_hz: u32,
        /// Bus name (1 to 40 of [A-Za-z0-9_-]).
        #[arg(long)]
        service: String,
        /// Stop after this many ticks.
        #[arg(long)]
        ticks: Option<u64>,
        /// Flag the host lost after this long without its heartbeat, milliseconds.
        #[arg(long, default_value_t = 200)]
        host_timeout_ms: u64,
        /// Pin the loop to this CPU.
        #[arg(long)]
        cpu: Option<usize>,
        /// SCHED_FIFO priority (1-99), where permitted.
        #[arg(long, default_value_t = 80)]
        priority: u8,
        /// Write the record of what was applied when (for `knack replay`).
        #[arg(long)]
        record: Option<PathBuf>,
    },
    /// The host process: infers the rules of a demonstration, segments a path, publishes both to
    /// the controller on bus `--service`, and collects its telemetry until the path is done.
    Host {
        #[arg(long)]
        model: PathBuf,
        /// Demonstration trajectory CSV.
        #[arg(long)]
        demo: PathBuf,
        /// The demonstration's workpiece mesh.
        #[arg(long)]
        demo_cad: PathBuf,
        /// Path CSV to run (segmented when it has no segment column).
        #[arg(long)]
        path: PathBuf,
        #[arg(long)]
        service: String,
        /// Publish `--rules` this many seconds after the path.
        #[arg(long, requires = "rules")]
        update_after: Option<f64>,
        /// Rules JSON published at `--update-after`.
        #[arg(long, requires = "update_after")]
        rules: Option<PathBuf>,
        /// Telemetry of the run as a trajectory CSV.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Give up after this long, seconds.
        #[arg(long, default_value_t = 600.0)]
        timeout: f64,
    },
    /// Replay a controller's record offline through knack-core and check it is bit-identical.
    Replay {
        record: PathBuf,
        /// Trajectory CSV of the replayed run.
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Run the built-in firmware scenario on the host.
    Scenario {
        /// Print the digest line (and samples) that the firmware prints under QEMU.
        #[arg(long)]
        digest: bool,
    },
}

/// A flag that SIGTERM or SIGINT sets (the live processes finish their tick and report).
fn stop_on_signals() -> Result<std::sync::Arc<std::sync::atomic::AtomicBool>> {
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    for signal in [signal_hook::consts::SIGTERM, signal_hook::consts::SIGINT] {
        signal_hook::flag::register(signal, stop.clone())?;
    }
    Ok(stop)
}

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("knack: {e:#}");
            ExitCode::FAILURE
        }
    }
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Simulate {
            path,
            rules,
            rate_hz,
            max_seconds,
            out,
            plot,
        } => {
            let planned = io::read_path_csv(&path)?;
            let tagged = io::to_path(&path, &Segmenter::default().tag_missing(&planned))?;
            let rules = io::read_rules_json(&rules)?;
            let params = ControlParams {
                rate_hz,
                ..ControlParams::default()
            };
            let outputs = simulate(&*tagged, &rules, params, max_seconds)?;
            io::write_trajectory_csv(&out, &outputs, rate_hz)?;
            if let Some(plot) = plot {
                let nominal = simulate(&*tagged, &RuleSet::empty(), params, max_seconds)?;
                let title = format!("{}: with rules (black) and nominal (blue)", path.display());
                knack_host::plot::speed_and_tilt(
                    &plot,
                    &title,
                    &[("with rules", &outputs), ("nominal", &nominal)],
                )?;
            }
            let secs = outputs.len() as f64 / f64::from(rate_hz);
            println!(
                "{} samples, {secs:.3} s, written to {}",
                outputs.len(),
                out.display()
            );
            Ok(())
        }
        Command::Infer { model, traj, cad } => {
            let model = RuleModel::load(&model)?;
            let features = features::features(&features::resample(io::read_trajectory_csv(&traj)?));
            let cloud = model
                .cloud_spec()
                .cloud(&mesh::read_mesh(&cad)?, CLOUD_SEED);
            let inferred = model.infer(&features, &cloud)?;
            println!(
                "{}",
                io::rules_to_json(&inferred.rules, Some(&inferred.confidence))
            );
            Ok(())
        }
        Command::Transfer {
            model,
            demo,
            demo_cad,
            path,
            cad,
            out,
            true_rules,
            plot,
        } => {
            let model = RuleModel::load(&model)?;
            let demo = io::read_trajectory_csv(&demo)?;
            let demo_cad = mesh::read_mesh(&demo_cad)?;
            mesh::read_mesh(&cad)?;
            let planned = io::read_path_csv(&path)?;
            let tagged = io::to_path(&path, &Segmenter::default().tag_missing(&planned))?;
            let (inferred, refined) =
                transfer::transfer(&model, &demo, &demo_cad, &*tagged, CLOUD_SEED)?;
            io::write_trajectory_csv(&out, &refined, ControlParams::default().rate_hz)?;
            if let Some(plot) = &plot {
                let nominal = simulate(
                    &*tagged,
                    &RuleSet::empty(),
                    ControlParams::default(),
                    20_000.0,
                )?;
                let title = format!("{}: refined (black) and nominal (blue)", path.display());
                knack_host::plot::speed_and_tilt(
                    plot,
                    &title,
                    &[("refined", &refined), ("nominal", &nominal)],
                )?;
            }
            eprintln!(
                "inferred: {}",
                io::rules_to_json(&inferred.rules, Some(&inferred.confidence)).replace('\n', "")
            );
            if let Some(true_rules) = true_rules {
                let truth = simulate(
                    &*tagged,
                    &io::read_rules_json(&true_rules)?,
                    ControlParams::default(),
                    20_000.0,
                )?;
                let (speed, tilt) =
                    transfer::fidelity(&transfer::profile(&refined), &transfer::profile(&truth));
                let nominal = ControlParams::default().nominal_speed();
                println!(
                    "{{\"speed_rmse\": {speed}, \"speed_rmse_of_nominal\": {}, \"tilt_rmse\": {tilt}}}",
                    speed / nominal
                );
            }
            Ok(())
        }
        Command::Demo { out, model } => demo::run(&out, &model),
        Command::Controller {
            rate_hz,
            service,
            ticks,
            host_timeout_ms,
            cpu,
            priority,
            record,
        } => {
            let stop = stop_on_signals()?;
            let params = ControlParams {
                rate_hz,
                ..ControlParams::default()
            };
            params.validate()?;
            let settings = live::controller::Settings {
                service,
                rate_hz,
                ticks,
                host_timeout: std::time::Duration::from_millis(host_timeout_ms),
                cpu,
                priority,
                params,
            };
            let mut rec = live::record::Record::new(record.is_some(), params);
            let report = live::controller::run(&settings, &stop, &mut rec)?;
            if let Some(file) = record {
                rec.write(&file)?;
            }
            let j = &report.jitter;
            eprintln!(
                "controller: {} ticks, jitter p50 {} us p99 {} us p99.9 {} us max {:.0} us, {} overruns, {} rejected",
                j.ticks, j.p50_us, j.p99_us, j.p999_us, j.max_us, j.overruns, report.rejected
            );
            println!("{}", serde_json::to_string_pretty(&report)?);
            Ok(())
        }
        Command::Host {
            model,
            demo,
            demo_cad,
            path,
            service,
            update_after,
            rules,
            out,
            timeout,
        } => {
            let model = RuleModel::load(&model)?;
            let demo = io::read_trajectory_csv(&demo)?;
            let cloud = model
                .cloud_spec()
                .cloud(&mesh::read_mesh(&demo_cad)?, CLOUD_SEED);
            let inferred = model.infer(&features::features(&features::resample(demo)), &cloud)?;
            eprintln!(
                "host: inferred {}",
                io::rules_to_json(&inferred.rules, Some(&inferred.confidence)).replace('\n', "")
            );
            let planned = io::read_path_csv(&path)?;
            let waypoints = Segmenter::default().tag_missing(&planned);
            let update = match (update_after, rules) {
                (Some(after), Some(file)) => Some((
                    std::time::Duration::try_from_secs_f64(after)
                        .context("--update-after must be a non-negative number of seconds")?,
                    io::read_rules_json(&file)?,
                )),
                _ => None,
            };
            let feed = live::host::Feed {
                service,
                path: waypoints,
                rules: RuleSet::new(&inferred.rules)?,
                update,
                until_done: true,
                timeout: std::time::Duration::try_from_secs_f64(timeout)
                    .context("--timeout must be a non-negative number of seconds")?,
            };
            let stop = stop_on_signals()?;
            let fed = live::host::run(&feed, &stop)?;
            if let Some(out) = out {
                live::host::write_telemetry_csv(
                    &out,
                    &fed.telemetry,
                    ControlParams::default().rate_hz,
                )?;
            }
            let trips: Vec<String> = fed
                .round_trips
                .iter()
                .map(|(s, t)| {
                    format!(
                        "rules {s}: {}",
                        t.map_or("not seen".into(), |t| format!("{t:.0} us"))
                    )
                })
                .collect();
            eprintln!(
                "host: path {:#018x}, {} telemetry samples, done: {}; {}",
                fed.path_id,
                fed.telemetry.len(),
                fed.done,
                trips.join(", ")
            );
            anyhow::ensure!(
                !fed.controller_lost,
                "the controller went silent for {:?}",
                live::host::CONTROLLER_SILENCE
            );
            anyhow::ensure!(fed.done, "the controller did not finish the path");
            Ok(())
        }
        Command::Replay { record, out } => {
            let rec = live::record::Record::read(&record)?;
            let mut outputs = Vec::new();
            let digest = format!("{:#018x}", rec.replay(|o| outputs.push(*o))?);
            if let Some(out) = out {
                let rate = rec.params.unwrap_or_default().rate_hz;
                io::write_trajectory_csv(&out, &outputs, rate)?;
            }
            anyhow::ensure!(
                digest == rec.digest,
                "replay digest {digest} differs from the live run's {}",
                rec.digest
            );
            println!(
                "replay: {} ticks, digest {digest}: bit-identical to the live run",
                rec.ticks
            );
            Ok(())
        }
        Command::Eval {
            model,
            data,
            split,
            plot,
        } => {
            let model = RuleModel::load(&model)?;
            let data = dataset::read_split(&data, &split)?;
            anyhow::ensure!(!data.is_empty(), "split {split} has no samples");
            let bar = indicatif::ProgressBar::new(data.len() as u64);
            let embeddings = data
                .clouds
                .iter()
                .map(|c| model.embed(c))
                .collect::<Result<Vec<_>, _>>()?;
            let mut classes = Vec::with_capacity(data.len());
            let mut values = Vec::with_capacity(data.len());
            let mut injected = Vec::with_capacity(data.len());
            for i in 0..data.len() {
                let inferred =
                    model.infer_embedded(&data.features_of(i), &embeddings[data.object[i]])?;
                classes.push(inferred.class_index);
                values.push(inferred.raw_values);
                injected.push(inferred.rules.map(|r| r.value));
                bar.inc(1);
            }
            bar.finish_and_clear();
            let m = metrics::with_injected(
                metrics::metrics(&data.classes, &data.values, &classes, &values),
                &metrics::metrics(&data.classes, &data.values, &classes, &injected),
            );
            if let Some(plot) = plot {
                let points: Vec<(usize, usize, f32, f32)> = (0..data.len())
                    .flat_map(|i| (0..2).map(move |k| (i, k)))
                    .filter(|&(i, k)| data.classes[i][k] != 2)
                    .map(|(i, k)| (k, data.classes[i][k], data.values[i][k], values[i][k]))
                    .collect();
                knack_host::plot::prediction_scatter(&plot, &points)?;
            }
            println!("{}", serde_json::to_string_pretty(&m)?);
            Ok(())
        }
        Command::Generate {
            family,
            count,
            seed,
            demos_per_object,
            out,
        } => {
            anyhow::ensure!(
                count > 0 && demos_per_object > 0,
                "--count and --demos-per-object must be positive"
            );
            let spec = dataset::Spec {
                family,
                count,
                seed,
                demos_per_object,
            };
            let style = indicatif::ProgressStyle::with_template(
                "{elapsed_precise} [{bar:40}] {pos}/{len} demonstrations ({eta} left)",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar());
            let bar = indicatif::ProgressBar::new(count as u64).with_style(style);
            let started = std::time::Instant::now();
            let summary = dataset::generate(&spec, &out, &bar)?;
            println!(
                "{count} demonstrations ({} / {} / {}) of {} objects in {:.1} s, longest {} steps -> {}",
                summary.samples[0],
                summary.samples[1],
                summary.samples[2],
                summary.objects.iter().sum::<usize>(),
                started.elapsed().as_secs_f64(),
                summary.longest,
                out.display()
            );
            Ok(())
        }
        Command::Workpiece {
            family,
            seed,
            out,
            with_truth,
        } => {
            let part = workpiece(family, seed);
            std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
            mesh::write_obj(&out.join("part.obj"), &part.mesh)?;
            let path = part.path();
            if with_truth {
                io::write_path_csv(
                    &out.join("path.csv"),
                    &Segmenter::default().tag_missing(&path),
                )?;
            } else {
                io::write_planned_csv(&out.join("path.csv"), &path)?;
            }
            println!(
                "{} {}: {} triangles, {} strokes, {} waypoints -> {}",
                family.name(),
                seed,
                part.mesh.triangles.len(),
                part.strokes.len(),
                path.len(),
                out.display()
            );
            Ok(())
        }
        Command::Segment {
            path,
            out,
            window,
            threshold,
            plot,
        } => {
            let planned = io::read_path_csv(&path)?;
            let segmenter = Segmenter {
                window,
                threshold,
                ..Segmenter::default()
            };
            let tagged = segmenter.tag(&planned);
            match out {
                Some(out) => io::write_path_csv(&out, &tagged)?,
                None => io::write_path_rows(&mut std::io::stdout().lock(), &tagged)?,
            }
            if let Some(plot) = plot {
                knack_host::plot::segments(&plot, &tagged)?;
            }
            let corners = tagged
                .iter()
                .filter(|w| w.segment == SegmentClass::Corner)
                .count();
            eprintln!(
                "{} waypoints: {} straight, {corners} corner",
                tagged.len(),
                tagged.len() - corners
            );
            Ok(())
        }
        Command::ImportMaskplanner { trajectory, out } => {
            let planned = io::read_maskplanner(&trajectory)?;
            io::write_planned_csv(&out, &planned)?;
            println!("{} waypoints -> {}", planned.len(), out.display());
            Ok(())
        }
        Command::Scenario { digest } => {
            let mut report = scenario::Report::new();
            let d = scenario::run(|o| report.observe(o)).map_err(|e| anyhow::anyhow!("{e:?}"))?;
            let mut text = String::new();
            report
                .write(d, &mut text)
                .context("formatting the report")?;
            if digest {
                print!("{text}");
            } else {
                println!(
                    "scenario: {} ticks at 1 kHz; pass --digest to print its digest",
                    scenario::TICKS
                );
            }
            Ok(())
        }
    }
}
