//! # knack-core
//!
//! The real-time half of knack: a fixed-rate controller that follows a planned, segment-tagged
//! path by pure pursuit on a lookahead pose, applies the active execution rules of the segment
//! class found at the lookahead (velocity scaling, orientation offset) and of the tool's tagged
//! proximity to the workpiece's skeleton nodes (force scaling), and drives a rigid body
//! (mass, inertia, viscous damping) with a PD wrench integrated by RK4.
//!
//! `#![no_std]`, no allocator, no `unsafe`, no panics; constant work per tick; the same bits on
//! every platform (f32, transcendental functions from `libm`, no fused multiply-add).
//!
//! Units are SI: metres, seconds, radians, kg; quaternions are w-first and rotate tool-frame
//! vectors into the world frame; the tool's +Z axis is the spray direction. Time is an integer
//! tick count; seconds are `tick / rate_hz`.
//!
//! ## Precision
//! Positions are f32, but the tick works in a frame local to the tool: the body's position is
//! kept relative to an origin on the waypoint it is at, moved when that waypoint changes, and
//! waypoints are taken relative to it. Nearby f32 coordinates subtract exactly, so a slow
//! tick's few micrometres of motion are resolved as well 100 m from the origin as at it, with
//! the same work per tick and no double precision (the Cortex-M4F has a single-precision FPU).
//! Distances along a stroke are kept relative to the progress segment, never as arc lengths
//! from its start. Only the reported pose is absolute, to the f32 resolution there (12 µm at
//! 100 m).
//!
//! ```
//! use knack_core::{ControlParams, Controller, Path, Proximity, Quat, Rule, RuleKind, RuleSet,
//!                  SegmentClass, Target, Vec3, Waypoint};
//!
//! // A 10 cm straight stroke at 2 mm spacing, tool pointing along -Z.
//! let down = Quat::from_axis_angle(&Vec3::x_axis(), core::f32::consts::PI);
//! let path: Path<64> = Path::from_waypoints((0..51).map(|i| Waypoint {
//!     position: Vec3::new(0.002 * i as f32, 0.0, 0.0),
//!     orientation: down,
//!     stroke: 0,
//!     segment: SegmentClass::Straight,
//!     proximity: Proximity::NONE, // untagged: no skeleton node near
//! }))?;
//! let rules = RuleSet::new(&[Rule::new(RuleKind::VelocityScale, Target::Straight, 1.5)])?;
//! let mut controller = Controller::at_start(ControlParams::default(), &path)?;
//! let mut out = controller.step(&path, &rules);
//! while !out.done {
//!     out = controller.step(&path, &rules); // once per tick, 1 kHz by default
//! }
//! assert!((out.pose.position - Vec3::new(0.1, 0.0, 0.0)).norm() < 0.001);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![no_std]
#![forbid(unsafe_code)]
#![warn(missing_docs)]

/// The README's examples, compiled and run as doc tests.
#[cfg(doctest)]
#[doc = include_str!("../../README.md")]
pub struct ReadmeDoctests;

#[macro_use]
mod fmt;

mod body;
mod controller;
mod digest;
mod geometry;
mod params;
mod path;
mod pursuit;
mod rules;
pub mod scenario;

pub use body::{BodyState, Wrench};
pub use controller::{time_bound, Controller, Output};
pub use digest::Fnv64;
pub use geometry::{angle_between, axis_angle, nlerp, rotation_vector, Pose, Quat, Vec3};
pub use params::{ControlParams, ParamError, RigidBody, FIELDS};
pub use path::{
    checked_pose, Path, PathError, PoseFault, Proximity, SegmentClass, Waypoint, MAX_COORDINATE_M,
    MIN_SPACING_M, UNIT_QUATERNION_TOLERANCE,
};
pub use pursuit::MAX_SEARCH;
pub use rules::{
    Effect, Rule, RuleError, RuleKind, RuleMask, RuleSet, Target, MAX_RULES, MAX_THRESHOLD_M,
};
