//! The live system: the controller process and the host process, joined by knack-shm.

pub mod controller;
pub mod demo;
pub mod host;
pub mod record;
