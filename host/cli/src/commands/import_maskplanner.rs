//! `knack import-maskplanner`: a MaskPlanner / PaintNet trajectory as a path CSV, or a whole
//! PaintNet object folder as a part (`part.obj` in metres and `path.csv`).

use anyhow::{bail, Result};
use knack_formats::maskplanner::read_maskplanner;
use knack_formats::mesh::is_mesh_file;
use knack_formats::{output, path_csv, read_mesh_scaled, write_obj, FileError, PlannedWaypoint};
use knack_geometry::{Preparation, Segmenter, Units};
use knack_live::PATH_CAPACITY;
use std::path::{Path, PathBuf};

/// Convert a MaskPlanner / PaintNet trajectory.txt (X;Y;Z;A;B;C;strokeId: millimetres, Euler
/// degrees, spray direction R·[1,0,0] with R = from_euler('yzx', [B, C, A])) into a path CSV; or
/// a PaintNet object folder (NAME.obj, NAME_norm.obj, trajectory.txt) into a part folder:
/// part.obj in metres and path.csv, as `knack generate --from` reads them.
#[derive(clap::Args)]
pub struct Args {
    /// The trajectory.txt to read, or a PaintNet object folder holding one and its mesh.
    #[arg(value_name = "TRAJECTORY.txt|DIR")]
    source: PathBuf,
    /// Path CSV to write (`-`: standard output); for a folder, the part folder to write
    /// (created if missing; its part.obj and path.csv are replaced).
    #[arg(long, value_name = "PATH.csv|DIR")]
    out: PathBuf,
    /// Tag every waypoint straight or corner (as `knack segment` does, after the same
    /// preparation: duplicates dropped, steps resampled to at most 2 mm).
    #[arg(long)]
    segment: bool,
}

pub fn run(args: Args) -> Result<()> {
    if args.source.is_dir() {
        return import_folder(&args);
    }
    let destination = knack_formats::Destination::of(&args.out)?;
    let planned = read_maskplanner(&args.source)?;
    let written = written(&args.source, planned, args.segment)?;
    output::write_with(&destination, |w| written.write(w))?;
    eprintln!(
        "import-maskplanner: {} -> {}",
        written.describe(),
        args.out.display()
    );
    Ok(())
}

/// A PaintNet object folder: its trajectory and its mesh (millimetres, as PaintNet's are),
/// both read and converted before anything is written.
fn import_folder(args: &Args) -> Result<()> {
    let trajectory = args.source.join("trajectory.txt");
    if !trajectory.is_file() {
        bail!(FileError::unusable(
            &args.source,
            "a PaintNet object folder holds trajectory.txt; this one does not"
        ));
    }
    let mesh_file = object_mesh(&args.source)?;
    let mesh = read_mesh_scaled(&mesh_file, 1e-3)?;
    let written = written(&trajectory, read_maskplanner(&trajectory)?, args.segment)?;
    if args.out.exists() && !args.out.is_dir() {
        bail!(FileError::unusable(
            &args.out,
            "is not a folder (a folder's import is a part folder)"
        ));
    }
    std::fs::create_dir_all(&args.out).map_err(|e| FileError::io(&args.out, e))?;
    let path_file = args.out.join("path.csv");
    output::write_to(&path_file, |w| written.write(w))?;
    write_obj(&args.out.join("part.obj"), &mesh)?;
    eprintln!(
        "import-maskplanner: {} and {} (mm to m: {} triangles) -> {}",
        written.describe(),
        mesh_file.display(),
        mesh.triangles.len(),
        args.out.display()
    );
    Ok(())
}

/// The object's mesh: the one mesh file in the folder that is not PaintNet's normalised copy
/// (`NAME_norm.obj`).
fn object_mesh(folder: &Path) -> Result<PathBuf> {
    let mut meshes = Vec::new();
    for entry in std::fs::read_dir(folder).map_err(|e| FileError::io(folder, e))? {
        let path = entry.map_err(|e| FileError::io(folder, e))?.path();
        let stem = path.file_stem().map(|s| s.to_string_lossy().into_owned());
        if path.is_file() && is_mesh_file(&path) && !stem.is_some_and(|s| s.ends_with("_norm")) {
            meshes.push(path);
        }
    }
    meshes.sort();
    match meshes.as_slice() {
        [one] => Ok(one.clone()),
        [] => bail!(FileError::unusable(
            folder,
            "holds no mesh: expected NAME.obj (or .stl, .ply) beside trajectory.txt \
             (NAME_norm.obj, PaintNet's normalised copy, is not used)"
        )),
        [first, second, ..] => bail!(FileError::unusable(
            folder,
            format!(
                "holds more than one mesh ({} and {}): keep the object's own",
                first.display(),
                second.display()
            )
        )),
    }
}

/// What an import writes: the planned waypoints as read, or the prepared path tagged.
enum Written {
    Planned(Vec<PlannedWaypoint>),
    Tagged(Vec<knack_core::Waypoint>),
}

fn written(file: &Path, planned: Vec<PlannedWaypoint>, segment: bool) -> Result<Written> {
    if !segment {
        return Ok(Written::Planned(planned));
    }
    let preparation = Preparation {
        units: Some(Units::Metres),
        capacity: PATH_CAPACITY,
    };
    let prepared = preparation
        .prepare(planned)
        .map_err(|e| FileError::unusable(file, e.to_string()))?;
    for notice in &prepared.notices {
        let place = |index| format!("{} waypoint {index}", file.display());
        eprintln!("import-maskplanner: notice: {}", notice.describe(place));
    }
    Ok(Written::Tagged(
        Segmenter::default().tag(&prepared.waypoints),
    ))
}

impl Written {
    fn write(&self, w: &mut dyn std::io::Write) -> std::io::Result<()> {
        match self {
            Written::Planned(p) => path_csv::write_planned(w, p),
            Written::Tagged(t) => path_csv::write_tagged(w, t),
        }
    }

    fn describe(&self) -> String {
        match self {
            Written::Planned(p) => format!("{} waypoints", p.len()),
            Written::Tagged(t) => {
                let corners = t
                    .iter()
                    .filter(|w| w.segment == knack_core::SegmentClass::Corner)
                    .count();
                format!("{} waypoints tagged ({corners} corner)", t.len())
            }
        }
    }
}
