//! `knack import-maskplanner`: a MaskPlanner / PaintNet trajectory as a path CSV.

use anyhow::Result;
use knack_formats::maskplanner::read_maskplanner;
use knack_formats::{output, path_csv};
use std::path::PathBuf;

/// Convert a MaskPlanner / PaintNet trajectory.txt (X;Y;Z;A;B;C;strokeId: millimetres, Euler
/// degrees, spray direction R·[1,0,0] with R = from_euler('yzx', [B, C, A])) into a path CSV.
#[derive(clap::Args)]
pub struct Args {
    /// The trajectory.txt to read.
    #[arg(value_name = "TRAJECTORY.txt")]
    trajectory: PathBuf,
    /// Path CSV to write (`-`: standard output).
    #[arg(long, value_name = "PATH.csv")]
    out: PathBuf,
}

pub fn run(args: Args) -> Result<()> {
    let planned = read_maskplanner(&args.trajectory)?;
    output::write_to(&args.out, |w| path_csv::write_planned(w, &planned))?;
    eprintln!(
        "import-maskplanner: {} waypoints -> {}",
        planned.len(),
        args.out.display()
    );
    Ok(())
}
