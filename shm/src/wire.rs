//! The messages on the wire: `#[repr(C)]`, self-contained, every field an integer or a float so
//! that any bit pattern a hostile or broken sender leaves in shared memory is a value we can
//! check rather than undefined behaviour. Each carries [`FORMAT`]; each type has an explicit
//! iceoryx2 type name with the format in it, so a service created by another format refuses to
//! open instead of misreading bytes.

use iceoryx2::prelude::ZeroCopySend;
use knack_core::{
    checked_pose, ControlParams, Output, Pose, Proximity, Quat, Rule, RuleKind, RuleSet,
    SegmentClass, Target, Vec3, Waypoint, MAX_RULES,
};

/// Wire format version carried by every message.
pub const FORMAT: u32 = 5;
/// Waypoints per path chunk.
pub const CHUNK: usize = 256;

/// One rule. `kind`: 0 velocity scale, 1 orientation offset, 2 proximity scale; `target`:
/// 0 straight, 1 corner, 2 none (inactive), 3 edge, 4 crossing; `threshold`: a proximity
/// rule's reach, metres (0 for the other kinds).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, ZeroCopySend)]
#[type_name("knack::WireRule/5")]
pub struct WireRule {
    pub kind: u32,
    pub target: u32,
    pub value: f32,
    pub threshold: f32,
}

/// A complete rule set with its sequence number (which the controller logs when it applies it).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, ZeroCopySend)]
#[type_name("knack::RuleSetMessage/5")]
pub struct RuleSetMessage {
    pub format: u32,
    /// Rules used out of `rules`.
    pub count: u32,
    pub sequence: u64,
    /// CLOCK_MONOTONIC at publication, ns (for latency measurement only).
    pub sent_ns: u64,
    pub rules: [WireRule; MAX_RULES],
}

/// One waypoint. `orientation` is (w, x, y, z); `segment`: 0 straight, 1 corner; `edge` and
/// `crossing`: the tagged distances to the nearest skeleton node of each type, metres
/// (infinite: none).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, ZeroCopySend)]
#[type_name("knack::WireWaypoint/5")]
pub struct WireWaypoint {
    pub position: [f32; 3],
    pub orientation: [f32; 4],
    pub stroke: u32,
    pub segment: u32,
    pub edge: f32,
    pub crossing: f32,
}

/// Chunk `index` of `chunks` of tagged path `path_id` (`total` waypoints in all).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, ZeroCopySend)]
#[type_name("knack::PathChunk/5")]
pub struct PathChunk {
    pub format: u32,
    pub index: u32,
    pub chunks: u32,
    /// Waypoints used out of `waypoints`.
    pub count: u32,
    pub path_id: u64,
    pub total: u32,
    pub reserved: u32,
    pub waypoints: [WireWaypoint; CHUNK],
}

/// Fault flags in [`Telemetry::faults`].
pub mod fault {
    /// No heartbeat from the host within the timeout; the last valid rules stay in force.
    pub const HOST_LOST: u32 = 1;
    /// No complete path has arrived yet; the controller idles.
    pub const NO_PATH: u32 = 2;
    /// At least one message was rejected (see [`super::Telemetry::rejected`]).
    pub const REJECTED: u32 = 4;
    /// This tick woke after the next deadline had already passed.
    pub const OVERRUN: u32 = 8;
    /// The tool has made no progress along the path for the robot's `stall_timeout`.
    pub const STALLED: u32 = 16;
}

/// What the controller did this tick; published every tick.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, ZeroCopySend)]
#[type_name("knack::Telemetry/5")]
pub struct Telemetry {
    pub format: u32,
    /// [`fault`] bits.
    pub faults: u32,
    /// The controller's rate: `tick / rate_hz` is the time of the sample, seconds.
    pub rate_hz: u32,
    /// The waypoint the tool is at or heading for (the start of its progress segment, or a
    /// transit's destination).
    pub waypoint: u32,
    /// Ticks of the loop since the controller started.
    pub loop_tick: u64,
    /// Ticks of the core controller since it was made (when the first path arrived).
    pub tick: u64,
    /// Sequence of the rule set in force (0: none yet).
    pub rule_sequence: u64,
    /// Id of the path being run (0: none yet).
    pub path_id: u64,
    /// Fingerprint of the controller's robot (`ControlParams::fingerprint`).
    pub robot: u64,
    /// The controller run: drawn when the controller process starts, never 0. A restarted
    /// controller has another, so that no reader mixes two runs.
    pub run: u64,
    pub position: [f32; 3],
    /// (w, x, y, z).
    pub orientation: [f32; 4],
    pub velocity: [f32; 3],
    pub speed: f32,
    pub stroke: u32,
    /// 0 straight, 1 corner, 2 none (transit, done or idle): see [`Telemetry::segment_class`].
    pub segment: u32,
    pub rules_acted: u32,
    pub done: u32,
    /// Messages rejected since start.
    pub rejected: u32,
    /// Angle between the tool axis and the untilted reference's, rad.
    pub tilt: f32,
    /// The node distances the proximity rules read this tick, metres (infinite: none, and
    /// in transit, when done and while idle).
    pub edge_distance: f32,
    pub crossing_distance: f32,
    pub reserved: u32,
}

