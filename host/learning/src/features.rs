//! Trajectory features, the single definition shared by dataset generation and inference.
//!
//! A demonstration is resampled by distance travelled: a sample every [`SAMPLE_SPACING`] metres
//! of tool motion (plus the first and the last), so that slow and fast executions of one path
//! give sequences of the same length and the time step itself carries the speed. Features are
//! forward differences between consecutive samples, [`FEATURES`] per step:
//! `[dt, vx, vy, vz, R00, R10, R20, R01, R11, R21, corner]` — seconds, m/s, the first two
//! columns of the rotation matrix at the step's start (Zhou et al.'s 6D representation), and
//! 1 where the segmentation of the demonstration's own positions calls the step a corner.

use knack_core::{SegmentClass, Vec3};
use knack_formats::Sample;
use knack_geometry::Segmenter;

/// Distance travelled between two resampled points, metres.
pub const SAMPLE_SPACING: f32 = 0.004;
/// Width of a feature vector.
pub const FEATURES: usize = 11;
/// The feature names, in column order (the model's metadata and the dataset manifest carry them).
pub const FEATURE_NAMES: [&str; FEATURES] = [
    "dt", "vx", "vy", "vz", "r00", "r10", "r20", "r01", "r11", "r21", "corner",
];

/// The column of the corner flag (1 on steps the segmentation calls corners, else 0).
pub const CORNER_FLAG: usize = 10;

/// Keeps a sample each time the tool has moved [`SAMPLE_SPACING`] since the last kept one.
#[derive(Clone, Debug, Default)]
pub struct Resampler {
    kept: Vec<Sample>,
    last: Option<Sample>,
}

impl Resampler {
    pub fn push(&mut self, s: Sample) {
        match self.kept.last() {
            None => self.kept.push(s),
            Some(k) if (s.position - k.position).norm() >= SAMPLE_SPACING => self.kept.push(s),
            _ => {}
        }
        self.last = Some(s);
    }

    /// The kept samples, ending with the very last one pushed.
    pub fn finish(mut self) -> Vec<Sample> {
        if let (Some(last), Some(k)) = (self.last, self.kept.last()) {
            if last.t > k.t {
                self.kept.push(last);
            }
        }
        self.kept
    }
}

/// Resamples any trajectory (a simulation's every tick, or a trajectory CSV's rows).
pub fn resample(samples: impl IntoIterator<Item = Sample>) -> Vec<Sample> {
    let mut r = Resampler::default();
    samples.into_iter().for_each(|s| r.push(s));
    r.finish()
}

/// The features of a resampled trajectory: one row per consecutive pair.
pub fn features(samples: &[Sample]) -> Vec<[f32; FEATURES]> {
    let points: Vec<[f64; 3]> = samples
        .iter()
        .map(|s| s.position.map(f64::from).into())
        .collect();
    let classes = Segmenter::default().segment(&points, &vec![0; points.len()]);
    samples
        .windows(2)
        .zip(classes)
        .map(|(w, class)| {
            let (a, b) = (&w[0], &w[1]);
            let dt = (b.t - a.t) as f32;
            let v = (b.position - a.position) / dt;
            let r = a.orientation.to_rotation_matrix();
            let m = r.matrix();
            let corner = f32::from(u8::from(class == SegmentClass::Corner));
            [
                dt,
                v.x,
                v.y,
                v.z,
                m[(0, 0)],
                m[(1, 0)],
                m[(2, 0)],
                m[(0, 1)],
                m[(1, 1)],
                m[(2, 1)],
                corner,
            ]
        })
        .collect()
}

/// Largest spread of the middle 40 % of a steady-state reading (speed factor, or radians) for
/// [`straight_steady_state`] to count the straights as settled.
pub const SETTLED_SPREAD: f32 = 0.02;

/// Straight steps within this many steps (of [`SAMPLE_SPACING`]) of a corner step are left out
/// of [`straight_steady_state`]: the tool is still settling there after the corner.
pub const SETTLING_STEPS: usize = 12;

