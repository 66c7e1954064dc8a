//! The dataset on disk: `{train,val,test}.npz` and `manifest.json`, readable by numpy alone.

use super::{class_index, split, DatasetError, Object, Spec, GENERATOR_VERSION};
use crate::cloud::CloudSpec;
use crate::features::FEATURES;
use crate::io::{write_atomically, IoError};
use ndarray::{Array1, Array2, Array3};
use ndarray_npy::NpzWriter;
use serde_json::json;
use std::path::Path;

/// Names, in order, of the arrays in each split's `.npz`.
pub const ARRAYS: [&str; 12] = [
    "features",
    "offsets",
    "object",
    "velocity_class",
    "velocity_value",
    "orientation_class",
    "orientation_value",
    "points",
    "sa1_centroids",
    "sa1_groups",
    "sa2_centroids",
    "sa2_groups",
];

/// What was written.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Summary {
    pub samples: [usize; 3],
    pub objects: [usize; 3],
    pub steps: [usize; 3],
    pub longest: usize,
}

struct SplitArrays {
    features: Array2<f32>,
    offsets: Array1<i64>,
    object: Array1<i64>,
    labels: [Array1<i64>; 2],
    values: [Array1<f32>; 2],
    points: Array3<f32>,
    centroids: [Array2<i32>; 2],
    groups: [Array3<i32>; 2],
}

fn gather(objects: &[&Object], spec: &CloudSpec) -> SplitArrays {
    let demos: Vec<(usize, &super::Demo)> = objects
        .iter()
        .enumerate()
        .flat_map(|(i, o)| o.demos.iter().map(move |d| (i, d)))
        .collect();
    let steps: usize = demos.iter().map(|(_, d)| d.features.len()).sum();
    let mut offsets = vec![0i64];
    let mut flat = Vec::with_capacity(steps * FEATURES);
    for (_, d) in &demos {
        flat.extend(d.features.iter().flatten());
        offsets.push(offsets.last().copied().unwrap_or(0) + d.features.len() as i64);
    }
    let per = |f: &dyn Fn(&super::Demo) -> i64| Array1::from_iter(demos.iter().map(|(_, d)| f(d)));
    let value = |k: usize| Array1::from_iter(demos.iter().map(|(_, d)| d.rules[k].value));
    let o = objects.len();
    let k = spec.points;
    let [l1, l2] = spec.levels;
    let ints = |v: Vec<u32>| v.into_iter().map(|i| i as i32).collect::<Vec<i32>>();
    let centroids = |level: usize, n: usize| {
        let all: Vec<u32> = objects
            .iter()
            .flat_map(|ob| ob.cloud.centroids[level].clone())
            .collect();
        Array2::from_shape_vec((o, n), ints(all)).unwrap_or_default()
    };
    let groups = |level: usize, n: usize, s: usize| {
        let all: Vec<u32> = objects
            .iter()
            .flat_map(|ob| ob.cloud.groups[level].clone())
            .collect();
        Array3::from_shape_vec((o, n, s), ints(all)).unwrap_or_default()
    };
    let points: Vec<f32> = objects
        .iter()
        .flat_map(|ob| ob.cloud.points.iter().flatten().copied())
        .collect();
    SplitArrays {
        features: Array2::from_shape_vec((steps, FEATURES), flat).unwrap_or_default(),
        offsets: Array1::from(offsets),
        object: Array1::from_iter(demos.iter().map(|(i, _)| *i as i64)),
        labels: [
            per(&|d| class_index(d.rules[0].target)),
            per(&|d| class_index(d.rules[1].target)),
        ],
        values: [value(0), value(1)],
        points: Array3::from_shape_vec((o, k, 3), points).unwrap_or_default(),
        centroids: [centroids(0, l1.centroids), centroids(1, l2.centroids)],
        groups: [
            groups(0, l1.centroids, l1.samples),
            groups(1, l2.centroids, l2.samples),
        ],
    }
}

