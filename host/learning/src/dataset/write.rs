//! The dataset on disk: `{train,val,test}.npz` and `manifest.json`, readable by numpy alone.
//!
//! Each split streams through an [`NpzStream`]: objects are made a batch at a time (in
//! parallel, collected in order) and appended, so memory holds one batch, not the dataset.
//! Everything is written into a temporary folder inside `out` and moved into place at the end.

use super::{split, DatasetError, Draw, Object, GENERATOR_VERSION};
use crate::features::{CORNER_FLAG, FEATURES, FEATURE_NAMES, SAMPLE_SPACING};
use crate::labels::{class_index, class_names, proximity_class_names};
use knack_formats::npz::{ArrayId, NpzStream};
use knack_formats::{output, FileError};
use knack_geometry::{CloudSpec, Segmenter};
use rayon::prelude::*;
use serde_json::json;
use std::io::Read;
use std::path::{Path, PathBuf};

/// Names, in order, of the arrays in each split's `.npz`.
pub const ARRAYS: [&str; 15] = [
    "features",
    "offsets",
    "object",
    "velocity_class",
    "velocity_value",
    "orientation_class",
    "orientation_value",
    "proximity_class",
    "proximity_value",
    "proximity_threshold",
    "points",
    "sa1_centroids",
    "sa1_groups",
    "sa2_centroids",
    "sa2_groups",
];

/// Objects made at once: enough to keep every core busy, few enough to keep memory flat.
const BATCH: usize = 32;

/// What was written.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Summary {
    pub samples: [usize; 3],
    pub objects: [usize; 3],
    pub steps: [usize; 3],
    pub longest: usize,
}

/// Per feature column: mean and standard deviation.
type Statistics = ([f64; FEATURES], [f64; FEATURES]);

/// One split's arrays, in [`ARRAYS`] order.
struct SplitWriter {
    npz: NpzStream,
    ids: [ArrayId; 15],
    offset: i64,
    objects: usize,
    samples: usize,
    longest: usize,
}

impl SplitWriter {
    fn new(dir: &Path, cloud: &CloudSpec) -> Result<Self, FileError> {
        let mut npz = NpzStream::new(dir);
        let [l1, l2] = cloud.levels;
        let ids = [
            npz.array::<f32>(ARRAYS[0], &[FEATURES])?,
            npz.array::<i64>(ARRAYS[1], &[])?,
            npz.array::<i64>(ARRAYS[2], &[])?,
            npz.array::<i64>(ARRAYS[3], &[])?,
            npz.array::<f32>(ARRAYS[4], &[])?,
            npz.array::<i64>(ARRAYS[5], &[])?,
            npz.array::<f32>(ARRAYS[6], &[])?,
            npz.array::<i64>(ARRAYS[7], &[])?,
            npz.array::<f32>(ARRAYS[8], &[])?,
            npz.array::<f32>(ARRAYS[9], &[])?,
            npz.array::<f32>(ARRAYS[10], &[cloud.points, 3])?,
            npz.array::<i32>(ARRAYS[11], &[l1.centroids])?,
            npz.array::<i32>(ARRAYS[12], &[l1.centroids, l1.samples])?,
            npz.array::<i32>(ARRAYS[13], &[l2.centroids])?,
            npz.array::<i32>(ARRAYS[14], &[l2.centroids, l2.samples])?,
        ];
        let offsets = ids[1];
        let mut w = Self {
            npz,
            ids,
            offset: 0,
            objects: 0,
            samples: 0,
            longest: 0,
        };
        w.npz
            .push(offsets, &[0i64])
            .map_err(|e| FileError::io(dir, e))?;
        Ok(w)
    }

