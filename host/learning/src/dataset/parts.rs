//! A data set on the user's own parts (`knack generate --from DIR`).
//!
//! DIR holds the parts, each one either as a file pair `NAME.obj` (or `.stl`, `.ply`) with its path
//! `NAME.csv` beside it, or as a subfolder `NAME/` holding `part.obj` (or `.stl`, `.ply`) and
//! `path.csv`, as `knack workpiece --out DIR/NAME` writes it. Other files are left alone, and
//! so are names that start with a dot. Parts are taken in the byte order of their names.
//!
//! Object `i` is part `i mod parts`, with its own cloud sample and rule draws, so every part
//! serves `count / demos_per_object / parts` objects or one fewer. The split is by object, as
//! for a family: it holds out cloud samples and rule draws on the user's geometry, not the
//! geometry itself, so that even one part makes a data set to fine-tune on.

use super::{demos, demos_on, mix, objects_for, write, DatasetError, Draw, Object};
use crate::recording::Recording;
use knack_core::{ControlParams, Fnv64};
use knack_formats::text::read_regular;
use knack_formats::{read_mesh, read_path_csv, FileError, Mesh};
use knack_geometry::{CloudSpec, Preparation, PrepareError, Segmenter, Units};
use knack_live::{host_path, HostPath, PATH_CAPACITY};
use serde_json::{json, Map, Value};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// One of the user's parts: its mesh and its path, ready to simulate.
pub struct Part {
    /// The file stem or the subfolder's name.
    pub name: String,
    pub mesh_file: PathBuf,
    pub path_file: PathBuf,
    pub mesh: Mesh,
    pub path: Box<HostPath>,
    /// Whether every waypoint's class came from the file's `segment` column (else segmented).
    pub classes_given: bool,
    /// FNV-1a 64 of each file's bytes: mesh, path.
    pub digests: [u64; 2],
    /// What preparing the path repaired or changed, each naming its file and line.
    pub notices: Vec<String>,
}

/// The parts of a folder, in name order.
pub struct Parts {
    pub folder: PathBuf,
    /// The paths' unit as declared (`None`: metres, unless the numbers look like millimetres).
    pub units: Option<Units>,
    pub parts: Vec<Part>,
}

/// A data set to draw on `parts`: as a family's [`super::Spec`], with the parts for the family.
#[derive(Clone, Copy)]
pub struct PartsSpec<'a> {
    pub parts: &'a Parts,
    pub count: usize,
    pub seed: u64,
    pub demos_per_object: usize,
    /// The robot the demonstrations are simulated on.
    pub robot: ControlParams,
    /// Each demonstration runs on a robot of its own, drawn around `robot`.
    pub vary_robot: bool,
    /// How each demonstration is recorded.
    pub recording: Recording,
}

/// Where one part's files are, before they are read.
struct PartFiles {
    name: String,
    mesh: PathBuf,
    path: PathBuf,
}

/// Reads every part in `folder`, the paths in `units` (see [`Parts::units`]); the first file
/// that cannot be used is named.
pub fn read_parts(folder: &Path, units: Option<Units>) -> Result<Parts, FileError> {
    let parts = part_files(folder)?
        .into_iter()
        .map(|files| read_part(files, units))
        .collect::<Result<Vec<_>, _>>()?;
    Ok(Parts {
        folder: folder.to_path_buf(),
        units,
        parts,
    })
}

/// The folder's parts, by name: file pairs and subfolders.
fn part_files(folder: &Path) -> Result<Vec<PartFiles>, FileError> {
    let mut meshes = BTreeMap::new();
    let mut paths = BTreeMap::new();
    let mut found = BTreeMap::new();
    for (name, entry) in entries(folder)? {
        let io = |e| FileError::io(&entry, e);
        if std::fs::metadata(&entry).map_err(io)?.is_dir() {
            add(&mut found, subfolder_part(name, &entry)?)?;
            continue;
        }
        let (stem, ext) = match name.rsplit_once('.') {
            Some((stem, ext)) if !stem.is_empty() => (stem.to_string(), ext.to_lowercase()),
            _ => continue,
        };
        match ext.as_str() {
            "obj" | "stl" | "ply" => add_file(&mut meshes, stem, entry, "mesh")?,
            "csv" => add_file(&mut paths, stem, entry, "path")?,
            _ => {}
        }
    }
    for part in paired(folder, meshes, paths)? {
        add(&mut found, part)?;
    }
    if found.is_empty() {
        return Err(FileError::unusable(
            folder,
            "holds no parts: expected NAME.obj, NAME.stl or NAME.ply with its path NAME.csv \
             beside it, or a subfolder NAME/ with part.obj, part.stl or part.ply and path.csv",
        ));
    }
    Ok(found.into_values().collect())
}

/// The folder's entries as (name, path), in name order, leaving out names that start with a dot.
fn entries(folder: &Path) -> Result<Vec<(String, PathBuf)>, FileError> {
    let io = |e| FileError::io(folder, e);
    let mut out = Vec::new();
    for entry in std::fs::read_dir(folder).map_err(io)? {
        let entry = entry.map_err(io)?;
        let name = entry.file_name().to_string_lossy().into_owned();
        if !name.starts_with('.') {
            out.push((name, entry.path()));
        }
    }
    out.sort();
    Ok(out)
}

