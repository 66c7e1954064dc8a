//! `knack simulate`: a path and rules through the controller, offline.

use crate::args::{tagged_path, EveryArg, PlotArg, RobotArg, UnitsArg};
use crate::plot::{self, Trace};
use anyhow::Result;
use knack_core::{Fnv64, Output, RuleSet};
use knack_formats::trajectory_csv::{Row, TrajectoryWriter};
use knack_formats::{read_rules_json, Destination, Staged};
use knack_live::record::RecordFile;
use knack_live::simulate::simulate;
use std::path::PathBuf;

/// Run a path and rules through the controller; write the trajectory CSV.
#[derive(clap::Args)]
pub struct Args {
    /// Path CSV (x,y,z,qw,qx,qy,qz,stroke[,segment]; metres, or see --units); segmented,
    /// after resampling to 2 mm, when it has no `segment` column.
    #[arg(long, value_name = "PATH.csv")]
    path: PathBuf,
    #[command(flatten)]
    units: UnitsArg,
    /// Rules JSON [default: no rules, the nominal run].
    #[arg(long, value_name = "RULES.json")]
    rules: Option<PathBuf>,
    #[command(flatten)]
    robot: RobotArg,
    /// Give up after this much simulated time, seconds [default: twice the path's length
    /// (strokes and transits) at the nominal speed times the slowest active factor, plus the
    /// arrivals at each stroke; see `knack_core::time_bound`].
    #[arg(long, value_name = "S", value_parser = crate::args::positive)]
    max_seconds: Option<f64>,
    /// Trajectory CSV to write (`-`: standard output) [default: standard output, or nothing
    /// when --plot is given].
    #[arg(long, value_name = "TRAJ.csv")]
    out: Option<PathBuf>,
    #[command(flatten)]
    every: EveryArg,
    #[command(flatten)]
    plot: PlotArg,
    /// MCAP run log to write: the tool's pose, speed, tilt and segment every tick as ROS 2
    /// messages for Foxglove, Rerun or `ros2 bag`, and the record `knack replay` runs again
    /// [default: none].
    #[arg(long, value_name = "RUN.mcap")]
    mcap: Option<PathBuf>,
}

pub fn run(args: Args) -> Result<()> {
    let params = args.robot.params("simulate")?;
    args.plot.check()?;
    let destination = match (&args.out, &args.plot.plot) {
        (Some(out), _) => Some(Destination::of(out)?),
        (None, Some(_)) => None,
        (None, None) => Some(Destination::Stdout),
    };
    let (_, path) = tagged_path(&args.path, args.units, "simulate", None)?;
    let rules = match &args.rules {
        Some(file) => read_rules_json(file)?,
        None => RuleSet::empty(),
    };
    let failed = |e: std::io::Error| -> anyhow::Error {
        match &destination {
            Some(d) => knack_formats::FileError::io(std::path::Path::new(&d.to_string()), e).into(),
            None => e.into(),
        }
    };
    let mut trace = args.plot.plot.as_ref().map(|_| Trace::default());
    let mut staged = destination.as_ref().map(Staged::create).transpose()?;
    let csv = staged
        .as_mut()
        .map(|s| {
            let distances = path.waypoints().any(|w| w.proximity.is_tagged());
            TrajectoryWriter::new(s, params.rate_hz, args.every.every, distances)
        })
        .transpose()
        .map_err(failed)?;
    let log = args.mcap.as_deref().map(Destination::of).transpose()?;
    // The run log's digest, computed only for a run log: a third of the simulation's time.
    let mut digest = log.as_ref().map(|_| Fnv64::new());
    let mut observe = |o: &Output| {
        if let Some(digest) = digest.as_mut().filter(|_| o.tick > 0) {
            digest.write_output(o);
        }
        if let Some(t) = trace.as_mut() {
            t.push(o);
        }
    };
    let ticks = match csv {
        // The trajectory is formatted and written while the simulation goes on.
        Some(csv) => {
            let (ticks, written) = csv.alongside(|rows| {
                simulate(&*path, &rules, params, args.max_seconds, |o| {
                    observe(o);
                    rows(&Row::from(o));
                })
            });
            let ticks = ticks?;
            written.map_err(failed)?;
            ticks
        }
        None => simulate(&*path, &rules, params, args.max_seconds, &mut observe)?,
    };
    if let (Some(trace), Some(file)) = (&trace, &args.plot.plot) {
        let mut nominal = Trace::default();
        simulate(&*path, &RuleSet::empty(), params, args.max_seconds, |o| {
            nominal.push(o)
        })?;
        let title = format!(
            "{}: path (dots: blue straight, red corner), with rules (black), nominal (blue)",
            args.path.display()
        );
        let waypoints: Vec<_> = path.waypoints().copied().collect();
        plot::path_and_runs(
            file,
            &title,
            &waypoints,
            &[("with rules", trace), ("nominal", &nominal)],
        )?;
    }
    if let Some(staged) = staged {
        staged.commit()?;
    }
    if let (Some(log), Some(digest)) = (&log, &digest) {
        let record = RecordFile::offline(params, &rules, &path, ticks, digest.finish());
        let replayed = record.write(log)?;
        anyhow::ensure!(
            replayed == digest.finish(),
            "the run log's replay (digest {replayed:#018x}) differs from the simulation ({})",
            record.digest
        );
        eprintln!("simulate: run log written to {log}");
    }
    let secs = ticks as f64 / f64::from(params.rate_hz);
    let to = destination.map_or("no trajectory written".to_string(), |d| {
        format!("trajectory written to {d}")
    });
    eprintln!("simulate: {ticks} ticks, {secs:.3} s of motion; {to}");
    Ok(())
}
