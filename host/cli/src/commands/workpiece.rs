//! `knack workpiece`: a workpiece of a family, as mesh and planned path.

use anyhow::{Context, Result};
use knack_formats::{output, path_csv, write_obj};
use knack_geometry::{workpiece, Family};
use std::path::PathBuf;

/// Draw a workpiece of a family: write DIR/part.obj and DIR/path.csv.
#[derive(clap::Args)]
pub struct Args {
    /// Workpiece family: lshape, window, ushape, tshape or freeform.
    #[arg(long)]
    family: Family,
    /// Seed of the draw.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Folder to write part.obj and path.csv into (made if missing).
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    /// Add the generator's ground-truth `segment` column to path.csv.
    #[arg(long)]
    with_truth: bool,
    #[command(flatten)]
    plot: crate::args::PlotArg,
}

pub fn run(args: Args) -> Result<()> {
    args.plot.check()?;
    let part = workpiece(args.family, args.seed);
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    write_obj(&args.out.join("part.obj"), &part.mesh)?;
    let path = part.path();
    let file = args.out.join("path.csv");
    if args.with_truth {
        let truth: Vec<_> = path
            .iter()
            .filter_map(|w| w.segment.map(|s| w.with_segment(s)))
            .collect();
        output::write_to(&file, |w| path_csv::write_tagged(w, &truth))?;
    } else {
        output::write_to(&file, |w| path_csv::write_planned(w, &path))?;
    }
    if let Some(plot) = &args.plot.plot {
        let truth: Vec<_> = path
            .iter()
            .filter_map(|w| w.segment.map(|s| w.with_segment(s)))
            .collect();
        let title = format!(
            "{} {}: {}; ground truth (blue straight, red corner)",
            args.family,
            args.seed,
            kinds(&part)
        );
        crate::plot::segments(plot, &title, &truth, Some((&part.mesh, &part.skeleton)))?;
    }
    let [edges, crossings] = part.skeleton.counts();
    eprintln!(
        "workpiece: {} {}: {} triangles, {} strokes ({}), {} waypoints, skeleton of {edges} edge nodes and {crossings} crossings -> {}",
        args.family,
        args.seed,
        part.mesh.triangles.len(),
        part.strokes.len(),
        kinds(&part),
        path.len(),
        args.out.display()
    );
    Ok(())
}

/// The strokes' shape kinds, as "raster, arc".
fn kinds(part: &knack_geometry::Workpiece) -> String {
    let mut kinds: Vec<&str> = part.strokes.iter().map(|s| s.kind).collect();
    kinds.dedup();
    kinds.join(", ")
}
