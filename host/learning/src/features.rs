//! Trajectory features, the single definition shared by dataset generation and inference.
//!
//! A demonstration is resampled by distance travelled: a sample every [`SAMPLE_SPACING`] metres
//! of tool motion (plus the first and the last), so that slow and fast executions of one path
//! give sequences of the same length and the time step itself carries the speed. Features are
//! forward differences between consecutive samples, [`FEATURES`] per step, every one of them
//! dimensionless and independent of the scene's pose:
//!
//! | column | what |
//! | --- | --- |
//! | `log_time` | ln of the step's duration over the robot's time scale ([`Pace::time_scale`]: the time one [`SAMPLE_SPACING`] takes at the robot's nominal speed) |
//! | `speed` | the step's speed over the robot's nominal speed |
//! | `lean` | the tool axis's component along the direction of travel (the sine of the lean an orientation rule sets; positive when the axis leans forwards) |
//! | `turn` | the angle between this step's direction of travel and the previous step's, radians |
//! | `spin` | the angle the tool turns through over the step, radians (about any axis) |
//! | `reach` | the robot's lookahead over ten [`SAMPLE_SPACING`]s (how far ahead of the tool a segment's rules start) |
//! | `damping_ratio` | the linear response's damping ratio, (body damping + `kd_linear`) / (2 √(`kp_linear` · mass)) |
//! | `tilt_rate` | the tool's angular natural frequency, √(`kp_angular` / inertia about a tilt axis), times ten time scales |
//! | `tilt_damping_ratio` | the angular response's damping ratio |
//! | `edge_near`, `crossing_near` | the distance to the nearest edge / crossing node of the workpiece's skeleton, over [`NEAR_RANGE`], capped at 1 |
//! | `corner` | 1 where the segmentation of the demonstration's own positions calls the point the robot's lookahead ahead of the step a corner (the controller applies a corner's rules while its lookahead point is on it) |
//!
//! The four robot columns are the same on every step: what is left of the robot's dynamics once
//! its pace is divided out (its length and its two responses, in the path's own length and
//! time), so a model trained on many robots can tell how each one answers a rule
//! (MODELS.md "Between robots"). They follow from the robot alone, not the recording.
//!
//! Dividing by the robot's own speed and time scale makes the same demonstration at another
//! pace, on a robot that is that much faster, give the same features; reading only lengths,
//! angles and dot products between the path's own directions and the tool's spray axis makes
//! any rotation or translation of the scene, and any roll of the tool about its spray axis,
//! give the same features (docs/design.md#features).

use knack_core::{SegmentClass, Target, Vec3};
use knack_formats::Sample;
use knack_geometry::skeleton::Skeleton;
use knack_geometry::Segmenter;

/// Distance travelled between two resampled points, metres.
pub const SAMPLE_SPACING: f32 = 0.004;
/// Width of a feature vector.
pub const FEATURES: usize = 12;
/// The feature names, in column order (the model's metadata and the dataset manifest carry them).
pub const FEATURE_NAMES: [&str; FEATURES] = [
    "log_time",
    "speed",
    "lean",
    "turn",
    "spin",
    "reach",
    "damping_ratio",
    "tilt_rate",
    "tilt_damping_ratio",
    "edge_near",
    "crossing_near",
    "corner",
];
/// Distance beyond which a node counts as far in `edge_near` / `crossing_near` (1), metres:
/// above the reference's largest proximity threshold (80 mm) by twice the default robot's
/// settling distance.
pub const NEAR_RANGE: f32 = 0.15;

/// The column of the speed over the nominal speed.
pub const SPEED: usize = 1;
/// The column of the lean's sine.
pub const LEAN: usize = 2;
/// The column of the turn between consecutive steps, rad.
pub const TURN: usize = 3;
/// The column of the distance to the nearest edge node of the workpiece's skeleton, over
/// [`NEAR_RANGE`] and capped at 1 (1 where there is none); the crossing's follows it.
pub const EDGE_NEAR: usize = 9;
/// The column of the corner flag (1 on steps the segmentation calls corners, else 0), the last.
pub const CORNER_FLAG: usize = 11;
/// The first of the four robot columns (`reach` to `tilt_damping_ratio`).
pub const ROBOT: usize = 5;

