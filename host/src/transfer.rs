//! Skill transfer: rules inferred from a demonstration on one workpiece, injected into the
//! segmented path of another, run through knack-core; and how faithfully that reproduces the
//! ground truth (the new path run with the true rules).

use crate::features::{features, resample, Sample};
use crate::infer::{Inference, ModelError, RuleModel};
use crate::mesh::Mesh;
use crate::simulate::{simulate, SimulateError};
use knack_core::{angle_between, ControlParams, Output, Path, RuleSet, Vec3};

/// Speed and tilt along the distance the tool has travelled (every tick).
#[derive(Clone, Debug, Default)]
pub struct Profile {
    pub distance: Vec<f32>,
    pub speed: Vec<f32>,
    pub tilt: Vec<f32>,
}

/// Speed (m/s) and tilt (rad: the tool axis against the untilted lookahead's) of every tick.
pub fn profile(outputs: &[Output]) -> Profile {
    profile_of(outputs.iter().map(|o| {
        let tilt = angle_between(&o.pose.tool_axis(), &o.reference.tool_axis());
        (o.pose.position, o.speed, tilt)
    }))
}

/// The profile of (position, speed, tilt) samples, one per tick.
pub fn profile_of(samples: impl IntoIterator<Item = (Vec3, f32, f32)>) -> Profile {
    let mut p = Profile::default();
    let mut travelled = 0.0f32;
    let mut last: Option<Vec3> = None;
    for (position, speed, tilt) in samples {
        if let Some(l) = last {
            travelled += (position - l).norm();
        }
        last = Some(position);
        p.distance.push(travelled);
        p.speed.push(speed);
        p.tilt.push(tilt);
    }
    p
}

/// Linear interpolation of `ys` (over increasing `xs`) at `x`.
fn at(xs: &[f32], ys: &[f32], x: f32) -> f32 {
    let i = xs.partition_point(|&v| v < x);
    match (
        i.checked_sub(1).and_then(|j| xs.get(j).zip(ys.get(j))),
        xs.get(i).zip(ys.get(i)),
    ) {
        (Some((x0, y0)), Some((x1, y1))) if x1 > x0 => y0 + (y1 - y0) * (x - x0) / (x1 - x0),
        (_, Some((_, y))) | (Some((_, y)), None) => *y,
        _ => 0.0,
    }
}

/// RMS differences of speed and tilt between two runs of one path, compared at equal distance
/// travelled (every millimetre, over the shorter run).
pub fn fidelity(a: &Profile, b: &Profile) -> (f32, f32) {
    let end = a
        .distance
        .last()
        .copied()
        .unwrap_or(0.0)
        .min(b.distance.last().copied().unwrap_or(0.0));
    let n = (end / 0.001) as usize;
    let (mut s2, mut t2) = (0.0f64, 0.0f64);
    for i in 0..n {
        let x = i as f32 * 0.001;
        s2 += f64::from(at(&a.distance, &a.speed, x) - at(&b.distance, &b.speed, x)).powi(2);
        t2 += f64::from(at(&a.distance, &a.tilt, x) - at(&b.distance, &b.tilt, x)).powi(2);
    }
    let n = n.max(1) as f64;
    ((s2 / n).sqrt() as f32, (t2 / n).sqrt() as f32)
}

#[derive(Debug, thiserror::Error)]
pub enum TransferError {
    #[error(transparent)]
    Model(#[from] ModelError),
    #[error(transparent)]
    Simulate(#[from] SimulateError),
    #[error("inferred rules: {0}")]
    Rules(knack_core::RuleError),
}

/// Infers the rules of `demo` on `demo_cad` and runs `path` (already tagged) with them.
pub fn transfer<const N: usize>(
    model: &RuleModel,
    demo: &[Sample],
    demo_cad: &Mesh,
    path: &Path<N>,
    cloud_seed: u64,
) -> Result<(Inference, Vec<Output>), TransferError> {
    let cloud = model.cloud_spec().cloud(demo_cad, cloud_seed);
    let inferred = model.infer(&features(&resample(demo.iter().copied())), &cloud)?;
    let rules = RuleSet::new(&inferred.rules).map_err(TransferError::Rules)?;
    let outputs = simulate(path, &rules, ControlParams::default(), 20_000.0)?;
    Ok((inferred, outputs))
}

/// The samples of a run (from tick 0), as a demonstration.
pub fn samples(outputs: &[Output], rate_hz: u32) -> Vec<Sample> {
    outputs
        .iter()
        .map(|o| Sample {
            t: o.tick as f64 / f64::from(rate_hz),
            position: o.pose.position,
            orientation: o.pose.orientation,
        })
        .collect()
}
