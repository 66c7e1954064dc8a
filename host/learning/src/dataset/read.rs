//! Reading a split back (for `knack eval`): the arrays the trainer reads, as Rust values,
//! each checked against the others before use, so a malformed file is refused by name.

use crate::features::FEATURES;
use knack_formats::npz::Npz;
use knack_formats::FileError;
use knack_geometry::Cloud;
use ndarray::{Array1, Array2, Array3};
use std::path::Path;

/// One split of a dataset.
pub struct SplitData {
    /// Every sample's feature rows, one after the other ([`FEATURES`] values a row).
    pub features: Vec<f32>,
    /// Sample `i`'s rows are `offsets[i]..offsets[i + 1]`.
    pub offsets: Vec<usize>,
    /// Sample `i`'s workpiece: an index into `clouds`.
    pub object: Vec<usize>,
    /// Per sample: the velocity, orientation and proximity rule's class index.
    pub classes: Vec<[usize; 3]>,
    /// Per sample: the three rules' values and the proximity rule's threshold, metres.
    pub values: Vec<[f32; 4]>,
    pub clouds: Vec<Cloud>,
}

impl SplitData {
    pub fn len(&self) -> usize {
        self.object.len()
    }

    pub fn is_empty(&self) -> bool {
        self.object.is_empty()
    }

    /// Feature rows of sample `i`.
    pub fn features_of(&self, i: usize) -> &[[f32; FEATURES]] {
        let (a, b) = (self.offsets[i], self.offsets[i + 1]);
        self.features[a * FEATURES..b * FEATURES]
            .as_chunks::<FEATURES>()
            .0
    }
}

/// Reads `dir/split.npz`.
pub fn read_split(dir: &Path, split: &str) -> Result<SplitData, FileError> {
    let file = dir.join(format!("{split}.npz"));
    let bad = |what: String| FileError::unusable(&file, what);
    let mut npz = Npz::open(&file)?;
    let features: Array2<f32> = npz.array("features")?;
    let offsets: Array1<i64> = npz.array("offsets")?;
    let object: Array1<i64> = npz.array("object")?;
    let vc: Array1<i64> = npz.array("velocity_class")?;
    let vv: Array1<f32> = npz.array("velocity_value")?;
    let oc: Array1<i64> = npz.array("orientation_class")?;
    let ov: Array1<f32> = npz.array("orientation_value")?;
    let pc: Array1<i64> = npz.array("proximity_class")?;
    let pv: Array1<f32> = npz.array("proximity_value")?;
    let pt: Array1<f32> = npz.array("proximity_threshold")?;
    let points: Array3<f32> = npz.array("points")?;
    let c1: Array2<i32> = npz.array("sa1_centroids")?;
    let g1: Array3<i32> = npz.array("sa1_groups")?;
    let c2: Array2<i32> = npz.array("sa2_centroids")?;
    let g2: Array3<i32> = npz.array("sa2_groups")?;

    let n = object.len();
    if features.ncols() != FEATURES {
        return Err(bad(format!(
            "array features: {} columns, this build has {FEATURES} features",
            features.ncols()
        )));
    }
    for (name, len) in [
        ("velocity_class", vc.len()),
        ("velocity_value", vv.len()),
        ("orientation_class", oc.len()),
        ("orientation_value", ov.len()),
        ("proximity_class", pc.len()),
        ("proximity_value", pv.len()),
        ("proximity_threshold", pt.len()),
    ] {
        if len != n {
            return Err(bad(format!("array {name}: {len} labels for {n} samples")));
        }
    }
    finite("features", features.iter(), |i| {
        format!("row {} column {}", i / FEATURES, i % FEATURES)
    })
    .map_err(&bad)?;
    for (name, values) in [
        ("velocity_value", &vv),
        ("orientation_value", &ov),
        ("proximity_value", &pv),
        ("proximity_threshold", &pt),
    ] {
        finite(name, values.iter(), |i| format!("sample {i}")).map_err(&bad)?;
    }
    let per_cloud = points.shape()[1] * 3;
    finite("points", points.iter(), |i| {
        format!(
            "workpiece {} point {}",
            i / per_cloud.max(1),
            i % per_cloud.max(1) / 3
        )
    })
    .map_err(&bad)?;
    let offsets = checked_offsets(&offsets, n, features.nrows()).map_err(&bad)?;
    let clouds = clouds(&points, [&c1, &c2], [&g1, &g2]).map_err(&bad)?;
    let object = object
        .iter()
        .enumerate()
        .map(|(i, &o)| {
            usize::try_from(o)
                .ok()
                .filter(|&o| o < clouds.len())
                .ok_or_else(|| {
                    bad(format!(
                        "array object: sample {i} refers to workpiece {o}, there are {}",
                        clouds.len()
                    ))
                })
        })
        .collect::<Result<Vec<usize>, _>>()?;
    let class = |name: &str, c: &Array1<i64>| {
        c.iter()
            .enumerate()
            .map(|(i, &k)| {
                usize::try_from(k).ok().filter(|&k| k < 3).ok_or_else(|| {
                    bad(format!(
                        "array {name}: sample {i} has class {k}, not 0, 1 or 2"
                    ))
                })
            })
            .collect::<Result<Vec<usize>, _>>()
    };
    let (vc, oc, pc) = (
        class("velocity_class", &vc)?,
        class("orientation_class", &oc)?,
        class("proximity_class", &pc)?,
    );
    // The array as read, in row order, without a second copy.
    let features = match features.is_standard_layout() {
        true => features.into_raw_vec_and_offset().0,
        false => features.iter().copied().collect(),
    };
    Ok(SplitData {
        features,
        offsets,
        object,
        classes: (0..n).map(|i| [vc[i], oc[i], pc[i]]).collect(),
        values: (0..n).map(|i| [vv[i], ov[i], pv[i], pt[i]]).collect(),
        clouds,
    })
}

