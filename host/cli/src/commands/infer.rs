//! `knack infer`: the rules a demonstration shows.

use crate::args::{
    print_json, read_demonstration, warn_of_unusual, ModelArg, RecordingArgs, RobotArg, UnitsArg,
};
use anyhow::{Context, Result};
use knack_formats::read_mesh;
use knack_formats::rules_json::RulesFile;
use std::path::PathBuf;

/// Infer the rules of a demonstration (trajectory CSV) on its workpiece (mesh); rules JSON
/// with a confidence per rule on standard output.
#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    model: ModelArg,
    /// Demonstration trajectory CSV: columns t,x,y,z,qw,qx,qy,qz first (seconds, metres,
    /// quaternion w-first); knack's own trajectory CSV qualifies.
    #[arg(long, value_name = "TRAJ.csv")]
    traj: PathBuf,
    /// The demonstration's workpiece mesh (.obj, .stl or .ply, metres).
    #[arg(long, value_name = "PART.obj")]
    cad: PathBuf,
    /// The robot the demonstration ran on: its nominal speed is the pace the demonstration is
    /// measured against.
    #[command(flatten)]
    robot: RobotArg,
    /// Unit of the demonstration's positions: m or mm [default: m].
    #[arg(long, value_enum, value_name = "UNIT")]
    units: Option<crate::args::LengthUnit>,
    #[command(flatten)]
    recording: RecordingArgs,
}

pub fn run(args: Args) -> Result<()> {
    let model = args.model.load()?;
    let robot = args.robot.params("infer")?;
    let units = UnitsArg { units: args.units };
    let (demo, pace) = read_demonstration(&args.traj, units, &args.recording, &robot)?;
    let cad = read_mesh(&args.cad)?;
    let inferred = model
        .infer_demonstration(&demo, &cad, pace)
        .with_context(|| args.traj.display().to_string())?;
    warn_of_unusual("infer", &args.traj, &inferred);
    print_json(&RulesFile::new(&inferred.rules, Some(&inferred.confidence)))
}