    fn push(&mut self, o: &Object) -> std::io::Result<()> {
        let [features, offsets, object, vc, vv, oc, ov, pc, pv, pt, points, c1, g1, c2, g2] =
            self.ids;
        let index = self.objects as i64;
        for d in &o.demos {
            self.npz.push(features, d.features.as_flattened())?;
            self.offset += d.features.len() as i64;
            self.npz.push(offsets, &[self.offset])?;
            self.npz.push(object, &[index])?;
            self.npz
                .push(vc, &[class_index(d.rules[0].target) as i64])?;
            self.npz.push(vv, &[d.rules[0].value])?;
            self.npz
                .push(oc, &[class_index(d.rules[1].target) as i64])?;
            self.npz.push(ov, &[d.rules[1].value])?;
            self.npz
                .push(pc, &[class_index(d.rules[2].target) as i64])?;
            self.npz.push(pv, &[d.rules[2].value])?;
            self.npz.push(pt, &[d.rules[2].threshold])?;
            self.longest = self.longest.max(d.features.len());
        }
        let ints = |v: &[u32]| v.iter().map(|&i| i as i32).collect::<Vec<i32>>();
        self.npz.push(points, o.cloud.points.as_flattened())?;
        self.npz.push(c1, &ints(&o.cloud.centroids[0]))?;
        self.npz.push(g1, &ints(&o.cloud.groups[0]))?;
        self.npz.push(c2, &ints(&o.cloud.centroids[1]))?;
        self.npz.push(g2, &ints(&o.cloud.groups[1]))?;
        self.objects += 1;
        self.samples += o.demos.len();
        Ok(())
    }

    /// Each array's shape as the manifest lists it.
    fn shapes(&self, cloud: &CloudSpec) -> serde_json::Value {
        let [l1, l2] = cloud.levels;
        let (steps, n, o) = (self.offset as usize, self.samples, self.objects);
        json!({
            "features": [steps, FEATURES], "offsets": [n + 1],
            "object": [n], "velocity_class": [n],
            "velocity_value": [n], "orientation_class": [n],
            "orientation_value": [n], "proximity_class": [n], "proximity_value": [n],
            "proximity_threshold": [n], "points": [o, cloud.points, 3],
            "sa1_centroids": [o, l1.centroids], "sa1_groups": [o, l1.centroids, l1.samples],
            "sa2_centroids": [o, l2.centroids], "sa2_groups": [o, l2.centroids, l2.samples],
        })
    }

    /// Mean and standard deviation of each feature column but the corner flag (left raw: mean
    /// 0, deviation 1), read back from what was written: every value over the row count,
    /// summed in row order.
    fn statistics(&mut self) -> std::io::Result<Statistics> {
        let rows = self.offset as usize;
        let n = rows.max(1) as f64;
        let mut mean = [0.0; FEATURES];
        let mut var = [0.0; FEATURES];
        for pass in 0..2 {
            let mut reader = self.npz.read_back(self.ids[0])?;
            let mut row = [0u8; 4 * FEATURES];
            for _ in 0..rows {
                reader.read_exact(&mut row)?;
                for k in 0..CORNER_FLAG {
                    let b = [row[4 * k], row[4 * k + 1], row[4 * k + 2], row[4 * k + 3]];
                    let x = f64::from(f32::from_le_bytes(b));
                    if pass == 0 {
                        mean[k] += x / n;
                    } else {
                        var[k] += (x - mean[k]).powi(2) / n;
                    }
                }
            }
        }
        var[CORNER_FLAG] = 1.0;
        Ok((mean, var.map(spread)))
    }
}

/// The standard deviation a column is divided by, from its variance: 1 for a column that is
/// (nearly) constant, such as `crossing_near` on parts without crossings, where dividing by a
/// tiny deviation folds huge weights into the first conv and the graph's runtimes round apart.
fn spread(variance: f64) -> f64 {
    let std = variance.sqrt();
    if std < 1e-6 {
        1.0
    } else {
        std
    }
}

/// The robots as manifests and model metadata carry them: the robot's parameters, their
/// fingerprint (`ControlParams::fingerprint`, 16 hex digits), the nominal speed the features
/// divide by, and whether each demonstration ran on a robot of its own drawn around it
/// (`varied`; then the parameters are those it was drawn around, and each demonstration's
/// features carry its own).
pub fn robot_entry(robots: &super::Robots) -> serde_json::Value {
    let robot = &robots.base;
    json!({
        "fingerprint": format!("{:016x}", robot.fingerprint()),
        "nominal_speed_m_s": robot.nominal_speed(),
        "params": robot,
        "varied": robots.varied,
    })
}