/// What a demonstration is measured against, from the robot it ran on: its nominal speed, its
/// lookahead (the controller applies a segment's rules while its lookahead point is on it,
/// so the corner flag is the class `lookahead` ahead of the tool), and how its body answers.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pace {
    /// Metres per second (`ControlParams::nominal_speed`).
    pub nominal_speed: f32,
    /// Metres (`ControlParams::lookahead`).
    pub lookahead: f32,
    /// The linear and angular responses: damping ratio, angular natural frequency (rad/s),
    /// angular damping ratio.
    pub response: Response,
}

/// How a robot's body answers its controller, the part of its dynamics that dividing by its
/// pace leaves.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Response {
    /// (body damping + `kd_linear`) / (2 √(`kp_linear` · mass)).
    pub damping_ratio: f32,
    /// √(`kp_angular` / inertia), the inertia the mean of the two axes a tilt turns about
    /// (the tool's x and y), rad/s.
    pub tilt_frequency: f32,
    /// (body angular damping + `kd_angular`) / (2 √(`kp_angular` · inertia)).
    pub tilt_damping_ratio: f32,
}

impl Response {
    pub fn of(robot: &knack_core::ControlParams) -> Self {
        let body = &robot.body;
        let inertia = 0.5 * (body.inertia[0] + body.inertia[1]);
        let ratio =
            |damping: f32, stiffness: f32, mass: f32| damping / (2.0 * (stiffness * mass).sqrt());
        Self {
            damping_ratio: ratio(
                body.linear_damping + robot.kd_linear,
                robot.kp_linear,
                body.mass,
            ),
            tilt_frequency: (robot.kp_angular / inertia).sqrt(),
            tilt_damping_ratio: ratio(
                body.angular_damping + robot.kd_angular,
                robot.kp_angular,
                inertia,
            ),
        }
    }
}

impl Pace {
    pub fn of(robot: &knack_core::ControlParams) -> Self {
        Self {
            nominal_speed: robot.nominal_speed(),
            lookahead: robot.lookahead,
            response: Response::of(robot),
        }
    }

    /// The four robot columns of every feature row (`reach` to `tilt_damping_ratio`): the
    /// same for the same robot at any pace ([`Self::faster`]).
    pub fn robot_columns(&self) -> [f64; 4] {
        let r = &self.response;
        let ten = 10.0 * f64::from(SAMPLE_SPACING);
        [
            f64::from(self.lookahead) / ten,
            f64::from(r.damping_ratio),
            f64::from(r.tilt_frequency) * 10.0 * self.time_scale(),
            f64::from(r.tilt_damping_ratio),
        ]
    }

    /// The same robot `k` times as fast: its speed times `k`, its time constants over `k`.
    pub fn faster(self, k: f32) -> Self {
        Self {
            nominal_speed: self.nominal_speed * k,
            response: Response {
                tilt_frequency: self.response.tilt_frequency * k,
                ..self.response
            },
            ..self
        }
    }

    /// Steps (of [`SAMPLE_SPACING`]) from the tool to its lookahead point.
    fn steps_ahead(&self) -> usize {
        let steps = (self.lookahead / SAMPLE_SPACING).round();
        if steps.is_finite() && steps > 0.0 {
            steps as usize
        } else {
            0
        }
    }

    /// Seconds one [`SAMPLE_SPACING`] takes at the nominal speed.
    pub fn time_scale(&self) -> f64 {
        f64::from(SAMPLE_SPACING) / f64::from(self.nominal_speed)
    }
}

/// Keeps a sample every [`SAMPLE_SPACING`] of straight-line distance from the last kept one,
/// placed exactly there: where the recorded motion crosses that distance between two samples,
/// time, position and orientation are interpolated at the crossing (and a gap of several
/// spacings between two samples gets a kept sample at each). So the kept samples, and the
/// features, move continuously with the recording: a position rounded differently (a part far
/// from the origin in single precision) or a sample taken a little earlier changes them a
/// little, never by a whole sampling interval.
#[derive(Clone, Debug, Default)]
pub struct Resampler {
    kept: Vec<Sample>,
    last: Option<Sample>,
}

