//! Reading a split back (for `knack eval`): the arrays the trainer reads, as Rust values.

use crate::cloud::Cloud;
use crate::features::FEATURES;
use crate::io::IoError;
use ndarray::{Array1, Array2, Array3};
use ndarray_npy::NpzReader;
use std::path::Path;

/// One split of a dataset.
pub struct SplitData {
    pub features: Array2<f32>,
    pub offsets: Vec<usize>,
    pub object: Vec<usize>,
    pub classes: Vec<[usize; 2]>,
    pub values: Vec<[f32; 2]>,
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
    pub fn features_of(&self, i: usize) -> Vec<[f32; FEATURES]> {
        let (a, b) = (self.offsets[i], self.offsets[i + 1]);
        self.features
            .rows()
            .into_iter()
            .skip(a)
            .take(b - a)
            .map(|r| std::array::from_fn(|k| r[k]))
            .collect()
    }
}

/// Reads `dir/split.npz`.
pub fn read_split(dir: &Path, split: &str) -> Result<SplitData, IoError> {
    let file = dir.join(format!("{split}.npz"));
    let bad = |what: String| IoError::Unusable {
        file: file.clone(),
        what,
    };
    let f = std::fs::File::open(&file).map_err(|source| IoError::Io {
        file: file.clone(),
        source,
    })?;
    let mut npz = NpzReader::new(f).map_err(|e| bad(e.to_string()))?;
    macro_rules! array {
        ($name:literal, $t:ty) => {{
            let a: $t = npz
                .by_name($name)
                .map_err(|e| bad(format!("array {}: {e}", $name)))?;
            a
        }};
    }
    let features = array!("features", Array2<f32>);
    let offsets = array!("offsets", Array1<i64>);
    let object = array!("object", Array1<i64>);
    let vc = array!("velocity_class", Array1<i64>);
    let vv = array!("velocity_value", Array1<f32>);
    let oc = array!("orientation_class", Array1<i64>);
    let ov = array!("orientation_value", Array1<f32>);
    let points = array!("points", Array3<f32>);
    let c1 = array!("sa1_centroids", Array2<i32>);
    let g1 = array!("sa1_groups", Array3<i32>);
    let c2 = array!("sa2_centroids", Array2<i32>);
    let g2 = array!("sa2_groups", Array3<i32>);
    let n = object.len();
    if offsets.len() != n + 1
        || offsets.last().copied().unwrap_or(0) as usize != features.nrows()
        || features.ncols() != FEATURES
    {
        return Err(bad("offsets do not match the features".into()));
    }
    let u = |v: &[i32]| v.iter().map(|&i| i as u32).collect::<Vec<u32>>();
    let clouds = (0..points.shape()[0])
        .map(|o| Cloud {
            points: points
                .index_axis(ndarray::Axis(0), o)
                .rows()
                .into_iter()
                .map(|r| [r[0], r[1], r[2]])
                .collect(),
            centroids: [u(&c1.row(o).to_vec()), u(&c2.row(o).to_vec())],
            groups: [
                u(&g1
                    .index_axis(ndarray::Axis(0), o)
                    .iter()
                    .copied()
                    .collect::<Vec<_>>()),
                u(&g2
                    .index_axis(ndarray::Axis(0), o)
                    .iter()
                    .copied()
                    .collect::<Vec<_>>()),
            ],
        })
        .collect::<Vec<_>>();
    if object.iter().any(|&o| o < 0 || o as usize >= clouds.len()) {
        return Err(bad("an object index is out of range".into()));
    }
    Ok(SplitData {
        features,
        offsets: offsets.iter().map(|&o| o as usize).collect(),
        object: object.iter().map(|&o| o as usize).collect(),
        classes: vc
            .iter()
            .zip(&oc)
            .map(|(&a, &b)| [a as usize, b as usize])
            .collect(),
        values: vv.iter().zip(&ov).map(|(&a, &b)| [a, b]).collect(),
        clouds,
    })
}