/// Removes a folder when dropped (the temporary one, whatever happens).
struct TempDir(PathBuf);

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

pub(crate) fn write_dataset(
    draw: &impl Draw,
    cloud: &CloudSpec,
    out: &Path,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<Summary, DatasetError> {
    let place = Placement::of(out)?;
    let out = place.out.as_path();
    let tmp = TempDir(place.staging(std::process::id())?);
    sweep_dead_runs(out);
    std::fs::create_dir_all(&tmp.0).map_err(|e| FileError::io(&tmp.0, e))?;
    let names = ["train", "val", "test"];
    let mut summary = Summary {
        samples: [0; 3],
        objects: [0; 3],
        steps: [0; 3],
        longest: 0,
    };
    let mut shapes = serde_json::Map::new();
    let mut stats = None;
    let splits = split(draw.objects(), draw.seed());
    for (k, ids) in splits.iter().enumerate() {
        let mut w = SplitWriter::new(&tmp.0, cloud)?;
        let file = tmp.0.join(format!("{}.npz", names[k]));
        let io = |e| FileError::io(&file, e);
        for batch in ids.chunks(BATCH) {
            let made: Vec<Object> = batch
                .par_iter()
                .map(|&i| {
                    let o = draw.object(i, cloud);
                    progress(draw.demos_on(i) as u64);
                    o
                })
                .collect::<Result<_, _>>()?;
            for o in &made {
                w.push(o).map_err(io)?;
            }
        }
        summary.samples[k] = w.samples;
        summary.objects[k] = w.objects;
        summary.steps[k] = w.offset as usize;
        summary.longest = summary.longest.max(w.longest);
        if k == 0 {
            stats = Some(w.statistics().map_err(io)?);
        }
        shapes.insert(names[k].into(), w.shapes(cloud));
        let f = std::fs::File::create(&file).map_err(io)?;
        w.npz.finish(f).map_err(io)?.sync_all().map_err(io)?;
    }
    let (mean, std) = stats.unwrap_or(([0.0; FEATURES], [1.0; FEATURES]));
    let mut manifest = json!({
        "generator": "knack generate",
        "generator_version": GENERATOR_VERSION,
        "knack_version": env!("CARGO_PKG_VERSION"),
        "robot": robot_entry(&draw.robots()),
        "recording": draw.recording(),
        "segmentation": format!("{:?}", Segmenter::default()),
        "sample_spacing_m": SAMPLE_SPACING,
        "features": FEATURE_NAMES,
        "feature_mean": mean,
        "feature_std": std,
        "classes": class_names(),
        "proximity_classes": proximity_class_names(),
        "cloud": cloud,
        "arrays": ARRAYS,
        "shapes": shapes,
        "summary": summary,
    });
    if let Some(keys) = manifest.as_object_mut() {
        keys.extend(draw.describe(&splits));
    }
    let text = serde_json::to_string_pretty(&manifest).unwrap_or_default();
    let manifest_file = tmp.0.join("manifest.json");
    std::fs::write(&manifest_file, text).map_err(|e| FileError::io(&manifest_file, e))?;
    if place.inside {
        replace_files(&tmp.0, out)?;
    } else {
        move_into_place(&tmp.0, out)?;
    }
    Ok(summary)
}

/// Where a data set goes and where it is made.
struct Placement {
    /// The folder, resolved (a link followed, `.` named) when it exists.
    out: PathBuf,
    /// Made inside `out`, not beside it: `out` is a mount point, which a rename cannot move.
    inside: bool,
}

impl Placement {
    /// Checked before anything is generated: `out` is a folder or does not exist yet.
    fn of(out: &Path) -> Result<Self, DatasetError> {
        match std::fs::metadata(out) {
            Ok(m) if m.is_dir() => {
                let out = out.canonicalize().map_err(|e| FileError::io(out, e))?;
                let inside = out.parent().is_none_or(|parent| {
                    use std::os::unix::fs::MetadataExt;
                    std::fs::metadata(parent).map_or(true, |p| p.dev() != m.dev())
                });
                Ok(Self { out, inside })
            }
            Ok(_) => {
                Err(FileError::unusable(out, "is not a folder (a data set is a folder)").into())
            }
            Err(_) => Ok(Self {
                out: out.to_path_buf(),
                inside: false,
            }),
        }
    }

    fn staging(&self, pid: u32) -> Result<PathBuf, DatasetError> {
        match self.inside {
            true => Ok(self.out.join(format!(".knack-generate-{pid}"))),
            false => beside(&self.out, "generate", pid),
        }
    }
}

/// Replaces the set's files in `out` by those made in `made` (inside `out`): the old manifest
/// goes first and the new one comes last, so an interrupted replacement leaves no manifest,
/// and `knack eval` and the trainer refuse the folder rather than read a mix.
fn replace_files(made: &Path, out: &Path) -> Result<(), DatasetError> {
    let manifest = out.join("manifest.json");
    match std::fs::remove_file(&manifest) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
            return Err(FileError::io(&manifest, e).into())
        }
        _ => {}
    }
    for name in SET_FILES {
        let (from, to) = (made.join(name), out.join(name));
        std::fs::rename(&from, &to).map_err(|e| FileError::io(&to, e))?;
    }
    Ok(())
}

