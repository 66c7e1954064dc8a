//! `knack infer`: the rules a demonstration shows.

use crate::args::{print_json, ModelArg};
use anyhow::Result;
use knack_formats::rules_json::RulesFile;
use knack_formats::{read_mesh, read_trajectory_csv};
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
    /// The demonstration's workpiece mesh (.obj or .stl, metres).
    #[arg(long, value_name = "PART.obj")]
    cad: PathBuf,
}

pub fn run(args: Args) -> Result<()> {
    let model = args.model.load()?;
    let demo = read_trajectory_csv(&args.traj)?;
    let cad = read_mesh(&args.cad)?;
    let inferred = model.infer_demonstration(&demo, &cad)?;
    print_json(&RulesFile::new(&inferred.rules, Some(&inferred.confidence)))
}
