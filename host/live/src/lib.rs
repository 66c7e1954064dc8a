//! # knack-live
//!
//! knack-core in real time and offline. The controller process (`knack-controller`, built
//! from knack-core, knack-shm, knack-formats and this crate alone: no learning, plotting or
//! thread pool) runs the core at a fixed rate on what the host publishes over shared memory
//! ([`controller`]); the host side feeds it and collects its telemetry ([`host`]). Both the
//! live loop and the offline replay of its record ([`record`]) apply what arrived between two
//! ticks through one function, [`Running::apply`]; [`simulate`] runs a path offline.

#![forbid(unsafe_code)]

pub mod controller;
pub mod host;
pub mod realtime;
pub mod record;
pub mod run_log;
pub mod running;
pub mod simulate;

pub use running::{Arrivals, Running, Took};

use knack_core::{Path, PathError, Waypoint};

/// Waypoints a host path holds: as many as one path on the wire (40 bytes each: 640 KiB).
pub const PATH_CAPACITY: usize = knack_shm::PATH_CAPACITY;

/// The path type of the host and the controller process. Keep it boxed: it is too large for
/// a thread's stack.
pub type HostPath = Path<PATH_CAPACITY>;

/// A host path of `waypoints`, each validated by the core (the first it refuses is named by
/// its index).
pub fn host_path(waypoints: &[Waypoint]) -> Result<Box<HostPath>, PathError> {
    let mut path: Box<HostPath> = Box::default();
    for w in waypoints {
        path.push(*w)?;
    }
    Ok(path)
}

/// Why a live process stopped.
#[derive(Debug, thiserror::Error)]
pub enum LiveError {
    #[error(transparent)]
    Shm(#[from] knack_shm::ShmError),
    #[error("controller parameters: {0}")]
    Params(knack_core::ParamError),
    #[error("path: {0}")]
    Path(PathError),
    #[error(transparent)]
    File(#[from] knack_formats::FileError),
    #[error("telemetry publisher: {0}")]
    Publisher(String),
    #[error("the controller runs another robot: its {field} is {theirs}, this host's is {ours} (give both the same robot file)")]
    OtherRobot {
        field: &'static str,
        ours: String,
        theirs: String,
    },
    #[error("the controller's robot message was rejected: {0}")]
    Robot(knack_shm::WireError),
    #[error("no controller answered on bus {bus} within {} s", waited.as_secs_f64())]
    NoController {
        bus: String,
        waited: std::time::Duration,
    },
}

impl From<knack_core::ParamError> for LiveError {
    fn from(e: knack_core::ParamError) -> Self {
        LiveError::Params(e)
    }
}

impl From<PathError> for LiveError {
    fn from(e: PathError) -> Self {
        LiveError::Path(e)
    }
}
