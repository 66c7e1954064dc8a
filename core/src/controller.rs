//! The control tick: lookahead, rules, PD wrench, RK4.

use crate::body::{BodyState, Dynamics, Wrench};
use crate::digest::Fnv64;
use crate::geometry::{rotation_vector, Pose, Quat, Vec3};
use crate::params::{ControlParams, ParamError};
use crate::path::{Path, Proximity, SegmentClass};
use crate::pursuit::{Cursor, Lookahead};
use crate::rules::{Effect, RuleMask, RuleSet};
use nalgebra::Quaternion;

/// What one tick did. The state is the one at the end of the tick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Output {
    /// Ticks completed since the controller was made; time is `tick / rate_hz` seconds.
    pub tick: u64,
    /// Tool pose.
    pub pose: Pose,
    /// Linear velocity, m/s, world frame.
    pub velocity: Vec3,
    /// Angular velocity, rad/s, tool frame.
    pub angular_velocity: Vec3,
    /// |velocity|, m/s.
    pub speed: f32,
    /// The untilted lookahead pose pursued during the tick.
    pub reference: Pose,
    /// Class at the lookahead point; `None` in transit between strokes and when done.
    pub segment: Option<SegmentClass>,
    /// Stroke being followed (or approached, in transit).
    pub stroke: u16,
    /// Which rules of the rule set acted.
    pub rules_acted: RuleMask,
    /// The tagged node distances the proximity rules read this tick: the progress point's
    /// nearer waypoint's ([`Proximity::NONE`] in transit and when done).
    pub proximity: Proximity,
    /// The last stroke's end has been reached; the tool holds it.
    pub done: bool,
    /// The waypoint the tool is at or heading for: the start of the segment its progress lies
    /// on, or a transit's destination.
    pub waypoint: u32,
    /// The tool has not progressed along the path (1 µm) for `stall_timeout` seconds while
    /// not done: something keeps it from the lookahead point.
    pub stalled: bool,
}

/// The longest a run of `path` with `rules` from rest on its start should take, seconds; a run
/// still going after it is held up by something. Derived from the body, not measured:
/// - every metre of stroke and transit at the slowest factor's speed, counted twice (the tool
///   slows and builds up speed again at bends);
/// - each stroke is arrived at twice (its start after a transit, its end), and each arrival
///   closes the last lookahead to `arrival_tolerance` exponentially, with the time constant
///   (damping + kd) / (factor · kp), after the body's own lag mass / (damping + kd); doubled.
pub fn time_bound<const N: usize>(params: &ControlParams, path: &Path<N>, rules: &RuleSet) -> f32 {
    let slowest = rules.slowest_factor();
    let damping = params.body.linear_damping + params.kd_linear;
    let cruise = (path.length() + path.transit_length()) / (params.nominal_speed() * slowest);
    let closing = damping / (slowest * params.kp_linear);
    let ratio = (params.lookahead / params.arrival_tolerance).max(core::f32::consts::E);
    let arrival = closing * libm::logf(ratio) + params.body.mass / damping;
    2.0 * cruise + 2.0 * (2.0 * arrival) * path.stroke_count() as f32
}

/// The fixed-rate controller. One [`Controller::step`] per tick.
///
/// The path and the rules are arguments of `step`, read once per tick: handing it another path
/// or rule set between two ticks swaps them at that boundary, whole. A path whose fingerprint
/// differs from the last one starts over from the body's current pose (with a transit to its
/// first waypoint).
///
/// The tick works in a frame that moves with the tool: the body's position is kept relative to
/// an origin on the waypoint it is at (the start of its progress segment, or a transit's
/// destination), rebased when that waypoint changes. Nearby f32 coordinates subtract exactly,
/// so a slow tick's few micrometres of motion are resolved as well 100 m from the world's origin
/// as at it; only the reported pose is absolute (to the f32 resolution there).
#[derive(Clone, Debug)]
pub struct Controller {
    params: ControlParams,
    dynamics: Dynamics,
    dt: f32,
    tick: u64,
    /// Absolute position of the frame the state is kept in.
    origin: Vec3,
    /// The body, its position relative to `origin`.
    state: BodyState,
    cursor: Cursor,
    /// The stall watch's limit in ticks, and the slowest factor it was worked out for: it
    /// changes only with the rule set, so it is not recomputed every tick.
    stall: (f32, u32),
}

