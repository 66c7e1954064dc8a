//! `knack segment`: every waypoint tagged straight or corner.

use crate::args::{positive, PlotArg};
use anyhow::Result;
use knack_core::SegmentClass;
use knack_formats::{output, path_csv, read_path_csv};
use knack_geometry::Segmenter;
use std::path::PathBuf;

/// Tag every waypoint straight or corner (SVD sliding window); write the tagged path CSV.
#[derive(clap::Args)]
pub struct Args {
    /// Path CSV (x,y,z,qw,qx,qy,qz,stroke[,segment]; metres); a `segment` column, if any, is
    /// replaced.
    #[arg(long, value_name = "PATH.csv")]
    path: PathBuf,
    /// Tagged path CSV to write (`-`: standard output).
    #[arg(long, value_name = "TAGGED.csv", default_value = "-")]
    out: PathBuf,
    /// Fitting window (and majority-vote window), metres of arc length.
    #[arg(long, default_value_t = Segmenter::default().window, value_name = "M", value_parser = positive)]
    window: f64,
    /// RMS distance from the window's principal line under which it is straight, metres.
    #[arg(long, default_value_t = Segmenter::default().threshold, value_name = "M", value_parser = positive)]
    threshold: f64,
    #[command(flatten)]
    plot: PlotArg,
}

pub fn run(args: Args) -> Result<()> {
    args.plot.check()?;
    let destination = knack_formats::Destination::of(&args.out)?;
    let planned = read_path_csv(&args.path)?;
    let segmenter = Segmenter {
        window: args.window,
        threshold: args.threshold,
        vote_window: args.window,
    };
    let tagged = segmenter.tag(&planned);
    if let Some(plot) = &args.plot.plot {
        crate::plot::segments(plot, &tagged)?;
    }
    output::write_with(&destination, |w| path_csv::write_tagged(w, &tagged))?;
    let corners = tagged
        .iter()
        .filter(|w| w.segment == SegmentClass::Corner)
        .count();
    eprintln!(
        "segment: {} waypoints: {} straight, {corners} corner",
        tagged.len(),
        tagged.len() - corners
    );
    Ok(())
}