fn add(found: &mut BTreeMap<String, PartFiles>, part: PartFiles) -> Result<(), FileError> {
    if let Some(other) = found.get(&part.name) {
        return Err(FileError::unusable(
            &part.mesh,
            format!(
                "a second part named {:?}: {} is one already; rename one of them",
                part.name,
                other.mesh.display()
            ),
        ));
    }
    found.insert(part.name.clone(), part);
    Ok(())
}

/// Adds a part's mesh or path (`what`), refusing a second one for the same part.
fn add_file(
    files: &mut BTreeMap<String, PathBuf>,
    stem: String,
    file: PathBuf,
    what: &str,
) -> Result<(), FileError> {
    if let Some(other) = files.get(&stem) {
        let why = format!(
            "a second {what} for part {stem:?} ({} is one): keep one",
            other.display()
        );
        return Err(FileError::unusable(&file, why));
    }
    files.insert(stem, file);
    Ok(())
}

/// Each mesh with the path of the same stem; a mesh or path left over is refused by name.
fn paired(
    folder: &Path,
    meshes: BTreeMap<String, PathBuf>,
    mut paths: BTreeMap<String, PathBuf>,
) -> Result<Vec<PartFiles>, FileError> {
    let mut out = Vec::new();
    for (name, mesh) in meshes {
        let Some(path) = paths.remove(&name) else {
            let expected = folder.join(format!("{name}.csv"));
            return Err(without_path(&mesh, &expected));
        };
        out.push(PartFiles { name, mesh, path });
    }
    if let Some((name, path)) = paths.into_iter().next() {
        let expected = format!("{name}.obj, {name}.stl or {name}.ply");
        return Err(without_mesh(&path, &expected));
    }
    Ok(out)
}

/// A part as `knack workpiece --out` writes it: `part.obj` (or `part.stl`, `part.ply`), and
/// `path.csv`.
fn subfolder_part(name: String, dir: &Path) -> Result<PartFiles, FileError> {
    let path = dir.join("path.csv");
    let mut meshes = ["part.obj", "part.stl", "part.ply"]
        .map(|f| dir.join(f))
        .into_iter()
        .filter(|m| m.is_file());
    let mesh = meshes.next();
    if let (Some(one), Some(second)) = (&mesh, meshes.next()) {
        let what = format!(
            "a second mesh for part {name:?} ({} is one): keep one",
            one.display()
        );
        return Err(FileError::unusable(&second, what));
    }
    match (mesh, path.is_file()) {
        (Some(mesh), true) => Ok(PartFiles { name, mesh, path }),
        (Some(mesh), false) => Err(without_path(&mesh, &path)),
        (None, true) => Err(without_mesh(&path, "part.obj, part.stl or part.ply")),
        (None, false) => Err(FileError::unusable(
            dir,
            "a subfolder of parts must hold a part: part.obj, part.stl or part.ply, and \
             path.csv (as knack workpiece --out writes them)",
        )),
    }
}

fn without_path(mesh: &Path, expected: &Path) -> FileError {
    let what = format!(
        "a mesh without its path: expected {} beside it",
        expected.display()
    );
    FileError::unusable(mesh, what)
}

fn without_mesh(path: &Path, expected: &str) -> FileError {
    FileError::unusable(
        path,
        format!("a path without its mesh: expected {expected} beside it"),
    )
}

/// Reads a part's mesh and path, the path prepared as every command prepares it
/// (`knack_geometry::prepare`); classes from the path's `segment` column when every waypoint
/// has one, else from segmentation.
fn read_part(files: PartFiles, units: Option<Units>) -> Result<Part, FileError> {
    let mesh_digest = digest(&read_regular(&files.mesh)?);
    let mesh = read_mesh(&files.mesh)?;
    let path_bytes = read_regular(&files.path)?;
    let planned = read_path_csv(&files.path)?;
    let classes_given = planned.iter().all(|w| w.segment.is_some());
    let preparation = Preparation {
        units,
        capacity: PATH_CAPACITY,
    };
    let prepared = preparation
        .prepare(planned)
        .map_err(|e| refused(&files.path, &path_bytes, &e))?;
    let notices = prepared
        .notices
        .iter()
        .map(|n| n.describe(|index| line_of(&files.path, &path_bytes, index)))
        .collect();
    let tagged = Segmenter::default().tag_missing(&prepared.waypoints);
    let path = host_path(&tagged)
        .map_err(|e| FileError::unusable(&files.path, format!("prepared path refused: {e}")))?;
    Ok(Part {
        name: files.name,
        mesh_file: files.mesh,
        path_file: files.path,
        mesh,
        path,
        classes_given,
        digests: [mesh_digest, digest(&path_bytes)],
        notices,
    })
}

/// FNV-1a 64 of a file's bytes.
fn digest(bytes: &[u8]) -> u64 {
    let mut fnv = Fnv64::new();
    fnv.write(bytes);
    fnv.finish()
}

