//! # knack-geometry
//!
//! Where the tool goes and what the part is: seeded workpiece families with their meshes and
//! planned paths ([`workpiece`]), point clouds sampled from a mesh with the PointNet++ sampling
//! and grouping indices ([`cloud`]), and the SVD sliding-window segmentation that tags every
//! waypoint straight or corner ([`segment`]).

#![forbid(unsafe_code)]

pub mod cloud;
pub mod segment;
pub mod workpiece;

pub use cloud::{Cloud, CloudSpec};
pub use segment::Segmenter;
pub use workpiece::{workpiece, Family, Workpiece};