impl Controller {
    /// A controller at rest at `start`, with validated parameters.
    pub fn new(params: ControlParams, start: Pose) -> Result<Self, ParamError> {
        params.validate()?;
        let empty: Path<0> = Path::new();
        Ok(Self {
            params,
            dynamics: Dynamics::new(&params.body),
            dt: params.dt(),
            tick: 0,
            origin: start.position,
            state: BodyState::at_rest(Vec3::zeros(), start.orientation),
            cursor: Cursor::start(&empty, &start),
            stall: (1.0, params.stall_ticks(1.0)),
        })
    }

    /// A controller at rest on the first waypoint of `path` (identity pose if it is empty).
    pub fn at_start<const N: usize>(
        params: ControlParams,
        path: &Path<N>,
    ) -> Result<Self, ParamError> {
        let start = path.waypoint(0).map_or(Pose::at(Vec3::zeros()), |w| Pose {
            position: w.position,
            orientation: w.orientation,
        });
        Self::new(params, start)
    }

    /// A controller whose robot is at rest at `at`, part-way along `path`: a restarted
    /// controller resuming a run. It goes on from waypoint `next` (a transit to it, then its
    /// stroke onward; the last waypoint if `next` is past it).
    pub fn resume<const N: usize>(
        params: ControlParams,
        path: &Path<N>,
        at: Pose,
        next: u32,
    ) -> Result<Self, ParamError> {
        let mut c = Self::new(params, at)?;
        c.cursor = Cursor::resume(path, &at, next);
        Ok(c)
    }

    /// The parameters.
    pub fn params(&self) -> &ControlParams {
        &self.params
    }

    /// Ticks completed.
    pub fn tick(&self) -> u64 {
        self.tick
    }

    /// The body's state now (its position absolute).
    pub fn state(&self) -> BodyState {
        BodyState {
            position: self.state.position + self.origin,
            ..self.state
        }
    }

    /// Moves the frame's origin to `anchor`, re-expressing the body's position in it.
    fn rebase(&mut self, anchor: Vec3) {
        if anchor != self.origin {
            self.state.position += self.origin - anchor;
            self.origin = anchor;
        }
    }

    /// Runs one tick on `path` with `rules`.
    pub fn step<const N: usize>(&mut self, path: &Path<N>, rules: &RuleSet) -> Output {
        if self.cursor.fingerprint() != path.fingerprint() {
            let pose = Pose {
                position: self.state.position + self.origin,
                orientation: self.state.orientation,
            };
            self.cursor = Cursor::start(path, &pose);
            info!("controller: new path at tick {}", self.tick);
        }
        if let Some(anchor) = self.cursor.anchor(path) {
            self.rebase(anchor);
        }
        let p = self.state.position;
        let look = self
            .cursor
            .lookahead(path, &p, &self.origin, self.params.lookahead);
        let effect = rules.effect(look.segment);
        let (force_scale, acted) = rules.force_scale(&effect, &look.proximity);
        let wrench = self.wrench(&tilted(&look, &effect), &effect, force_scale);
        self.cursor
            .advance(path, &look, &p, self.params.arrival_tolerance);
        self.state = self.state.advance(&self.dynamics, &wrench, self.dt);
        self.tick = self.tick.wrapping_add(1);
        Output {
            tick: self.tick,
            pose: Pose {
                position: self.state.position + self.origin,
                orientation: self.state.orientation,
            },
            velocity: self.state.velocity,
            angular_velocity: self.state.angular_velocity,
            speed: self.state.velocity.norm(),
            reference: Pose {
                position: look.reference.position + self.origin,
                orientation: look.reference.orientation,
            },
            segment: look.segment,
            stroke: look.stroke,
            rules_acted: acted,
            proximity: look.proximity,
            done: look.done,
            waypoint: self.cursor.waypoint(),
            stalled: !look.done && self.cursor.still_ticks() > self.stall_limit(rules),
        }
    }

