//! `knack host`: the host process of the live system.

use crate::args::{delay_seconds, seconds, DemonstrationArgs, ModelArg, RobotArg, UnitsArg};
use anyhow::{Context, Result};
use knack_core::RuleSet;
use knack_formats::{output, read_rules_json, rules_to_json, Destination};
use knack_live::host::{self, Feed, CONTROLLER_SILENCE};
use std::path::PathBuf;
use std::time::Duration;

/// The host process: infers the rules of a demonstration, segments a path, publishes both to
/// the controller on bus `--service`, and collects its telemetry until the path is done.
#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    model: ModelArg,
    #[command(flatten)]
    demonstration: DemonstrationArgs,
    /// Path CSV to run (x,y,z,qw,qx,qy,qz,stroke[,segment]; metres, or see --units);
    /// segmented, after resampling to 2 mm, when it has no `segment` column.
    #[arg(long, value_name = "PATH.csv")]
    path: PathBuf,
    #[command(flatten)]
    units: UnitsArg,
    /// The robot: the demonstration was recorded on it, and the controller must run it (the
    /// host refuses a controller whose robot differs, naming the first differing field).
    #[command(flatten)]
    robot: RobotArg,
    /// Bus name shared with the controller (1 to 40 of [A-Za-z0-9_-]).
    #[arg(long, value_name = "NAME")]
    service: String,
    /// Publish `--rules` this many seconds after the path [default: no update].
    #[arg(long, requires = "rules", value_name = "S", value_parser = delay_seconds)]
    update_after: Option<f64>,
    /// Rules JSON published at `--update-after`.
    #[arg(long, requires = "update_after", value_name = "RULES.json")]
    rules: Option<PathBuf>,
    /// Telemetry of the run as a trajectory CSV (`-`: standard output) [default: none]. A
    /// controller restarted mid-path is another run: run k (from 2) goes to FILE.runK.csv.
    #[arg(long, value_name = "LIVE.csv")]
    out: Option<PathBuf>,
    /// Give up after this long, seconds.
    #[arg(long, default_value_t = 600.0, value_name = "S", value_parser = seconds)]
    timeout: f64,
}

pub fn run(args: Args) -> Result<()> {
    let destination = args.out.as_deref().map(Destination::of).transpose()?;
    let model = args.model.load()?;
    let robot = args.robot.params("host")?;
    let (demo, cad, pace) = args.demonstration.read(&robot)?;
    let inferred = model
        .infer_demonstration(&demo, &cad, pace)
        .with_context(|| args.demonstration.demo.display().to_string())?;
    crate::args::warn_of_unusual("host", &args.demonstration.demo, &inferred);
    eprintln!(
        "host: inferred {}",
        rules_to_json(&inferred.rules, Some(&inferred.confidence)).replace('\n', "")
    );
    let (waypoints, _) = crate::args::tagged_path(&args.path, args.units, "host", None)?;
    let update = match (args.update_after, &args.rules) {
        (Some(after), Some(file)) => Some((Duration::from_secs_f64(after), read_rules_json(file)?)),
        _ => None,
    };
    let feed = Feed {
        service: args.service,
        path: waypoints,
        rules: RuleSet::new(&inferred.rules)?,
        robot,
        update,
        until_done: true,
        timeout: Duration::from_secs_f64(args.timeout),
    };
    let stop = crate::stop_on_signals()?;
    let fed = host::run(&feed, &stop)?;
    if let (Some(destination), Some(file)) = (&destination, &args.out) {
        write_runs(destination, file, &fed)?;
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
        "the controller went silent for {CONTROLLER_SILENCE:?}"
    );
    anyhow::ensure!(fed.done, "the controller did not finish the path");
    Ok(())
}

/// Writes each controller run's telemetry to a file of its own: the first to `file`, run k to
/// `STEM.runK.EXT` beside it (standard output and /dev/null take the first only), so that no
/// file mixes two runs.
fn write_runs(first: &Destination, file: &std::path::Path, fed: &host::Fed) -> Result<()> {
    let runs = fed.runs();
    output::write_with(first, |w| {
        host::write_telemetry(w, runs.first().copied().unwrap_or(&[]))
    })?;
    for (k, run) in runs.iter().enumerate().skip(1) {
        let n = k + 1;
        if !matches!(first, Destination::File(_)) {
            eprintln!("host: run {n} (the restarted controller) not written: --out is not a file");
            continue;
        }
        let name = run_file(file, n);
        output::write_with(&Destination::of(&name)?, |w| host::write_telemetry(w, run))?;
        eprintln!(
            "host: run {n} (the restarted controller) written to {}",
            name.display()
        );
    }
    Ok(())
}

/// `dir/STEM.runK.EXT` for `dir/STEM.EXT`.
fn run_file(file: &std::path::Path, k: usize) -> PathBuf {
    let stem = file
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let name = match file.extension() {
        Some(ext) => format!("{stem}.run{k}.{}", ext.to_string_lossy()),
        None => format!("{stem}.run{k}"),
    };
    file.with_file_name(name)
}
