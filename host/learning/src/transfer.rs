//! Skill transfer: rules inferred from a demonstration on one workpiece, injected into the
//! segmented path of another, run through knack-core; and how faithfully that reproduces the
//! ground truth (the new path run with the true rules).

use crate::infer::{Inference, ModelError, RuleModel};
use knack_core::{angle_between, ControlParams, Output, Path, RuleSet, Vec3};
use knack_formats::{Mesh, Sample};
use knack_live::simulate::{simulate_all, SimulateError};

/// Speed and tilt along the path (every tick).
#[derive(Clone, Debug, Default)]
pub struct Profile {
    /// How far along the path, metres: the distance the lookahead point has moved, which is
    /// the arc length of the tool's projection on the path (shifted by the lookahead), so two
    /// runs of one path are compared at the same place on it however their tools wander off it.
    pub distance: Vec<f32>,
    pub speed: Vec<f32>,
    pub tilt: Vec<f32>,
}

/// Distance along the path, tick by tick: how far the (untilted) lookahead point has moved.
#[derive(Clone, Copy, Debug, Default)]
pub struct Along {
    // Summed in f64: a tick moves the lookahead ~40 µm, under 5 % of an f32 ulp at 10 m, and
    // at a steady speed every addition rounds the same way, so an f32 sum drifts by percents
    // (two runs 0.4 % apart in pace then read as 10 % apart in speed).
    along: f64,
    last: Option<Vec3>,
}

impl Along {
    /// The distance at output `o`, metres (the next output of one run each call).
    pub fn at(&mut self, o: &Output) -> f32 {
        let at = o.reference.position;
        self.along += self.last.map_or(0.0, |l| f64::from((at - l).norm()));
        self.last = Some(at);
        self.along as f32
    }
}

/// The tilt of the tool at output `o`: the angle between its axis and the untilted
/// lookahead's, rad.
pub fn tilt(o: &Output) -> f32 {
    angle_between(&o.pose.tool_axis(), &o.reference.tool_axis())
}

/// Speed (m/s) and tilt (rad) of every tick.
pub fn profile(outputs: &[Output]) -> Profile {
    let mut p = Profile::default();
    let mut along = Along::default();
    for o in outputs {
        p.distance.push(along.at(o));
        p.speed.push(o.speed);
        p.tilt.push(tilt(o));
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

/// How closely a refined run reproduces the truth.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Fidelity {
    /// RMS speed difference, m/s.
    pub speed_rmse: f32,
    /// The same over the nominal speed.
    pub speed_rmse_of_nominal: f32,
    /// RMS tilt difference, rad.
    pub tilt_rmse: f32,
}

impl Fidelity {
    /// The fidelity of `refined` against `truth`, two runs of one path at `nominal_speed`.
    pub fn of(refined: &[Output], truth: &[Output], nominal_speed: f32) -> Self {
        let (speed_rmse, tilt_rmse) = fidelity(&profile(refined), &profile(truth));
        Self {
            speed_rmse,
            speed_rmse_of_nominal: speed_rmse / nominal_speed,
            tilt_rmse,
        }
    }
}

/// RMS differences of speed and tilt between two runs of one path, compared at the same
/// places along it (every millimetre, over the shorter run).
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

/// Infers the rules of `demo` on `demo_cad`, recorded on the robot `params`, and runs `path`
/// (already tagged) with them on the same robot.
pub fn transfer<const N: usize>(
    model: &RuleModel,
    demo: &[Sample],
    demo_cad: &Mesh,
    path: &Path<N>,
    params: ControlParams,
) -> Result<(Inference, Vec<Output>), TransferError> {
    let inferred = model.infer_demonstration(demo, demo_cad, crate::features::Pace::of(&params))?;
    let rules = RuleSet::new(&inferred.rules).map_err(TransferError::Rules)?;
    let outputs = simulate_all(path, &rules, params, None)?;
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

#[cfg(test)]
mod tests {
    use super::*;
    use knack_core::{Pose, RuleMask};

    /// A raster run back and forth over half a metre of x at `step` metres per tick, at
    /// 0.04 m/s except 0.02 m/s from 6.0 to 6.5 m along (so misaligned runs disagree there).
    fn run(step: f64, ticks: usize) -> Vec<Output> {
        (0..ticks)
            .map(|i| {
                let along = i as f64 * step;
                let x = (0.5 - (along % 1.0 - 0.5).abs()) as f32;
                let pose = Pose {
                    position: Vec3::new(x, 0.0, 0.0),
                    orientation: knack_core::Quat::identity(),
                };
                Output {
                    tick: i as u64,
                    pose,
                    velocity: Vec3::zeros(),
                    angular_velocity: Vec3::zeros(),
                    speed: if (6.0..6.5).contains(&along) {
                        0.02
                    } else {
                        0.04
                    },
                    reference: pose,
                    segment: None,
                    stroke: 0,
                    rules_acted: RuleMask::default(),
                    proximity: knack_core::Proximity::NONE,
                    done: false,
                    waypoint: 0,
                    stalled: false,
                }
            })
            .collect()
    }

    #[test]
    fn long_runs_stay_aligned_along_the_path() {
        // 12 m in ~40 µm steps: the two runs differ by 0.5 % in pace, not in where they slow.
        let (a, b) = (run(4.0e-5, 300_000), run(4.02e-5, 298_500));
        let (pa, pb) = (profile(&a), profile(&b));
        for p in [&pa, &pb] {
            let end = *p.distance.last().unwrap();
            assert!((end - 12.0).abs() < 0.01, "{end} m after 12 m");
        }
        let (speed, tilt) = fidelity(&pa, &pb);
        assert!(speed < 0.005 * 0.04, "speed RMSE {speed} m/s");
        assert_eq!(tilt, 0.0);
    }
}