/// The preparation's refusal, naming the line of the waypoint refused when there is one.
fn refused(file: &Path, bytes: &[u8], e: &PrepareError) -> FileError {
    let hint = match e {
        PrepareError::LooksLikeMillimetres { .. } => {
            "; pass --units mm if they are millimetres (or --units m to read them as metres)"
        }
        _ => "",
    };
    match e.index() {
        Some(index) => FileError::invalid(
            file,
            knack_formats::path_csv::waypoint_line(bytes, index),
            e.to_string(),
        ),
        None => FileError::unusable(file, format!("{e}{hint}")),
    }
}

/// `file:line` of waypoint `index`, for a notice.
fn line_of(file: &Path, bytes: &[u8], index: usize) -> String {
    format!(
        "{}:{}",
        file.display(),
        knack_formats::path_csv::waypoint_line(bytes, index)
    )
}

impl PartsSpec<'_> {
    /// The index of the part object `index` is drawn on: the parts in turn.
    pub fn part_index(&self, index: usize) -> usize {
        index % self.parts.parts.len().max(1)
    }

    /// A file name as the manifest lists it: relative to the folder.
    fn relative(&self, file: &Path) -> String {
        let name = file.strip_prefix(&self.parts.folder).unwrap_or(file);
        name.to_string_lossy().replace('\\', "/")
    }

    fn part_entry(&self, part: &Part) -> Value {
        let [mesh, path] = part.digests.map(|d| format!("{d:#018x}"));
        json!({
            "name": part.name,
            "mesh": self.relative(&part.mesh_file),
            "path": self.relative(&part.path_file),
            "mesh_fnv1a64": mesh,
            "path_fnv1a64": path,
            "triangles": part.mesh.triangles.len(),
            "waypoints": part.path.len(),
            "notices": part.notices,
            "classes": if part.classes_given { "file" } else { "segmented" },
        })
    }
}

impl Draw for PartsSpec<'_> {
    fn objects(&self) -> usize {
        objects_for(self.count, self.demos_per_object)
    }

    fn demos_on(&self, index: usize) -> usize {
        demos_on(self.count, self.demos_per_object, index)
    }

    fn seed(&self) -> u64 {
        self.seed
    }

    fn robots(&self) -> super::Robots {
        super::Robots {
            base: self.robot,
            varied: self.vary_robot,
        }
    }

    fn recording(&self) -> Recording {
        self.recording
    }

    fn object(&self, index: usize, cloud: &CloudSpec) -> Result<Object, DatasetError> {
        let part = &self.parts.parts[self.part_index(index)];
        let cloud = cloud.cloud(&part.mesh, mix(self.seed, index, 1));
        // The user's parts: their own skeletons for the features; no proximity rules drawn
        // (their paths carry no plan distances to run one on).
        let made = demos(
            &part.path,
            &super::mesh_skeleton(&part.mesh),
            (self.robots(), self.recording),
            self.demos_on(index),
            (self.seed, index, [false; 2]),
        );
        let demos = made.map_err(|e| {
            let what = match e {
                DatasetError::Object { what, .. } => what,
                e => e.to_string(),
            };
            FileError::unusable(&part.path_file, format!("object {index}: {what}"))
        })?;
        Ok(Object { cloud, demos })
    }

    fn describe(&self, splits: &[Vec<usize>; 3]) -> Map<String, Value> {
        let of = |ids: &Vec<usize>| ids.iter().map(|&i| self.part_index(i)).collect::<Vec<_>>();
        let spec = json!({
            "family": "parts",
            "from": self.parts.folder.to_string_lossy(),
            "count": self.count,
            "seed": self.seed,
            "demos_per_object": self.demos_per_object,
            "robot": self.robot,
            "vary_robot": self.vary_robot,
            "units": match self.parts.units {
                Some(Units::Millimetres) => "mm",
                _ => "m",
            },
        });
        let entries: Vec<Value> = self
            .parts
            .parts
            .iter()
            .map(|p| self.part_entry(p))
            .collect();
        let source = json!({
            "parts": entries,
            "object_parts": {"train": of(&splits[0]), "val": of(&splits[1]), "test": of(&splits[2])},
        });
        Map::from_iter([("spec".to_string(), spec), ("source".to_string(), source)])
    }
}

/// Generates the data set on the parts into `out` (see [`super::generate`]): at least three
/// objects, and one for each part.
pub fn generate_from(
    spec: &PartsSpec,
    out: &Path,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<write::Summary, DatasetError> {
    let objects = spec.objects();
    let (count, per) = (spec.count, spec.demos_per_object);
    if objects < 3 {
        return Err(DatasetError::TooFewObjects {
            count,
            per,
            objects,
        });
    }
    let parts = spec.parts.parts.len();
    if parts == 0 {
        let folder = &spec.parts.folder;
        return Err(FileError::unusable(folder, "holds no parts").into());
    }
    if objects < parts {
        return Err(DatasetError::FewerObjectsThanParts {
            count,
            per,
            objects,
            parts,
        });
    }
    write::write_dataset(spec, &CloudSpec::default(), out, progress)
}
