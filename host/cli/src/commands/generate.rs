//! `knack generate`: a dataset of demonstrations simulated by knack, on workpieces of a family
//! or on the user's own parts.

use crate::args::LengthUnit;
use anyhow::Result;
use knack_geometry::{Family, Units};
use knack_learning::dataset::{generate, generate_from, read_parts, PartsSpec, Spec, Summary};
use knack_learning::recording::Recording;
use std::path::PathBuf;

/// Generate a dataset: DIR/{train,val,test}.npz (split 80/10/10 by workpiece) and
/// DIR/manifest.json. Byte-identical for any thread count.
#[derive(clap::Args)]
#[command(group(clap::ArgGroup::new("workpieces").required(true).args(["family", "from"])))]
pub struct Args {
    /// Workpiece family: lshape, window, ushape, tshape or freeform.
    #[arg(long)]
    family: Option<Family>,
    /// Folder of your own parts: NAME.obj, NAME.stl or NAME.ply with its path NAME.csv beside it, or
    /// subfolders NAME/ holding part.obj, part.stl or part.ply and path.csv. Object i is part i mod parts.
    #[arg(long, value_name = "DIR")]
    from: Option<PathBuf>,
    /// Unit of --from's path positions: m or mm [default: m; a path over 50 m across or beyond
    /// ±1000 m looks like millimetres and is refused until its unit is given].
    #[arg(long, value_enum, value_name = "UNIT", conflicts_with = "family")]
    units: Option<LengthUnit>,
    /// Demonstrations in all.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(1..))]
    count: u64,
    /// Seed of the workpieces and rules drawn.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Demonstrations (rule draws) per workpiece; splits are by workpiece.
    #[arg(long, default_value_t = 10, value_name = "N", value_parser = clap::value_parser!(u64).range(1..))]
    demos_per_object: u64,
    #[command(flatten)]
    robot: crate::args::RobotArg,
    /// Each demonstration runs on a robot of its own, drawn around --robot's (its rate and
    /// limits kept; lookahead, pace, body and gains drawn: docs/cli.md), for a model that
    /// meets any robot.
    #[arg(long)]
    vary_robot: bool,
    #[command(flatten)]
    device: Device,
    /// Dataset folder to write (made if missing; the four files in it are replaced).
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
}

/// How the demonstrations are recorded, as a teaching device would (docs/cli.md): every
/// controller tick exactly unless one of these is given.
#[derive(clap::Args)]
#[command(next_help_heading = "Recording")]
struct Device {
    /// Samples per second the device records (at most the robot's rate) [default: every tick].
    #[arg(long, value_name = "HZ")]
    record_hz: Option<f64>,
    /// Standard deviation of Gaussian noise on each position axis, metres.
    #[arg(
        long,
        value_name = "M",
        default_value_t = 0.0,
        hide_default_value = true
    )]
    position_noise: f64,
    /// Standard deviation of each component of a random rotation on each orientation, radians.
    #[arg(
        long,
        value_name = "RAD",
        default_value_t = 0.0,
        hide_default_value = true
    )]
    orientation_noise: f64,
    /// Amplitude of a hand's tremor wobble on the position (the reference's human noise),
    /// metres.
    #[arg(
        long,
        value_name = "M",
        default_value_t = 0.0,
        hide_default_value = true
    )]
    tremor: f64,
    /// Standard deviation of the time-stamp jitter, seconds (needs --record-hz).
    #[arg(
        long,
        value_name = "S",
        default_value_t = 0.0,
        hide_default_value = true
    )]
    time_jitter: f64,
    /// Each demonstration draws its own recording, for training on recordings of every
    /// quality: half exact, the others at a rate log-uniform between --record-hz and the
    /// robot's and each amount uniform between 0 and the one given.
    #[arg(long)]
    vary_recording: bool,
}

impl Device {
    /// The recording, checked against the robot's rate.
    fn recording(&self, robot: &knack_core::ControlParams) -> Result<Recording> {
        let recording = Recording {
            rate_hz: self.record_hz,
            position_noise: self.position_noise,
            orientation_noise: self.orientation_noise,
            tremor: self.tremor,
            time_jitter: self.time_jitter,
            varied: self.vary_recording,
        };
        recording.validate(robot.rate_hz)?;
        Ok(recording)
    }
}

pub fn run(args: Args) -> Result<()> {
    let started = std::time::Instant::now();
    let (summary, source) = match (&args.family, &args.from) {
        (Some(family), _) => (on_family(&args, *family)?, String::new()),
        (None, Some(folder)) => on_parts(&args, folder)?,
        (None, None) => anyhow::bail!("give --family or --from"),
    };
    eprintln!(
        "generate: {} demonstrations ({} / {} / {}) of {} workpieces{source} in {:.1} s, longest {} steps -> {}",
        args.count,
        summary.samples[0],
        summary.samples[1],
        summary.samples[2],
        summary.objects.iter().sum::<usize>(),
        started.elapsed().as_secs_f64(),
        summary.longest,
        args.out.display()
    );
    Ok(())
}

fn on_family(args: &Args, family: Family) -> Result<Summary> {
    let robot = args.robot.params("generate")?;
    let spec = Spec {
        family,
        count: args.count as usize,
        seed: args.seed,
        demos_per_object: args.demos_per_object as usize,
        recording: args.device.recording(&robot)?,
        robot,
        vary_robot: args.vary_robot,
    };
    Ok(with_progress(args.count, |progress| {
        generate(&spec, &args.out, progress)
    })?)
}

/// The data set on the parts in `folder`, and how the summary line names them.
fn on_parts(args: &Args, folder: &std::path::Path) -> Result<(Summary, String)> {
    let parts = read_parts(folder, args.units.map(Units::from))?;
    for notice in parts.parts.iter().flat_map(|p| &p.notices) {
        eprintln!("generate: notice: {notice}");
    }
    let robot = args.robot.params("generate")?;
    let spec = PartsSpec {
        parts: &parts,
        count: args.count as usize,
        seed: args.seed,
        demos_per_object: args.demos_per_object as usize,
        recording: args.device.recording(&robot)?,
        robot,
        vary_robot: args.vary_robot,
    };
    let summary = with_progress(args.count, |progress| {
        generate_from(&spec, &args.out, progress)
    })?;
    let source = format!(" ({} parts from {})", parts.parts.len(), folder.display());
    Ok((summary, source))
}

/// `make`'s result, with a progress bar over `count` demonstrations shown meanwhile.
fn with_progress<T>(count: u64, make: impl FnOnce(&(dyn Fn(u64) + Sync)) -> T) -> T {
    let bar = crate::progress::bar(count, "demonstrations");
    let made = make(&|n| bar.inc(n));
    bar.finish_and_clear();
    made
}