/// Every value of array `name` is finite; `at` says where the `i`-th one is.
fn finite<'a>(
    name: &str,
    values: impl Iterator<Item = &'a f32>,
    at: impl Fn(usize) -> String,
) -> Result<(), String> {
    match values.enumerate().find(|(_, v)| !v.is_finite()) {
        Some((i, v)) => Err(format!("array {name}: {} is {v}", at(i))),
        None => Ok(()),
    }
}

/// Offsets that start at 0, never go back, and end at the row count.
fn checked_offsets(offsets: &Array1<i64>, n: usize, rows: usize) -> Result<Vec<usize>, String> {
    if offsets.len() != n + 1 {
        return Err(format!(
            "array offsets: {} entries for {n} samples (expected {})",
            offsets.len(),
            n + 1
        ));
    }
    let mut out = Vec::with_capacity(n + 1);
    for (i, &o) in offsets.iter().enumerate() {
        let o = usize::try_from(o)
            .ok()
            .filter(|&o| o <= rows && out.last().is_none_or(|&last| o >= last))
            .ok_or_else(|| {
                format!("array offsets: entry {i} ({o}) goes back or past the {rows} feature rows")
            })?;
        out.push(o);
    }
    if out.first() != Some(&0) || out.last() != Some(&rows) {
        return Err(format!(
            "array offsets: must run from 0 to the {rows} feature rows"
        ));
    }
    Ok(out)
}

/// The clouds, every index checked against the level it points into.
fn clouds(
    points: &Array3<f32>,
    centroids: [&Array2<i32>; 2],
    groups: [&Array3<i32>; 2],
) -> Result<Vec<Cloud>, String> {
    let objects = points.shape()[0];
    if points.shape()[2] != 3 {
        return Err(format!(
            "array points: shape {:?}, expected [objects, points, 3]",
            points.shape()
        ));
    }
    let mut sizes = [points.shape()[1], 0];
    for level in 0..2 {
        let (c, g) = (centroids[level], groups[level]);
        let name = |a: &str| format!("sa{}_{a}", level + 1);
        if c.nrows() != objects || g.shape()[0] != objects || g.shape()[1] != c.ncols() {
            return Err(format!(
                "arrays {} {:?} and {} {:?} do not match {objects} workpieces",
                name("centroids"),
                c.shape(),
                name("groups"),
                g.shape()
            ));
        }
        let within = sizes[level];
        for (array, values) in [
            (name("centroids"), c.iter().copied().collect::<Vec<_>>()),
            (name("groups"), g.iter().copied().collect::<Vec<_>>()),
        ] {
            if let Some(bad) = values.iter().find(|&&i| i < 0 || i as usize >= within) {
                return Err(format!(
                    "array {array}: index {bad} outside the {within} points it indexes"
                ));
            }
        }
        if level == 0 {
            sizes[1] = c.ncols();
        }
    }
    let u = |v: ndarray::ArrayView<i32, _>| v.iter().map(|&i| i as u32).collect::<Vec<u32>>();
    Ok((0..objects)
        .map(|o| Cloud {
            points: points
                .index_axis(ndarray::Axis(0), o)
                .rows()
                .into_iter()
                .map(|r| [r[0], r[1], r[2]])
                .collect(),
            centroids: [
                u(centroids[0].row(o).into_dyn()),
                u(centroids[1].row(o).into_dyn()),
            ],
            groups: [
                u(groups[0].index_axis(ndarray::Axis(0), o).into_dyn()),
                u(groups[1].index_axis(ndarray::Axis(0), o).into_dyn()),
            ],
        })
        .collect())
}
