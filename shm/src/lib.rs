//! knack-shm: the wire between the knack host and controller processes, over iceoryx2 shared
//! memory.
//!
//! Five publish-subscribe topics per bus `NAME` (see [`bus`]): `rules` ([`RuleSetMessage`],
//! latest kept for late joiners), `path` ([`PathChunk`]s of a tagged path, a whole path kept),
//! `telemetry` ([`Telemetry`] every tick), `heartbeat` ([`Heartbeat`] from the host) and
//! `robot` ([`RobotMessage`]: the controller's robot, kept for late joiners).
//! Every message converts to and from the core's types with full validation: a message that
//! fails is rejected (and counted by the controller), never applied.

pub mod assemble;
pub mod bus;
pub mod wire;

pub use assemble::PathAssembler;
pub use bus::{drain, refresh, send, Bus, Pub, ShmError, Sub, PATH_CAPACITY, PORT_STACK};
pub use knack_core as core;
pub use wire::{
    fault, Heartbeat, PathChunk, Resume, RobotMessage, RuleSetMessage, Telemetry, WireError,
    WireRule, WireWaypoint, CHUNK, FORMAT,
};

/// CLOCK_MONOTONIC now, nanoseconds: comparable between processes on one machine.
pub fn monotonic_ns() -> u64 {
    nix::time::clock_gettime(nix::time::ClockId::CLOCK_MONOTONIC)
        .map(|t| t.tv_sec() as u64 * 1_000_000_000 + t.tv_nsec() as u64)
        .unwrap_or(0)
}