impl Resampler {
    pub fn push(&mut self, s: Sample) {
        let Some(mut from) = self.kept.last().copied() else {
            self.kept.push(s);
            self.last = Some(s);
            return;
        };
        let mut a = self.last.unwrap_or(from);
        let spacing = f64::from(SAMPLE_SPACING);
        while distance(&s, &from) >= spacing {
            let crossing = crossing(&from, &a, &s, spacing);
            self.kept.push(crossing);
            (from, a) = (crossing, crossing);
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

fn distance(a: &Sample, b: &Sample) -> f64 {
    (a.position.cast::<f64>() - b.position.cast::<f64>()).norm()
}

/// The point of the segment from `a` (closer to `from` than `spacing`) to `b` (not closer) at
/// exactly `spacing` from `from`, with time and orientation interpolated alike.
fn crossing(from: &Sample, a: &Sample, b: &Sample, spacing: f64) -> Sample {
    let (k, pa, pb) = (
        from.position.cast::<f64>(),
        a.position.cast::<f64>(),
        b.position.cast::<f64>(),
    );
    let (r, w) = (pa - k, pb - pa);
    let (ww, rw) = (w.dot(&w), r.dot(&w));
    let u = if ww > 0.0 {
        let disc = (rw * rw - ww * (r.dot(&r) - spacing * spacing)).max(0.0);
        ((disc.sqrt() - rw) / ww).clamp(0.0, 1.0)
    } else {
        1.0
    };
    Sample {
        t: a.t + u * (b.t - a.t),
        position: (pa + w * u).cast::<f32>(),
        orientation: a.orientation.nlerp(&b.orientation, u as f32),
    }
}

/// Resamples any trajectory (a simulation's every tick, or a trajectory CSV's rows).
pub fn resample(samples: impl IntoIterator<Item = Sample>) -> Vec<Sample> {
    let mut r = Resampler::default();
    samples.into_iter().for_each(|s| r.push(s));
    r.finish()
}

/// Resamples `samples` from the point `offset` metres (straight-line distance, less than
/// [`SAMPLE_SPACING`]) from the first, as if the recording had started there: the kept samples
/// fall at another place along the path ([`PHASES`]). Empty where the path never gets that far.
pub fn resample_from(samples: &[Sample], offset: f64) -> Vec<Sample> {
    let Some((first, rest)) = samples.split_first() else {
        return Vec::new();
    };
    if offset <= 0.0 {
        return resample(samples.iter().copied());
    }
    let Some(far) = rest.iter().position(|s| distance(s, first) >= offset) else {
        return Vec::new();
    };
    let before = if far == 0 { first } else { &rest[far - 1] };
    let start = crossing(first, before, &rest[far], offset);
    resample(std::iter::once(start).chain(rest[far..].iter().copied()))
}

/// How many places along the path a demonstration's feature steps are laid at for inference
/// ([`resample_from`] at offsets `k / PHASES` of [`SAMPLE_SPACING`]), the network's answers
/// averaged over them: where the steps fall against a corner moves the corner's features,
/// and a recording that starts a little later, or a pose that rounds the positions
/// differently, moves the steps (MODELS.md, "Pose and pace"). Averaged over a whole spacing,
/// the answer hardly depends on where the recording starts.
pub const PHASES: usize = 8;

/// [`prepare`] at each of the [`PHASES`] places along the path (the first is `prepare`'s own).
pub fn prepare_phases(
    recorded: Vec<Sample>,
    pace: Pace,
) -> (Vec<Vec<Sample>>, crate::denoise::Noise) {
    let (denoised, noise) = crate::denoise::denoise(recorded, pace);
    let spacing = f64::from(SAMPLE_SPACING);
    let phases = (0..PHASES)
        .map(|k| resample_from(&denoised, spacing * k as f64 / PHASES as f64))
        .collect();
    (phases, noise)
}

/// The most path a demonstration may travel to be prepared ([`prepare`]), metres: 250,000
/// samples of [`SAMPLE_SPACING`], ten times a long car-body demonstration. A recording whose
/// samples jump by kilometres would otherwise make millions of samples.
pub const MAX_TRAVEL: f64 = 1000.0;

/// The length of the recorded path: the sum of the straight-line distances between
/// consecutive samples, metres.
pub fn travel(recorded: &[Sample]) -> f64 {
    recorded.windows(2).map(|w| distance(&w[0], &w[1])).sum()
}

/// A recorded demonstration made ready for [`features`] by a robot of `pace`: its measurement
/// noise taken out ([`denoise`](crate::denoise::denoise); a clean recording is kept as it is),
/// then resampled, with the noise found. Dataset generation and inference both come through
/// here.
pub fn prepare(recorded: Vec<Sample>, pace: Pace) -> (Vec<Sample>, crate::denoise::Noise) {
    let (denoised, noise) = crate::denoise::denoise(recorded, pace);
    (resample(denoised), noise)
}

/// The features of a resampled trajectory at `pace` on a workpiece whose skeleton (from its
/// mesh, [`Skeleton::of_mesh`]) is `skeleton`: one row per consecutive pair.
pub fn features(samples: &[Sample], pace: Pace, skeleton: &Skeleton) -> Vec<[f32; FEATURES]> {
    let points: Vec<[f64; 3]> = samples
        .iter()
        .map(|s| s.position.map(f64::from).into())
        .collect();
    let near = skeleton.proximity(points.iter().copied());
    let near = |i: usize, kind: usize| {
        near.get(i)
            .map_or(1.0, |d| f64::from(d[kind].min(NEAR_RANGE) / NEAR_RANGE))
    };
    let segmented = Segmenter::default().segment(&points, &vec![0; points.len()]);
    // The class at the lookahead point: where the controller applies its rules.
    let ahead = pace.steps_ahead();
    let classes =
        (0..segmented.len()).map(|i| segmented[(i + ahead).min(segmented.len().saturating_sub(1))]);
    let direction = |a: &[f64; 3], b: &[f64; 3]| {
        let d = nalgebra::Vector3::from([0, 1, 2].map(|k| b[k] - a[k]));
        d / d.norm().max(1e-12)
    };
    let [reach, damping, tilt_rate, tilt_damping] = pace.robot_columns();
    let mut previous = None;
    samples
        .windows(2)
        .zip(points.windows(2))
        .zip(classes)
        .enumerate()
        .map(|(i, ((w, p), class))| {
            let (a, b) = (&w[0], &w[1]);
            let dt = (b.t - a.t).max(1e-12);
            let length = (b.position - a.position).map(f64::from).norm();
            let u = direction(&p[0], &p[1]);
            let axis = (a.orientation * Vec3::z()).map(f64::from);
            let turn = previous.map_or(0.0, |v: nalgebra::Vector3<f64>| angle(&v, &u));
            previous = Some(u);
            let corner = f64::from(u8::from(class == SegmentClass::Corner));
            [
                (dt / pace.time_scale()).ln(),
                length / dt / f64::from(pace.nominal_speed),
                axis.dot(&u),
                turn,
                spin(a, b),
                reach,
                damping,
                tilt_rate,
                tilt_damping,
                near(i, 0),
                near(i, 1),
                corner,
            ]
            .map(|x| x as f32)
        })
        .collect()
}

/// The angle between two unit vectors, precise at small angles.
fn angle(a: &nalgebra::Vector3<f64>, b: &nalgebra::Vector3<f64>) -> f64 {
    a.cross(b).norm().atan2(a.dot(b))
}

/// The angle of the rotation from `a`'s orientation to `b`'s, precise at small angles.
fn spin(a: &Sample, b: &Sample) -> f64 {
    let q = (a.orientation.inverse() * b.orientation).into_inner();
    let q = q.cast::<f64>();
    2.0 * q.imag().norm().atan2(q.w.abs())
}

/// A warning when a demonstration's straights run far from what `pace`'s robot can do with a
/// velocity rule (its range, 0.1 to 3 times the nominal speed, with a margin of 2 either side):
/// naming both speeds, and a hint where the ratio is that of a unit mistaken (positions in
/// millimetres read as metres, times in milliseconds read as seconds). `None` when the
/// demonstration's pace is in range, or it has no straight steps.
pub fn pace_warning(features: &[[f32; FEATURES]], pace: Pace) -> Option<String> {
    let ratio = straight_pace(features)?;
    let (lo, hi) = knack_core::RuleKind::VelocityScale.range();
    if (lo / 2.0..=hi * 2.0).contains(&ratio) {
        return None;
    }
    let hint = if ratio > 300.0 {
        "; the positions look like millimetres read as metres (declare them: --units mm), or the times like seconds read as milliseconds"
    } else if ratio < 1.0 / 300.0 {
        "; the times look like milliseconds read as seconds (declare them: --time-unit ms), or the positions like metres read as millimetres"
    } else {
        "; was it recorded on another robot? (declare it: --robot)"
    };
    Some(format!(
        "the demonstration's straights run at {:.4} m/s, {ratio:.3} times the robot's nominal speed of {:.4} m/s, outside what a velocity rule does ({lo} to {hi} times){hint}",
        ratio * pace.nominal_speed,
        pace.nominal_speed
    ))
}

/// The median speed over the straight steps, over the nominal speed (the element at index
/// n / 2 of the n sorted values; the trainer's export takes the same for the model's `seen`
/// range); `None` without straight steps.
pub fn straight_pace(features: &[[f32; FEATURES]]) -> Option<f32> {
    let mut speeds: Vec<f32> = features
        .iter()
        .filter(|f| f[CORNER_FLAG] == 0.0)
        .map(|f| f[SPEED])
        .collect();
    speeds.sort_by(f32::total_cmp);
    speeds.get(speeds.len() / 2).copied()
}

/// Width of a steady state for [`straight_steady_state`] and [`proximity_steady_state`] (speed
/// factor, or radians): the densest stretch of the speeds, the middle 40 % of the leans.
pub const SETTLED_SPREAD: f32 = 0.02;

/// Straight steps within this many steps (of [`SAMPLE_SPACING`]) of a corner step are left out
/// of [`straight_steady_state`]: the tool is still settling there after the corner (the
/// corner flag is the lookahead's class, a lookahead ahead of the tool, so the margin covers it
/// too).
pub const SETTLING_STEPS: usize = 17;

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

/// How far from the nominal speed (factor 1) a settled straight step's speed must lie to count
/// towards a straight rule's reading: half the smallest deviation an active rule has (0.1).
/// Steps closer are where no straight rule acts: a transit between strokes (a T-shape's runs
/// back along the bar it painted, a window's between its bars), its ramps, or a straight
/// without a rule.
pub const SPEED_BAND: f32 = 0.05;

/// The same for the lean, radians: a quarter of the smallest tilt, so that a small tilt
/// swinging about its value keeps its swings.
pub const TILT_BAND: f32 = 0.025;

/// Share of the off-nominal settled speeds the densest stretch must hold for a reading.
const PLATEAU_SHARE: f32 = 0.4;

/// The same share for the speed near a proximity rule's nodes: a zone is short, and the ramps
/// into it and out of a corner there (an edge node is a frame's corner) fill most of it.
/// Chosen on the window validation split (0.1 to 0.4 tried: MODELS.md).
const PROXIMITY_SHARE: f32 = 0.2;

/// Fewest steps (of [`SAMPLE_SPACING`]) a speed plateau must hold for a reading: 32 mm of
/// path (MODELS.md, "Injected values", says how it was chosen).
pub const PLATEAU_STEPS: usize = 8;

/// The reach of a predicted proximity rule, as the readings use it: the steps closer than its
/// threshold to a node of its type.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NodeReach {
    column: usize,
    within: f32,
}

impl NodeReach {
    /// The reach of a rule targeting `target` (`edge` or `crossing`; another has none) with
    /// `threshold` metres, capped at the distance features' range ([`NEAR_RANGE`]).
    pub fn of(target: Target, threshold: f32) -> Option<Self> {
        let column = match target {
            Target::Edge => EDGE_NEAR,
            Target::Crossing => EDGE_NEAR + 1,
            _ => return None,
        };
        let within = threshold.clamp(0.0, NEAR_RANGE) / NEAR_RANGE;
        Some(Self { column, within })
    }

    /// True on a step within the reach (a step with no node of the type in range reads 1).
    fn holds(&self, step: &[f32; FEATURES]) -> bool {
        step[self.column] < self.within.min(1.0)
    }
}

/// What a demonstration shows on its straight steps (corner flag 0, away from corners by
/// [`SETTLING_STEPS`]), read from its features: the speed (over the nominal speed) and the
/// lean of the tool (the angle between its spray axis and the plane normal to the direction of
/// travel: positive when the axis leans along it, the orientation rule's sign) at which they
/// settle. On straights the controller settles, so where a rule acts there these are its value:
/// knack-core holds a velocity rule's speed and an orientation rule's tilt closely in steady
/// state. Both readings leave out the settled steps at the nominal ([`SPEED_BAND`],
/// [`TILT_BAND`]), so a transit at the nominal pace and orientation (a recording does not mark
/// its strokes) does not pull them, however long, and the steps within `away` (a predicted
/// proximity rule's reach, where its factor may hold the speed). The speed is the median of
/// the densest stretch [`SETTLED_SPREAD`] wide of the rest ([`plateau`]), the lean the median
/// of the rest where its middle 40 % lie within [`SETTLED_SPREAD`] ([`settled`]: a tilt's
/// swings cluster at their turning points, which a densest stretch would read). Short, fast
/// demonstrations do not settle (the tool's tilt is underdamped and swings over a whole L-shape
/// arm at three times the nominal speed), nor do short straights.
pub fn straight_steady_state(
    features: &[[f32; FEATURES]],
    away: Option<NodeReach>,
) -> [Option<f32>; 2] {
    let (speeds, leans): (Vec<f32>, Vec<f32>) = features
        .iter()
        .zip(settled_straights(features))
        .filter(|(f, keep)| *keep && !away.is_some_and(|r| r.holds(f)))
        .map(|(f, _)| (f[SPEED], f[LEAN].clamp(-1.0, 1.0).asin()))
        .unzip();
    [
        plateau(speeds, 1.0, SPEED_BAND),
        settled(leans, 0.0, TILT_BAND),
    ]
}

/// The speed (over the nominal speed) at which a demonstration settles within `reach` on
/// straight steps (corner flag 0): where a proximity rule wins on the force there, its factor.
/// Leaves out the steps at the straights' own speed (`straight`, their reading where a
/// straight rule acts; `None` where none does) and at the nominal (in transit, where no
/// proximity rule acts), each within [`SPEED_BAND`]: the proximity rule is out-voted there.
/// Then the median of the densest stretch [`SETTLED_SPREAD`] wide of the rest, where it holds
/// [`PROXIMITY_SHARE`] of them and at least [`PLATEAU_STEPS`] ([`plateau_of`]). A short reach
/// gives none: the tool is still settling into the node's speed when it leaves.
pub fn proximity_steady_state(
    features: &[[f32; FEATURES]],
    reach: NodeReach,
    straight: Option<f32>,
) -> Option<f32> {
    let near: Vec<f32> = features
        .iter()
        .filter(|f| f[CORNER_FLAG] == 0.0 && reach.holds(f))
        .map(|f| f[SPEED])
        .filter(|v| (v - 1.0).abs() > SPEED_BAND)
        .collect();
    plateau_of(near, straight.unwrap_or(1.0), SPEED_BAND, PROXIMITY_SHARE)
}

/// Steps (of [`SAMPLE_SPACING`]) either side of a speed crossing within which the speed must
/// settle on each side for [`proximity_threshold`] to count it: 100 mm of path, ten times the
/// default robot's settling distance.
pub const CROSSING_STEPS: usize = 25;

/// Steps in a row the speed must hold at a value (within [`SPEED_BAND`]) to count as settled
/// there for [`proximity_threshold`]: a corner's ramp passes through in one or two.
pub const CROSSING_HOLD: usize = 4;

/// The threshold of a proximity rule whose factor `factor` the demonstration shows (its
/// [`proximity_steady_state`]) where the straights run at `outside`, read from where the speed
/// crosses halfway between the two on straight steps: the distance to the nearest node of
/// `reach`'s type at a crossing into the factor (the tool entering the zone, a settling
/// distance late) and at one out of it (leaving, as late), the mean of the two medians. The
/// body's lag shifts the two by nearly as much either way (the speeds on the two sides
/// differ), so it nearly cancels. Counts only a crossing
/// between straight steps, with the speed settled at the value before it and at the other
/// after it within [`CROSSING_STEPS`], [`CROSSING_HOLD`] steps in a row (so not a corner's
/// ramp, nor noise about the midpoint away from a zone's edge), on straight steps outside the
/// zone; inside, the factor may hold on into a corner (an edge node is a frame's corner). None
/// without a crossing each way (a zone the tool enters or leaves only on corners), nor where
/// the factor does not stand out from the straights.
pub fn proximity_threshold(
    features: &[[f32; FEATURES]],
    reach: NodeReach,
    factor: f32,
    outside: f32,
) -> Option<f32> {
    if (factor - outside).abs() < 2.0 * SPEED_BAND {
        return None;
    }
    let mid = 0.5 * (factor + outside);
    let straight = |i: usize| features.get(i).is_some_and(|f| f[CORNER_FLAG] == 0.0);
    // The speed holds at `value` for [`CROSSING_HOLD`] steps in a row within the steps `order`
    // walks (a ramp passing through it does not), all straight outside the zone; inside, the
    // factor may hold on into a corner (an edge node is a frame's corner).
    let settles = |order: &mut dyn Iterator<Item = usize>, value: f32, inside: bool| {
        let mut run = 0;
        order
            .take(CROSSING_STEPS)
            .take_while(|&i| inside || straight(i))
            .any(|i| {
                run = if (features[i][SPEED] - value).abs() < SPEED_BAND {
                    run + 1
                } else {
                    0
                };
                run >= CROSSING_HOLD
            })
    };
    let (mut entering, mut leaving) = (Vec::new(), Vec::new());
    for (i, pair) in features.windows(2).enumerate() {
        let [a, b] = [pair[0][SPEED] - mid, pair[1][SPEED] - mid];
        let [near_a, near_b] = [pair[0][reach.column], pair[1][reach.column]];
        if (a < 0.0) == (b < 0.0) || !straight(i) || !straight(i + 1) || near_a.max(near_b) >= 1.0 {
            continue;
        }
        let into = (b > a) == (factor > outside);
        let (before, after) = if into {
            (outside, factor)
        } else {
            (factor, outside)
        };
        let (before_inside, after_inside) = (!into, into);
        if !settles(&mut (0..=i).rev(), before, before_inside)
            || !settles(&mut (i + 1..features.len()), after, after_inside)
        {
            continue;
        }
        let at = near_a + (near_b - near_a) * a / (a - b);
        if into { &mut entering } else { &mut leaving }.push(at * NEAR_RANGE);
    }
    let median = |mut v: Vec<f32>| {
        v.sort_by(f32::total_cmp);
        v.get(v.len() / 2).copied()
    };
    Some(0.5 * (median(entering)? + median(leaving)?))
}

/// The median of the densest stretch [`SETTLED_SPREAD`] wide of the `values` off `neutral` by
/// more than `band`, if it holds [`PLATEAU_SHARE`] of them and at least [`PLATEAU_STEPS`]: the
/// speed's plateau, even where a fast run's ramps fill the middle percentiles.
fn plateau(values: Vec<f32>, neutral: f32, band: f32) -> Option<f32> {
    plateau_of(values, neutral, band, PLATEAU_SHARE)
}

/// [`plateau`] with the share `share` instead of [`PLATEAU_SHARE`].
fn plateau_of(values: Vec<f32>, neutral: f32, band: f32, share: f32) -> Option<f32> {
    let values = sorted_off(values, neutral, band);
    let (mut densest, mut start) = (0..0, 0);
    for end in 0..values.len() {
        while values[end] - values[start] > SETTLED_SPREAD {
            start += 1;
        }
        if end + 1 - start > densest.len() {
            densest = start..end + 1;
        }
    }
    let stretch = &values[densest];
    let enough =
        stretch.len() >= PLATEAU_STEPS && stretch.len() as f32 >= share * values.len() as f32;
    enough
        .then(|| stretch.get(stretch.len() / 2).copied())
        .flatten()
}

/// `values` farther than `band` from `neutral`, in ascending order.
fn sorted_off(mut values: Vec<f32>, neutral: f32, band: f32) -> Vec<f32> {
    values.retain(|v| (v - neutral).abs() > band);
    values.sort_by(f32::total_cmp);
    values
}

/// The median of `values` off `neutral` by more than `band`, if the middle 40 % of
/// them (30th to 70th percentile) lie within [`SETTLED_SPREAD`]: the median is then on the
/// plateau, however long the ramps into it (a straight run at three times the nominal speed
/// spends a quarter of its steps getting there).
fn settled(values: Vec<f32>, neutral: f32, band: f32) -> Option<f32> {
    let values = sorted_off(values, neutral, band);
    let at = |tenths: usize| values.get(values.len() * tenths / 10).copied();
    let (low, median, high) = (at(3)?, at(5)?, at(7)?);
    (high - low <= SETTLED_SPREAD).then_some(median)
}

#[cfg(test)]
mod tests {
    use super::*;
    use knack_core::Quat;

    /// Invariant: resampled from an offset, the first kept sample lies that far from the
    /// recording's first (time interpolated alike), every later one a spacing from the one
    /// before; from 0 the resampling is the plain one, and an offset the path never reaches
    /// gives none. On a bent path of random ticks, for random offsets under a spacing.
    #[test]
    fn resampling_from_an_offset_starts_there() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        for _ in 0..20 {
            let turn = rng.random_range(0.0..std::f32::consts::PI);
            let mut t = 0.0;
            let samples: Vec<Sample> = (0..400)
                .map(|i| {
                    t += rng.random_range(0.0005..0.002);
                    let s = (i as f32 * 0.0001).min(0.02);
                    let r = (i as f32 * 0.0001 - 0.02).max(0.0);
                    Sample {
                        t,
                        position: Vec3::new(s + r * turn.cos(), r * turn.sin(), 0.0),
                        orientation: Quat::identity(),
                    }
                })
                .collect();
            assert_eq!(
                resample_from(&samples, 0.0),
                resample(samples.iter().copied())
            );
            let offset = rng.random_range(0.0002..f64::from(SAMPLE_SPACING));
            let kept = resample_from(&samples, offset);
            let first = distance(&kept[0], &samples[0]);
            assert!((first - offset).abs() < 1e-6, "{first} for {offset}");
            assert!(kept[0].t > samples[0].t && kept[0].t < samples[samples.len() - 1].t);
            for w in kept[..kept.len() - 1].windows(2) {
                let d = distance(&w[0], &w[1]);
                assert!((d - f64::from(SAMPLE_SPACING)).abs() < 1e-6, "{d}");
            }
            assert!(resample_from(&samples[..2], offset).is_empty());
        }
    }

    #[test]
    fn resampling_keeps_a_sample_per_spacing_and_features_carry_speed() {
        let samples = (0..=1000).map(|i| Sample {
            t: i as f64 * 0.001,
            position: Vec3::new(i as f32 * 0.00004, 0.0, 0.0),
            orientation: Quat::identity(),
        });
        let kept = resample(samples);
        assert_eq!(kept.len(), 11, "0.04 m at 4 mm, plus the start");
        let f = features(
            &kept,
            Pace {
                nominal_speed: 0.02,
                ..Pace::of(&knack_core::ControlParams::default())
            },
            &Skeleton::default(),
        );
        assert_eq!(f.len(), 10);
        assert!(
            f.iter()
                .all(|r| r[EDGE_NEAR] == 1.0 && r[EDGE_NEAR + 1] == 1.0),
            "no node: far"
        );
        for (i, row) in f.iter().enumerate() {
            assert!(
                (row[SPEED] - 2.0).abs() < 1e-3,
                "twice the nominal speed: {row:?}"
            );
            // A step is 100 or 101 ticks (4 mm in f32 steps of 0.04 mm): 1 % either way;
            // the last is what is left.
            assert!(
                i + 1 == f.len() || (row[0] - 0.5f32.ln()).abs() < 0.011,
                "half the time scale: {row:?}"
            );
            assert_eq!(
                &row[LEAN..ROBOT],
                &[0.0, 0.0, 0.0],
                "straight, no lean, no spin"
            );
            assert_eq!(&row[EDGE_NEAR..], &[1.0, 1.0, 0.0], "no node near");
            // The default robot: 20 mm ahead, damping ratio 1/√2, tilt √5 rad/s over 0.2 s
            // (the time scale of a robot at 0.02 m/s), damping ratio 4 / (2 √20).
            let expected = [0.5, 0.5f64.sqrt(), 5f64.sqrt() * 2.0, 0.2f64.sqrt()];
            for (got, want) in row[ROBOT..EDGE_NEAR].iter().zip(expected) {
                assert!(
                    (f64::from(*got) - want).abs() < 1e-6,
                    "robot columns {row:?}"
                );
            }
        }
    }
}
