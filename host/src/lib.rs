//! # knack-host
//!
//! The host side of knack: file formats, simulation runs through knack-core, and (as they land)
//! workpieces, segmentation, datasets, inference and transfer.
#![forbid(unsafe_code)]

pub mod cloud;
pub mod dataset;
pub mod features;
pub mod infer;
pub mod io;
pub mod live;
pub mod mesh;
pub mod metrics;
pub mod plot;
pub mod realtime;
pub mod segment;
pub mod simulate;
pub mod transfer;
pub mod workpiece;

use knack_core::Path;

/// Waypoints a host path holds (40 bytes each: 640 KiB).
pub const PATH_CAPACITY: usize = knack_shm::PATH_CAPACITY;

/// The path type the host works with. Keep it boxed: it is too large for a thread's stack.
pub type HostPath = Path<PATH_CAPACITY>;