/// The controller's robot, published when it starts and kept for late subscribers: the host
/// checks it against its own before it sends anything.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, ZeroCopySend)]
#[type_name("knack::RobotMessage/5")]
pub struct RobotMessage {
    pub format: u32,
    pub rate_hz: u32,
    /// `ControlParams::fingerprint` of the robot.
    pub fingerprint: u64,
    /// `ControlParams::fields`, in order.
    pub params: [f32; knack_core::FIELDS],
    pub reserved: u32,
}

/// Liveness of the host, published periodically, with where the tool was last seen on the
/// host's path: a restarted controller resumes from there instead of starting the path over.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, ZeroCopySend)]
#[type_name("knack::Heartbeat/5")]
pub struct Heartbeat {
    pub format: u32,
    /// The waypoint a resumed run goes on from ([`Telemetry::next_waypoint`]).
    pub next: u32,
    pub sequence: u64,
    /// The path the tool was last seen on (0: not seen yet, or done: nothing to resume).
    pub path_id: u64,
    /// The tool's last pose: position, metres, and orientation (w, x, y, z).
    pub position: [f32; 3],
    pub orientation: [f32; 4],
    pub reserved: u32,
}

/// Where a restarted controller's robot is, and where along the path it goes on from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Resume {
    pub path_id: u64,
    pub at: Pose,
    /// The waypoint to go on from.
    pub next: u32,
}

impl Heartbeat {
    /// A heartbeat that says the tool was last seen at `last` (none: nothing to resume).
    pub fn new(sequence: u64, last: Option<&Telemetry>) -> Self {
        let mut h = Self {
            format: FORMAT,
            sequence,
            ..Self::default()
        };
        if let Some(t) = last.filter(|t| t.path_id != 0 && t.done == 0 && t.tick > 0) {
            h.path_id = t.path_id;
            h.next = t.next_waypoint();
            h.position = t.position;
            h.orientation = t.orientation;
        }
        h
    }

    /// Where to resume, if anywhere; a pose that no path could take is refused.
    pub fn resume(&self) -> Result<Option<Resume>, WireError> {
        check_format(self.format)?;
        if self.path_id == 0 {
            return Ok(None);
        }
        let [x, y, z] = self.position;
        let [w, i, j, k] = self.orientation;
        let position = Vec3::new(x, y, z);
        let orientation = Quat::new_unchecked(nalgebra::Quaternion::new(w, i, j, k));
        let orientation = checked_pose(&position, &orientation).map_err(WireError::Resume)?;
        Ok(Some(Resume {
            path_id: self.path_id,
            at: Pose {
                position,
                orientation,
            },
            next: self.next,
        }))
    }
}

/// Why a message was rejected.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum WireError {
    #[error("format {got}, this build speaks {FORMAT}")]
    Format { got: u32 },
    #[error("{what} count {count} exceeds {max}")]
    Count {
        what: &'static str,
        count: u32,
        max: usize,
    },
    #[error("rule {index}: unknown kind code {code}")]
    Kind { index: usize, code: u32 },
    #[error("rule {index}: unknown target code {code}")]
    Target { index: usize, code: u32 },
    #[error("{0}")]
    Rule(knack_core::RuleError),
    #[error("robot: fingerprint {got:#018x} does not match its parameters' {computed:#018x}")]
    Fingerprint { got: u64, computed: u64 },
    #[error("robot: {0}")]
    Robot(knack_core::ParamError),
    #[error("waypoint {index}: unknown segment code {code}")]
    Segment { index: usize, code: u32 },
    #[error("waypoint {index}: stroke {stroke} exceeds 65535")]
    Stroke { index: usize, stroke: u32 },
    #[error("{0}")]
    Path(knack_core::PathError),
    #[error("path {path_id}: chunk {index} of {chunks} is out of order or inconsistent")]
    Chunk {
        path_id: u64,
        index: u32,
        chunks: u32,
    },
    #[error("heartbeat: the tool's last pose is unusable: {0}")]
    Resume(knack_core::PoseFault),
    #[error("path {path_id}: {got} waypoints, header says {total}")]
    Total {
        path_id: u64,
        got: usize,
        total: u32,
    },
}

