//! The live system: the controller process and the host process, joined by knack-shm.

pub mod controller;
pub mod host;
pub mod record;

/// Why a live process stopped.
#[derive(Debug, thiserror::Error)]
pub enum LiveError {
    #[error(transparent)]
    Shm(#[from] knack_shm::ShmError),
    #[error("controller parameters: {0}")]
    Params(#[from] knack_core::ParamError),
    #[error(transparent)]
    Io(#[from] crate::io::IoError),
}
