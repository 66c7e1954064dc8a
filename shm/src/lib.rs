//! # knack-shm
//!
//! The wire between the knack host process (rules, tagged paths) and the controller process
//! (telemetry). The iceoryx2 message types and their validating conversions to and from
//! `knack-core` types arrive with the shared-memory issue; this crate holds nothing else yet.
#![forbid(unsafe_code)]

pub use knack_core as core;