fn check_format(format: u32) -> Result<(), WireError> {
    if format == FORMAT {
        Ok(())
    } else {
        Err(WireError::Format { got: format })
    }
}

const KINDS: [RuleKind; 3] = [
    RuleKind::VelocityScale,
    RuleKind::OrientationOffset,
    RuleKind::ProximityScale,
];
const TARGETS: [Target; 5] = [
    Target::Straight,
    Target::Corner,
    Target::None,
    Target::Edge,
    Target::Crossing,
];

fn kind_code(kind: RuleKind) -> u32 {
    KINDS.iter().position(|&k| k == kind).unwrap_or(0) as u32
}

fn target_code(target: Target) -> u32 {
    TARGETS.iter().position(|&t| t == target).unwrap_or(2) as u32
}

fn segment_code(segment: Option<SegmentClass>) -> u32 {
    match segment {
        Some(SegmentClass::Straight) => 0,
        Some(SegmentClass::Corner) => 1,
        None => 2,
    }
}

fn segment_of(code: u32) -> Option<SegmentClass> {
    match code {
        0 => Some(SegmentClass::Straight),
        1 => Some(SegmentClass::Corner),
        _ => None,
    }
}

impl RuleSetMessage {
    /// The message for `rules` (at most [`MAX_RULES`], which a `RuleSet` guarantees).
    pub fn new(sequence: u64, rules: &RuleSet, sent_ns: u64) -> Self {
        let mut m = Self {
            format: FORMAT,
            count: rules.rules().len() as u32,
            sequence,
            sent_ns,
            ..Self::default()
        };
        for (slot, r) in m.rules.iter_mut().zip(rules.rules()) {
            *slot = WireRule {
                kind: kind_code(r.kind),
                target: target_code(r.target),
                value: r.value,
                threshold: r.threshold,
            };
        }
        m
    }

    /// The rule set, validated as a whole: format, count, codes, finite in-range values.
    pub fn rule_set(&self) -> Result<RuleSet, WireError> {
        check_format(self.format)?;
        let count = self.count as usize;
        let wire = self.rules.get(..count).ok_or(WireError::Count {
            what: "rule",
            count: self.count,
            max: MAX_RULES,
        })?;
        let mut rules = heapless::Vec::<Rule, MAX_RULES>::new();
        for (index, w) in wire.iter().enumerate() {
            let kind = *KINDS.get(w.kind as usize).ok_or(WireError::Kind {
                index,
                code: w.kind,
            })?;
            let target = *TARGETS.get(w.target as usize).ok_or(WireError::Target {
                index,
                code: w.target,
            })?;
            // Cannot overflow: `wire` has at most MAX_RULES entries.
            let _ = rules.push(Rule {
                kind,
                target,
                value: w.value,
                threshold: w.threshold,
            });
        }
        RuleSet::new(&rules).map_err(WireError::Rule)
    }
}

impl WireWaypoint {
    pub fn new(w: &Waypoint) -> Self {
        let q = w.orientation.quaternion();
        Self {
            position: [w.position.x, w.position.y, w.position.z],
            orientation: [q.w, q.i, q.j, q.k],
            stroke: u32::from(w.stroke),
            segment: segment_code(Some(w.segment)),
            edge: w.proximity.edge,
            crossing: w.proximity.crossing,
        }
    }