/// The files of a data set; anything else in its folder is the user's and is kept.
const SET_FILES: [&str; 4] = ["train.npz", "val.npz", "test.npz", "manifest.json"];

/// A hidden sibling of folder `out` for run `pid`'s `what` (`generate`: the set being made;
/// `old`: the set it replaces, while it is swapped out).
fn beside(out: &Path, what: &str, pid: u32) -> Result<PathBuf, DatasetError> {
    let name = out
        .file_name()
        .ok_or_else(|| FileError::unusable(out, "not a folder name for a data set"))?;
    Ok(out.with_file_name(format!(".{}.knack-{what}-{pid}", name.to_string_lossy())))
}

/// Moves the finished set in `made` into place as folder `out`, whole: a reader sees the old
/// set or the new one, never a mix. An existing `out` is renamed aside first, its other
/// files are moved into the new set, and it is removed. A kill between the two renames leaves
/// no `out`, and both sets whole beside it.
fn move_into_place(made: &Path, out: &Path) -> Result<(), DatasetError> {
    let io = |file: &Path| {
        let file = file.to_path_buf();
        move |e| DatasetError::from(FileError::io(&file, e))
    };
    if !out.exists() {
        return std::fs::rename(made, out).map_err(io(out));
    }
    let old = beside(out, "old", std::process::id())?;
    std::fs::rename(out, &old).map_err(io(out))?;
    if let Err(e) = std::fs::rename(made, out) {
        // Put the old set back: nothing is lost.
        let _ = std::fs::rename(&old, out);
        return Err(io(out)(e));
    }
    let kept = std::fs::read_dir(&old).map_err(io(&old))?;
    for entry in kept.filter_map(Result::ok) {
        let name = entry.file_name();
        if !SET_FILES.iter().any(|f| name.to_str() == Some(f)) {
            std::fs::rename(entry.path(), out.join(&name)).map_err(io(&out.join(&name)))?;
        }
    }
    let _ = std::fs::remove_dir_all(&old);
    Ok(())
}

/// Cleans up after killed runs (processes no longer alive: Linux, no `/proc/PID`) beside
/// `out`: a set half made is removed; an old set swapped out is put back when `out` is
/// missing (the run died between its two renames) and otherwise left alone, since the user's
/// files may still be in it.
fn sweep_dead_runs(out: &Path) {
    let Some(name) = out.file_name() else {
        return;
    };
    let prefix = format!(".{}.knack-", name.to_string_lossy());
    let Ok(entries) = std::fs::read_dir(output::folder_of(out)) else {
        return;
    };
    for entry in entries.filter_map(Result::ok) {
        let file = entry.file_name();
        let Some(rest) = file.to_str().and_then(|f| f.strip_prefix(&prefix)) else {
            continue;
        };
        if rest
            .strip_prefix("generate-")
            .is_some_and(output::dead_process)
        {
            let _ = std::fs::remove_dir_all(entry.path());
        } else if rest.strip_prefix("old-").is_some_and(output::dead_process) && !out.exists() {
            let _ = std::fs::rename(entry.path(), out);
        }
    }
}
