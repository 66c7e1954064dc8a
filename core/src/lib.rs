//! # knack-core
//!
//! The real-time half of knack: a fixed-rate controller that follows a planned, segment-tagged
//! path by pure pursuit on a lookahead pose, applies the active execution rules of the segment
//! class found at the lookahead (velocity scaling, orientation offset), and drives a rigid body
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
//! Positions are f32. At 2 m from the origin one ulp is 2⁻²² m ≈ 0.24 µm, so a 2 m workpiece is
//! resolved to better than a micrometre; at the nominal 0.04 m/s and 1 kHz a tick moves the tool
//! 40 µm, i.e. about 170 ulps, so rounding perturbs a single step's displacement by ≤ 0.3 % and
//! does not accumulate (the position loop is closed on absolute targets). Arc length restarts at
//! every stroke, so it keeps the same resolution along a stroke.
//!
//! ```
//! use knack_core::{ControlParams, Controller, Path, Quat, Rule, RuleKind, RuleSet, SegmentClass,
//!                  Target, Vec3, Waypoint};
//!
//! // A 10 cm straight stroke at 2 mm spacing, tool pointing along -Z.
//! let down = Quat::from_axis_angle(&Vec3::x_axis(), core::f32::consts::PI);
//! let path: Path<64> = Path::from_waypoints((0..51).map(|i| Waypoint {
//!     position: Vec3::new(0.002 * i as f32, 0.0, 0.0),
//!     orientation: down,
//!     stroke: 0,
//!     segment: SegmentClass::Straight,
//! }))?;
//! let rules = RuleSet::new(&[Rule { kind: RuleKind::VelocityScale, target: Target::Straight, value: 1.5 }])?;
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
pub use params::{ControlParams, ParamError, RigidBody};
pub use path::{Path, PathError, SegmentClass, Waypoint, UNIT_QUATERNION_TOLERANCE};
pub use pursuit::MAX_SEARCH;
pub use rules::{Effect, Rule, RuleError, RuleKind, RuleMask, RuleSet, Target, MAX_RULES};
