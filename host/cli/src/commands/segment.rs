//! `knack segment`: every waypoint tagged straight or corner, and with a part's mesh, with its
//! distances to the part's skeleton nodes.

use crate::args::{positive, prepared_path, Classes, PlotArg, UnitsArg};
use anyhow::{Context, Result};
use knack_core::{SegmentClass, Waypoint};
use knack_formats::Mesh;
use knack_formats::{output, path_csv};
use knack_geometry::skeleton::{NodeKind, Skeleton, SKELETON_CELL};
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
    /// The part's mesh (OBJ, STL or PLY, in the path's units): each waypoint is tagged with its
    /// plan distance to the nearest skeleton node of each type (the `edge_distance` and
    /// `crossing_distance` columns) from the skeleton of the mesh's section at middle depth
    /// [default: none; distances in the path file, if any, are kept].
    #[arg(long, value_name = "PART.obj")]
    cad: Option<PathBuf>,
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
    let mut tagged = segmenter.tag(&planned);
    let part = match &args.cad {
        Some(file) => {
            let mesh = args.units.read_mesh(file)?;
            let skeleton = Skeleton::of_mesh(&mesh, SKELETON_CELL)
                .with_context(|| format!("{}: no skeleton", file.display()))?;
            skeleton.tag(&mut tagged);
            Some((mesh, skeleton))
        }
        None => None,
    };
    if let Some(plot) = &args.plot.plot {
        let title = format!(
            "{}: segments (blue straight, red corner)",
            args.path.display()
        );
        let part = part.as_ref().map(|(m, s): &(Mesh, Skeleton)| (m, s));
        crate::plot::segments(plot, &title, &tagged, part)?;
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
    if let Some((_, skeleton)) = &part {
        let [edges, crossings] = skeleton.counts();
        let near = |kind: NodeKind| {
            let pick = |w: &Waypoint| match kind {
                NodeKind::Edge => w.proximity.edge,
                NodeKind::Crossing => w.proximity.crossing,
            };
            tagged.iter().map(pick).fold(f32::INFINITY, f32::min)
        };
        eprintln!(
            "segment: skeleton of {edges} edge nodes and {crossings} crossings; the path passes \
             within {:.1} mm of an edge node and {:.1} mm of a crossing",
            1e3 * near(NodeKind::Edge),
            1e3 * near(NodeKind::Crossing)
        );
    }
    Ok(())
}
