//! Dataset generation: random workpieces of a family, random rules, segment tags from the
//! segmentation, demonstrations simulated by knack-core, features, point clouds and labels,
//! split 80/10/10 by object. Written as one `.npz` per split plus `manifest.json`.
//!
//! Each object's work depends only on (seed, object index), and objects are processed in
//! parallel but collected in order, so the files are byte-identical for any thread count.

mod read;
mod rules;
mod write;

pub use read::{read_split, SplitData};

pub use rules::{class_index, draw_rules};

use crate::cloud::{Cloud, CloudSpec};
use crate::features::{features, Resampler, Sample, FEATURES};
use crate::io::to_path;
use crate::segment::Segmenter;
use crate::simulate::SimulateError;
use crate::workpiece::{workpiece, Family};
use knack_core::{ControlParams, Controller, Path, Rule, RuleSet};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use std::path::Path as FsPath;

/// Version of the dataset layout and generator; bump on any change to what is written.
pub const GENERATOR_VERSION: u32 = 2;
/// Longest simulated demonstration, seconds (the slowest rules on the longest paths).
const MAX_DEMO_SECONDS: f64 = 20_000.0;

/// What to generate.
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct Spec {
    pub family: Family,
    pub count: usize,
    pub seed: u64,
    pub demos_per_object: usize,
}

/// One demonstration: its features and its rules.
#[derive(Clone, Debug)]
pub struct Demo {
    pub features: Vec<[f32; FEATURES]>,
    pub rules: [Rule; 2],
}

/// One object: its cloud and its demonstrations.
#[derive(Clone, Debug)]
pub struct Object {
    pub cloud: Cloud,
    pub demos: Vec<Demo>,
}

#[derive(Debug, thiserror::Error)]
pub enum DatasetError {
    #[error("object {object}: {what}")]
    Object { object: usize, what: String },
    #[error(transparent)]
    Simulate(#[from] SimulateError),
    #[error(transparent)]
    Io(#[from] crate::io::IoError),
}

/// A seed for (dataset seed, object, stream) that does not collide across objects.
fn mix(seed: u64, object: usize, stream: u64) -> u64 {
    let mut z = seed
        ^ (object as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15)
        ^ stream.wrapping_mul(0xd1b5_4a32_d192_ed03);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// Simulates `path` with `rules` at the default 1 kHz and returns the resampled demonstration.
pub fn demonstrate<const N: usize>(
    path: &Path<N>,
    rules: &RuleSet,
) -> Result<Vec<Sample>, SimulateError> {
    let params = ControlParams::default();
    let mut controller = Controller::at_start(params, path)?;
    let mut resampler = Resampler::default();
    let dt = f64::from(params.dt());
    let first = path.waypoint(0).map(|w| Sample {
        t: 0.0,
        position: w.position,
        orientation: w.orientation,
    });
    first.into_iter().for_each(|s| resampler.push(s));
    let max_ticks = (MAX_DEMO_SECONDS * f64::from(params.rate_hz)) as u64;
    for _ in 0..max_ticks {
        let o = controller.step(path, rules);
        resampler.push(Sample {
            t: o.tick as f64 * dt,
            position: o.pose.position,
            orientation: o.pose.orientation,
        });
        if o.done {
            return Ok(resampler.finish());
        }
    }
    Err(SimulateError::Unfinished(MAX_DEMO_SECONDS))
}

fn object(
    spec: &Spec,
    index: usize,
    cloud_spec: &CloudSpec,
    demos: usize,
) -> Result<Object, DatasetError> {
    let fail = |what: String| DatasetError::Object {
        object: index,
        what,
    };
    let part = workpiece(spec.family, mix(spec.seed, index, 0));
    let tagged = Segmenter::default().tag(&part.path());
    let path = to_path(FsPath::new("<generated>"), &tagged)?;
    let cloud = cloud_spec.cloud(&part.mesh, mix(spec.seed, index, 1));
    let mut rng = ChaCha8Rng::seed_from_u64(mix(spec.seed, index, 2));
    let demos = (0..demos)
        .map(|_| {
            let rules = draw_rules(&mut rng);
            let set = RuleSet::new(&rules).map_err(|e| fail(e.to_string()))?;
            let samples = demonstrate(&*path, &set)?;
            Ok(Demo {
                features: features(&samples),
                rules,
            })
        })
        .collect::<Result<Vec<_>, DatasetError>>()?;
    Ok(Object { cloud, demos })
}

/// Generates every object (in parallel, in order) and writes the dataset into `out`.
pub fn generate(
    spec: &Spec,
    out: &FsPath,
    progress: &indicatif::ProgressBar,
) -> Result<write::Summary, DatasetError> {
    let cloud_spec = CloudSpec::default();
    let objects_needed = spec.count.div_ceil(spec.demos_per_object.max(1));
    let objects: Vec<Object> = (0..objects_needed)
        .into_par_iter()
        .map(|i| {
            let demos = spec
                .demos_per_object
                .min(spec.count - i * spec.demos_per_object);
            let o = object(spec, i, &cloud_spec, demos);
            progress.inc(demos as u64);
            o
        })
        .collect::<Result<_, _>>()?;
    progress.finish();
    write::write_dataset(spec, &cloud_spec, &objects, out)
}

/// Object indices of each split, 80/10/10, shuffled by the seed.
pub fn split(objects: usize, seed: u64) -> [Vec<usize>; 3] {
    use rand::seq::SliceRandom;
    let mut order: Vec<usize> = (0..objects).collect();
    order.shuffle(&mut ChaCha8Rng::seed_from_u64(mix(seed, usize::MAX, 3)));
    let train = (objects * 8).div_ceil(10).min(objects);
    let val = ((objects - train) / 2).max(usize::from(objects - train >= 2));
    let (a, rest) = order.split_at(train);
    let (b, c) = rest.split_at(val.min(rest.len()));
    [a.to_vec(), b.to_vec(), c.to_vec()]
}
