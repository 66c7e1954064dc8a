//! `knack segment`: every waypoint tagged straight or corner.

use crate::args::{positive, prepared_path, Classes, PlotArg, UnitsArg};
use anyhow::Result;
use knack_core::SegmentClass;
use knack_formats::{output, path_csv};
use knack_geometry::Segmenter;
use std::path::PathBuf;

/// Tag every waypoint straight or corner (the turn over a sliding window); write the tagged path CSV: the
/// path as prepared (metres, duplicates dropped, steps resampled to at most 2 mm) and tagged.
#[derive(clap::Args)]
pub struct Args {
    /// Path CSV (x,y,z,qw,qx,qy,qz,stroke[,segment]; metres, or see --units); a `segment`
    /// column, if any, is replaced.
    #[arg(long, value_name = "PATH.csv")]
    path: PathBuf,
    #[command(flatten)]
    units: UnitsArg,
    /// Tagged path CSV to write (`-`: standard output).
    #[arg(long, value_name = "TAGGED.csv", default_value = "-")]
    out: PathBuf,
    /// Arc length between the two directions compared (and of the majority vote), metres.
    #[arg(long, default_value_t = Segmenter::default().window, value_name = "M", value_parser = positive)]
    window: f64,
    /// Turn over the window at or above which a waypoint is a corner, degrees.
    #[arg(long, default_value_t = 30.0, value_name = "DEG", value_parser = crate::args::turn_degrees)]
    corner_turn: f64,
    #[command(flatten)]
    plot: PlotArg,
}

pub fn run(args: Args) -> Result<()> {
    args.plot.check()?;
    let destination = knack_formats::Destination::of(&args.out)?;
    let planned = prepared_path(&args.path, args.units, "segment", Classes::Replace)?;
    let segmenter = Segmenter {
        window: args.window,
        corner_turn: args.corner_turn.to_radians(),
        vote_window: args.window,
        ..Segmenter::default()
    };
    let tagged = segmenter.tag(&planned);
    if let Some(plot) = &args.plot.plot {
        let title = format!(
            "{}: segments (blue straight, red corner)",
            args.path.display()
        );
        crate::plot::segments(plot, &title, &tagged, None)?;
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