/// Per step, whether it is straight and at least [`SETTLING_STEPS`] from every corner step.
fn settled_straights(features: &[[f32; FEATURES]]) -> Vec<bool> {
    let corner: Vec<bool> = features.iter().map(|f| f[CORNER_FLAG] != 0.0).collect();
    let near = |order: &mut dyn Iterator<Item = usize>, out: &mut Vec<bool>| {
        let mut since = usize::MAX;
        for i in order {
            since = if corner[i] {
                0
            } else {
                since.saturating_add(1)
            };
            out[i] = out[i] && since > SETTLING_STEPS;
        }
    };
    let mut keep = vec![true; corner.len()];
    near(&mut (0..corner.len()), &mut keep);
    near(&mut (0..corner.len()).rev(), &mut keep);
    keep
}

/// What a demonstration shows on its straight steps (corner flag 0, away from corners by
/// [`SETTLING_STEPS`]), read from its features:
/// the median speed over `nominal_speed`, and the median lean of the tool (the angle between
/// its axis z, the cross product of the two 6D columns, and the plane normal to the direction
/// of travel: positive when z leans along it, the orientation rule's sign). On straights the
/// controller settles, so where a rule acts there these are its value: knack-core holds a
/// velocity rule's speed and an orientation rule's tilt closely in steady state. Each reading
/// is given only where the straights did settle: the middle 40 % of the steps within
/// [`SETTLED_SPREAD`]. Short, fast demonstrations do not (the tool's tilt is underdamped and
/// swings over a whole L-shape arm at three times the nominal speed), nor do short straights
/// (a T-shape's stem). How close the readings come on the test sets is in MODELS.md.
pub fn straight_steady_state(features: &[[f32; FEATURES]], nominal_speed: f32) -> [Option<f32>; 2] {
    let (speeds, leans): (Vec<f32>, Vec<f32>) = features
        .iter()
        .zip(settled_straights(features))
        .filter(|(_, keep)| *keep)
        .map(|(f, _)| {
            let v = Vec3::new(f[1], f[2], f[3]);
            let z = Vec3::new(f[4], f[5], f[6]).cross(&Vec3::new(f[7], f[8], f[9]));
            let speed = v.norm();
            let lean = (z.dot(&v) / speed.max(1e-6)).clamp(-1.0, 1.0).asin();
            (speed / nominal_speed, lean)
        })
        .unzip();
    [settled(speeds), settled(leans)]
}

/// The median of `values` if the middle 40 % of them (30th to 70th percentile) lie within
/// [`SETTLED_SPREAD`]: the median is then on the plateau, however long the ramps into it (a
/// straight run at three times the nominal speed spends a quarter of its steps getting there).
fn settled(mut values: Vec<f32>) -> Option<f32> {
    values.sort_by(f32::total_cmp);
    let at = |tenths: usize| values.get(values.len() * tenths / 10).copied();
    let (low, median, high) = (at(3)?, at(5)?, at(7)?);
    (high - low <= SETTLED_SPREAD).then_some(median)
}

#[cfg(test)]
mod tests {
    use super::*;
    use knack_core::Quat;

    #[test]
    fn resampling_keeps_a_sample_per_spacing_and_features_carry_speed() {
        let samples = (0..=1000).map(|i| Sample {
            t: i as f64 * 0.001,
            position: Vec3::new(i as f32 * 0.00004, 0.0, 0.0),
            orientation: Quat::identity(),
        });
        let kept = resample(samples);
        assert_eq!(kept.len(), 11, "0.04 m at 4 mm, plus the start");
        let f = features(&kept);
        assert_eq!(f.len(), 10);
        for row in &f {
            assert!((row[1] - 0.04).abs() < 1e-3, "{row:?}");
            assert_eq!(&row[4..], &[1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0], "straight");
        }
    }
}