    /// Ticks without progress after which `rules` count the tool as stalled.
    fn stall_limit(&mut self, rules: &RuleSet) -> u32 {
        let slowest = rules.slowest_factor();
        if slowest != self.stall.0 {
            self.stall = (slowest, self.params.stall_ticks(slowest));
        }
        self.stall.1
    }

    /// PD force (world frame) and torque (tool frame) toward `target`: the force's drive
    /// scaled by `force_scale` (the velocity or proximity rule in force), the torque's by the
    /// velocity rule. The torque acts on the rotation vector of q⁻¹ q_target, the orientation
    /// error seen from the tool: the world-frame error rotvec(q_target q⁻¹) expressed in the
    /// tool frame.
    fn wrench(&self, target: &Pose, effect: &Effect, force_scale: f32) -> Wrench {
        let scale = effect.effort_scale;
        let p = &self.params;
        let s = &self.state;
        let error = s.orientation.quaternion().conjugate() * target.orientation.quaternion();
        // A rule scales the driving (proportional) terms only: the steady-state speed, where
        // it balances the damping of the body and of the D gain, then scales by the rule's
        // factor on every robot. (Scaling the D term too gave k (c + kd) / (k kd + c) instead,
        // so the same rule meant another speed on a robot with kd > 0.)
        let drive = (target.position - s.position) * p.kp_linear;
        let turn = rotation_vector(&error) * p.kp_angular;
        Wrench {
            force: drive * force_scale - s.velocity * p.kd_linear,
            torque: turn * scale - s.angular_velocity * self.turn_damping(effect.damping_gain),
        }
    }

    /// The angular D gain for an effect's `damping_gain` g = √max(scale, 1). Above effort 1
    /// the rotation is damped by g times the robot's total (body and D gain), so a faster
    /// rule keeps the tilt's damping ratio instead of ringing (ζ 0.45 → 0.26 at 3 on the
    /// default robot); below 1 it is the robot's own `kd_angular` and the slower rotation is
    /// only better damped. Nothing here sets a speed, so the steady speed is untouched.
    fn turn_damping(&self, gain: f32) -> f32 {
        let p = &self.params;
        let total = p.body.angular_damping + p.kd_angular;
        p.kd_angular + (gain - 1.0) * total
    }
}

impl Fnv64 {
    /// Mixes in every field of a controller output sample.
    pub fn write_output(&mut self, o: &Output) {
        self.write(&o.tick.to_le_bytes());
        self.write_f32s(o.pose.position.iter());
        self.write_f32s(o.pose.orientation.coords.iter());
        self.write_f32s(o.velocity.iter());
        self.write_f32s(o.angular_velocity.iter());
        self.write_f32(o.speed);
        self.write_f32s(o.reference.position.iter());
        self.write_f32s(o.reference.orientation.coords.iter());
        self.write(&[
            o.segment.map_or(0xff, |s| s as u8),
            o.rules_acted.bits(),
            u8::from(o.done),
            u8::from(o.stalled),
        ]);
        self.write(&o.stroke.to_le_bytes());
        self.write(&o.waypoint.to_le_bytes());
        self.write_f32(o.proximity.edge);
        self.write_f32(o.proximity.crossing);
    }
}

/// The lookahead pose with the orientation rule's tilt about `z × t` applied.
fn tilted(look: &Lookahead, effect: &Effect) -> Pose {
    let (cos_half, sin_half) = effect.tilt_half;
    if sin_half == 0.0 {
        return look.reference;
    }
    let q = look.reference.orientation;
    let z = q * Vec3::z();
    let side = z.cross(&look.tangent);
    let n = side.norm();
    // Travel along the tool axis has no lean direction: lean about the tool's own Y instead.
    let axis = if n > 1e-6 { side / n } else { q * Vec3::y() };
    let lean = Quaternion::new(
        cos_half,
        axis.x * sin_half,
        axis.y * sin_half,
        axis.z * sin_half,
    );
    // A product of unit quaternions: unit to rounding, and recomputed every tick.
    Pose {
        position: look.reference.position,
        orientation: Quat::new_unchecked(lean * q.quaternion()),
    }
}
