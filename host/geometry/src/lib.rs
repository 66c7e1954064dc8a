//! # knack-geometry
//!
//! Where the tool goes and what the part is: seeded workpiece families with their meshes and
//! planned paths ([`workpiece`]), point clouds sampled from a mesh with the PointNet++ sampling
//! and grouping indices ([`cloud`]), the segmentation that tags every waypoint straight or
//! corner by the path's turn over a window ([`segment`]), and its agreement with the
//! generator's ground truth ([`agreement`]), and the skeleton of a frame-like part, from its
//! plan or its mesh alone ([`skeleton`]).

#![forbid(unsafe_code)]

pub mod agreement;
pub mod cloud;
pub mod prepare;
pub mod segment;
pub mod skeleton;
pub mod workpiece;

pub use cloud::{Cloud, CloudSpec};
pub use prepare::{Notice, Preparation, PrepareError, Prepared, Units};
pub use segment::Segmenter;
pub use workpiece::{workpiece, Family, Workpiece};