fn write_npz(file: &Path, a: &SplitArrays) -> Result<(), IoError> {
    let io_err = |e: std::io::Error| IoError::Io {
        file: file.to_path_buf(),
        source: e,
    };
    let npz_err = |e: ndarray_npy::WriteNpzError| IoError::Unusable {
        file: file.to_path_buf(),
        what: e.to_string(),
    };
    let tmp = file.with_extension(format!("npz.tmp-{}", std::process::id()));
    let result = (|| {
        let mut npz = NpzWriter::new(std::fs::File::create(&tmp).map_err(io_err)?);
        npz.add_array("features", &a.features).map_err(npz_err)?;
        npz.add_array("offsets", &a.offsets).map_err(npz_err)?;
        npz.add_array("object", &a.object).map_err(npz_err)?;
        npz.add_array("velocity_class", &a.labels[0])
            .map_err(npz_err)?;
        npz.add_array("velocity_value", &a.values[0])
            .map_err(npz_err)?;
        npz.add_array("orientation_class", &a.labels[1])
            .map_err(npz_err)?;
        npz.add_array("orientation_value", &a.values[1])
            .map_err(npz_err)?;
        npz.add_array("points", &a.points).map_err(npz_err)?;
        npz.add_array("sa1_centroids", &a.centroids[0])
            .map_err(npz_err)?;
        npz.add_array("sa1_groups", &a.groups[0]).map_err(npz_err)?;
        npz.add_array("sa2_centroids", &a.centroids[1])
            .map_err(npz_err)?;
        npz.add_array("sa2_groups", &a.groups[1]).map_err(npz_err)?;
        npz.finish().map_err(npz_err)?;
        std::fs::rename(&tmp, file).map_err(io_err)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// Mean and standard deviation of the first four feature columns (dt, velocity) over `features`.
fn statistics(features: &Array2<f32>) -> ([f64; 4], [f64; 4]) {
    let n = features.nrows().max(1) as f64;
    let mut mean = [0.0; 4];
    let mut var = [0.0; 4];
    for row in features.rows() {
        for k in 0..4 {
            mean[k] += f64::from(row[k]) / n;
        }
    }
    for row in features.rows() {
        for k in 0..4 {
            var[k] += (f64::from(row[k]) - mean[k]).powi(2) / n;
        }
    }
    (mean, var.map(|v| v.sqrt().max(1e-9)))
}

pub fn write_dataset(
    spec: &Spec,
    cloud: &CloudSpec,
    objects: &[Object],
    out: &Path,
) -> Result<Summary, DatasetError> {
    std::fs::create_dir_all(out).map_err(|source| IoError::Io {
        file: out.to_path_buf(),
        source,
    })?;
    let names = ["train", "val", "test"];
    let mut summary = Summary {
        samples: [0; 3],
        objects: [0; 3],
        steps: [0; 3],
        longest: 0,
    };
    let mut shapes = serde_json::Map::new();
    let mut stats = None;
    for (k, ids) in split(objects.len(), spec.seed).iter().enumerate() {
        let chosen: Vec<&Object> = ids.iter().filter_map(|&i| objects.get(i)).collect();
        let arrays = gather(&chosen, cloud);
        summary.samples[k] = arrays.object.len();
        summary.objects[k] = chosen.len();
        summary.steps[k] = arrays.features.nrows();
        summary.longest = summary.longest.max(
            arrays
                .offsets
                .windows(2)
                .into_iter()
                .map(|w| (w[1] - w[0]) as usize)
                .max()
                .unwrap_or(0),
        );
        if k == 0 {
            stats = Some(statistics(&arrays.features));
        }
        let shape = |s: &[usize]| json!(s);
        shapes.insert(
            names[k].into(),
            json!({
                "features": shape(arrays.features.shape()), "offsets": shape(arrays.offsets.shape()),
                "object": shape(arrays.object.shape()), "velocity_class": shape(arrays.labels[0].shape()),
                "velocity_value": shape(arrays.values[0].shape()), "orientation_class": shape(arrays.labels[1].shape()),
                "orientation_value": shape(arrays.values[1].shape()), "points": shape(arrays.points.shape()),
                "sa1_centroids": shape(arrays.centroids[0].shape()), "sa1_groups": shape(arrays.groups[0].shape()),
                "sa2_centroids": shape(arrays.centroids[1].shape()), "sa2_groups": shape(arrays.groups[1].shape()),
            }),
        );
        write_npz(&out.join(format!("{}.npz", names[k])), &arrays)?;
    }
    let (mean, std) = stats.unwrap_or(([0.0; 4], [1.0; 4]));
    let manifest = json!({
        "generator": "knack generate",
        "generator_version": GENERATOR_VERSION,
        "knack_version": env!("CARGO_PKG_VERSION"),
        "spec": spec,
        "control": format!("{:?}", knack_core::ControlParams::default()),
        "segmentation": format!("{:?}", crate::segment::Segmenter::default()),
        "sample_spacing_m": crate::features::SAMPLE_SPACING,
        "features": crate::features::FEATURE_NAMES,
        "feature_mean": [mean[0], mean[1], mean[2], mean[3], 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        "feature_std": [std[0], std[1], std[2], std[3], 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0],
        "classes": ["straight", "corner", "none"],
        "cloud": cloud,
        "arrays": ARRAYS,
        "shapes": shapes,
        "summary": summary,
    });
    let file = out.join("manifest.json");
    let text = serde_json::to_string_pretty(&manifest).unwrap_or_default();
    write_atomically(&file, |w| w.write_all(text.as_bytes()))?;
    Ok(summary)
}