    /// The waypoint, with its codes checked (the path checks the numbers as it takes it).
    pub fn waypoint(&self, index: usize) -> Result<Waypoint, WireError> {
        let segment = segment_of(self.segment).ok_or(WireError::Segment {
            index,
            code: self.segment,
        })?;
        let stroke = u16::try_from(self.stroke).map_err(|_| WireError::Stroke {
            index,
            stroke: self.stroke,
        })?;
        let [w, x, y, z] = self.orientation;
        Ok(Waypoint {
            position: knack_core::Vec3::new(self.position[0], self.position[1], self.position[2]),
            // Not renormalised here: the path refuses a quaternion whose norm is off 1.
            orientation: knack_core::Quat::new_unchecked(nalgebra::Quaternion::new(w, x, y, z)),
            stroke,
            segment,
            // Checked by the path too: a negative or NaN distance is refused there.
            proximity: Proximity {
                edge: self.edge,
                crossing: self.crossing,
            },
        })
    }
}

impl PathChunk {
    /// The chunks of `waypoints` as path `path_id`.
    pub fn split(path_id: u64, waypoints: &[Waypoint]) -> Vec<PathChunk> {
        let chunks = waypoints.len().div_ceil(CHUNK).max(1);
        (0..chunks)
            .map(|index| {
                let part = waypoints
                    .get(index * CHUNK..((index + 1) * CHUNK).min(waypoints.len()))
                    .unwrap_or(&[]);
                let mut c = PathChunk {
                    format: FORMAT,
                    index: index as u32,
                    chunks: chunks as u32,
                    count: part.len() as u32,
                    path_id,
                    total: waypoints.len() as u32,
                    reserved: 0,
                    waypoints: [WireWaypoint::default(); CHUNK],
                };
                for (slot, w) in c.waypoints.iter_mut().zip(part) {
                    *slot = WireWaypoint::new(w);
                }
                c
            })
            .collect()
    }
}

impl RobotMessage {
    pub fn new(robot: &ControlParams) -> Self {
        Self {
            format: FORMAT,
            rate_hz: robot.rate_hz,
            fingerprint: robot.fingerprint(),
            params: robot.fields().map(|(_, v)| v),
            reserved: 0,
        }
    }

    /// The robot, checked: format, fingerprint against the parameters, and the core's own
    /// validation.
    pub fn robot(&self) -> Result<ControlParams, WireError> {
        check_format(self.format)?;
        let robot = ControlParams::with_fields(self.rate_hz, self.params);
        let computed = robot.fingerprint();
        if computed != self.fingerprint {
            return Err(WireError::Fingerprint {
                got: self.fingerprint,
                computed,
            });
        }
        robot.validate().map_err(WireError::Robot)?;
        Ok(robot)
    }
}

impl Telemetry {
    /// The waypoint a run resumed from this sample goes on from: the end of the segment the
    /// tool was on, or the destination of the transit it was in.
    pub fn next_waypoint(&self) -> u32 {
        if self.segment == 2 {
            self.waypoint
        } else {
            self.waypoint.saturating_add(1)
        }
    }

    /// Telemetry for one tick of the core (`output`) or of an idle loop (`None`) of a controller
    /// at `rate_hz` running the robot with fingerprint `robot`, in controller run `run`.
    pub fn new(
        loop_tick: u64,
        rate_hz: u32,
        robot: u64,
        run: u64,
        output: Option<&Output>,
    ) -> Self {
        let mut t = Self {
            format: FORMAT,
            rate_hz,
            robot,
            run,
            loop_tick,
            segment: 2,
            edge_distance: f32::INFINITY,
            crossing_distance: f32::INFINITY,
            ..Self::default()
        };
        if let Some(o) = output {
            let q = o.pose.orientation.quaternion();
            t.tick = o.tick;
            t.position = [o.pose.position.x, o.pose.position.y, o.pose.position.z];
            t.orientation = [q.w, q.i, q.j, q.k];
            t.velocity = [o.velocity.x, o.velocity.y, o.velocity.z];
            t.speed = o.speed;
            t.stroke = u32::from(o.stroke);
            t.segment = segment_code(o.segment);
            t.rules_acted = u32::from(o.rules_acted.bits());
            t.done = u32::from(o.done);
            t.waypoint = o.waypoint;
            t.tilt = knack_core::angle_between(&o.pose.tool_axis(), &o.reference.tool_axis());
            t.edge_distance = o.proximity.edge;
            t.crossing_distance = o.proximity.crossing;
        }
        t
    }
}

impl Telemetry {
    /// The segment class at the lookahead (`None` in transit, when done, and while idle).
    pub fn segment_class(&self) -> Option<SegmentClass> {
        segment_of(self.segment)
    }
}
