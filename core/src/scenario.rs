//! The built-in scenario shared by the firmware example and `knack scenario`: an L path of 301
//! waypoints (two 0.3 m arms at 2 mm spacing, tool pointing down, corner-tagged within 20 mm of
//! the bend, tagged with its distances to a plan skeleton of three edge nodes and one
//! crossing), a velocity rule on straights, a tilt on corners, and a proximity rule for each
//! node type, run for [`TICKS`] ticks at 1 kHz. Both sides fold every output sample into one
//! FNV-1a digest; equal digests mean equal bits on every tick.

use crate::digest::Fnv64;
use crate::geometry::{Quat, Vec3};
use crate::params::ControlParams;
use crate::path::{Path, PathError, Proximity, SegmentClass, Waypoint};
use crate::rules::{Rule, RuleError, RuleKind, RuleSet, Target};
use crate::{Controller, Output, ParamError};
use core::fmt::{self, Write};

/// Waypoints in the scenario's path.
pub const WAYPOINTS: usize = 301;
/// Ticks the scenario runs.
pub const TICKS: u64 = 15_000;
/// Waypoint spacing, metres.
const SPACING: f32 = 0.002;
/// Waypoints per arm, the corner waypoint included in both.
const ARM: usize = 151;
/// Waypoints either side of the bend that are tagged corner (20 mm).
const CORNER_HALF_WIDTH: usize = 10;

/// Why the scenario could not run (never, for the built-in data; kept typed all the same).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ScenarioError {
    /// The path was refused.
    Path(PathError),
    /// The rules were refused.
    Rules(RuleError),
    /// The parameters were refused.
    Params(ParamError),
}

/// The plan's edge nodes: the path's two ends and its bend.
const EDGES: [[f32; 2]; 3] = [[0.0, 0.0], [0.3, 0.0], [0.3, 0.3]];
/// The plan's crossing: a bar meeting the second arm half-way.
const CROSSING: [f32; 2] = [0.3, 0.15];

/// Plan distance from `p` to the node at `n`, metres.
fn plan_distance(p: &Vec3, n: [f32; 2]) -> f32 {
    libm::hypotf(p.x - n[0], p.y - n[1])
}

/// The scenario's path: +X for 0.3 m, then +Y for 0.3 m, at z = 0, tool +Z pointing down.
pub fn path() -> Result<Path<WAYPOINTS>, ScenarioError> {
    let down = Quat::from_axis_angle(&Vec3::x_axis(), core::f32::consts::PI);
    let bend = (ARM - 1) as f32 * SPACING;
    let waypoint = |i: usize| {
        let position = if i < ARM {
            Vec3::new(i as f32 * SPACING, 0.0, 0.0)
        } else {
            Vec3::new(bend, (i + 1 - ARM) as f32 * SPACING, 0.0)
        };
        let segment = if i.abs_diff(ARM - 1) <= CORNER_HALF_WIDTH {
            SegmentClass::Corner
        } else {
            SegmentClass::Straight
        };
        Waypoint {
            position,
            orientation: down,
            stroke: 0,
            segment,
            proximity: Proximity {
                edge: EDGES
                    .iter()
                    .map(|&n| plan_distance(&position, n))
                    .fold(f32::INFINITY, f32::min),
                crossing: plan_distance(&position, CROSSING),
            },
        }
    };
    Path::from_waypoints((0..WAYPOINTS).map(waypoint)).map_err(ScenarioError::Path)
}

/// Velocity ×1.8 on straights, a 0.25 rad push angle on corners, force ×0.5 within 30 mm of
/// an edge node (it wins at the bend, where no velocity rule acts, and loses to the straights'
/// ×1.8 at the ends) and ×2.5 within 20 mm of the crossing (where it beats the ×1.8).
pub fn rules() -> Result<RuleSet, ScenarioError> {
    RuleSet::new(&[
        Rule {
            kind: RuleKind::VelocityScale,
            target: Target::Straight,
            value: 1.8,
            threshold: 0.0,
        },
        Rule {
            kind: RuleKind::OrientationOffset,
            target: Target::Corner,
            value: 0.25,
            threshold: 0.0,
        },
        Rule::proximity(Target::Edge, 0.5, 0.03),
        Rule::proximity(Target::Crossing, 2.5, 0.02),
    ])
    .map_err(ScenarioError::Rules)
}

/// Runs the scenario, handing every output sample to `each`; returns the digest of all of them.
pub fn run(mut each: impl FnMut(&Output)) -> Result<u64, ScenarioError> {
    let path = path()?;
    let rules = rules()?;
    let mut controller =
        Controller::at_start(ControlParams::default(), &path).map_err(ScenarioError::Params)?;
    let mut digest = Fnv64::new();
    for _ in 0..TICKS {
        let out = controller.step(&path, &rules);
        digest.write_output(&out);
        each(&out);
    }
    Ok(digest.finish())
}

/// Ticks whose samples the report prints.
pub const SAMPLE_TICKS: [u64; 4] = [1, 1000, 7500, TICKS];

/// The lines both sides print: the digest, then a few samples with their bits.
#[derive(Clone, Debug, Default)]
pub struct Report {
    samples: [Option<Output>; SAMPLE_TICKS.len()],
}

impl Report {
    /// An empty report.
    pub fn new() -> Self {
        Self::default()
    }

    /// Keeps `o` if it is one of the sampled ticks.
    pub fn observe(&mut self, o: &Output) {
        if let Some(i) = SAMPLE_TICKS.iter().position(|&t| t == o.tick) {
            if let Some(slot) = self.samples.get_mut(i) {
                *slot = Some(*o);
            }
        }
    }

    /// Writes `digest: 0x<16 hex digits>` and one line per sample.
    pub fn write(&self, digest: u64, w: &mut impl Write) -> fmt::Result {
        writeln!(w, "digest: 0x{digest:016x}")?;
        for o in self.samples.iter().flatten() {
            let p = &o.pose.position;
            let segment = o.segment.map_or("none", |s| s.name());
            writeln!(
                w,
                "sample tick={} x={} y={} z={} speed={} segment={} rules=0b{:04b} bits={:08x}{:08x}{:08x}{:08x}",
                o.tick,
                p.x,
                p.y,
                p.z,
                o.speed,
                segment,
                o.rules_acted.bits(),
                p.x.to_bits(),
                p.y.to_bits(),
                p.z.to_bits(),
                o.speed.to_bits()
            )?;
        }
        Ok(())
    }
}
