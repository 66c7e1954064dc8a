//! `knack controller`: knack-core in a fixed-rate loop, fed over shared memory.
//!
//! Once per tick, without blocking: the newest valid rule set and the latest complete path are
//! taken from their subscribers and swapped in at the tick boundary (the tick at which each took
//! effect is logged), the core steps once, and telemetry goes out. Invalid messages are counted
//! and dropped. With no heartbeat from the host for `host_timeout`, telemetry flags the host
//! lost; the controller carries on with the last valid rules.

use super::record::{Event, Record};
use super::LiveError;
use crate::realtime::{now_ns, realtime_setup, JitterReport, RateClock};
use knack_core::{ControlParams, Controller, RuleSet};
use knack_shm::{
    drain, fault, send, Bus, Heartbeat, PathAssembler, PathChunk, Pub, RuleSetMessage, ShmError,
    Sub, Telemetry, WireError, PATH_CAPACITY,
};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

/// How a controller runs.
#[derive(Clone, Debug)]
pub struct Settings {
    pub service: String,
    pub rate_hz: u32,
    /// Stop after this many loop ticks (runs until SIGINT / SIGTERM otherwise).
    pub ticks: Option<u64>,
    pub host_timeout: Duration,
    pub cpu: Option<usize>,
    pub priority: u8,
    pub params: ControlParams,
}

/// What a controller run did, printed as JSON on exit.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct Report {
    pub service: String,
    pub rate_hz: u32,
    pub realtime: Vec<String>,
    pub cleaned_dead_nodes: usize,
    pub loop_ticks: u64,
    pub core_ticks: u64,
    pub jitter: JitterReport,
    pub rejected: u32,
    pub last_rejection: Option<String>,
    /// (core tick, sequence) for each rule set applied, and (core tick, path id) for each path.
    pub rules_applied: Vec<(u64, u64)>,
    pub paths_applied: Vec<(u64, u64)>,
    /// Publication to application of each rule set, µs (CLOCK_MONOTONIC across processes).
    pub update_latency_us: Vec<f64>,
    pub host_lost_at_loop_tick: Option<u64>,
    /// FNV-1a digest of every core output, as `knack replay` recomputes it.
    pub digest: String,
}

/// What the loop holds between ticks: the latest valid inputs and its logs.
struct State {
    rules: RuleSet,
    rule_sequence: u64,
    paths: PathAssembler<PATH_CAPACITY>,
    path_id: u64,
    controller: Option<Controller>,
    rejected: u32,
    last_rejection: Option<WireError>,
    rules_applied: Vec<(u64, u64)>,
    paths_applied: Vec<(u64, u64)>,
    latency_us: Vec<f64>,
}

/// The ports the loop uses.
struct Ports {
    rules: Sub<RuleSetMessage>,
    path: Sub<PathChunk>,
    heartbeat: Sub<Heartbeat>,
    telemetry: Pub<Telemetry>,
}

/// Logs keep this many entries (allocated up front: the loop never reallocates).
const LOG: usize = 1024;

impl State {
    fn new() -> Self {
        Self {
            rules: RuleSet::empty(),
            rule_sequence: 0,
            paths: PathAssembler::default(),
            path_id: 0,
            controller: None,
            rejected: 0,
            last_rejection: None,
            rules_applied: Vec::with_capacity(LOG),
            paths_applied: Vec::with_capacity(LOG),
            latency_us: Vec::with_capacity(LOG),
        }
    }

    fn reject(&mut self, e: WireError) {
        self.rejected = self.rejected.saturating_add(1);
        self.last_rejection = Some(e);
    }

    fn core_tick(&self) -> u64 {
        self.controller.as_ref().map_or(0, Controller::tick)
    }

    /// The newest valid rule set waiting, if any, in force from this tick.
    fn take_rules(
        &mut self,
        port: &Sub<RuleSetMessage>,
        record: &mut Record,
    ) -> Result<(), ShmError> {
        let mut newest = None;
        drain(port, |m| match m.rule_set() {
            Ok(set) => newest = Some((m.sequence, set, m.sent_ns)),
            Err(e) => self.reject(e),
        })?;
        if let Some((sequence, set, sent_ns)) = newest {
            let tick = self.core_tick();
            record.event(Event::Rules {
                tick,
                sequence,
                rules: set.clone(),
            });
            self.rules = set;
            self.rule_sequence = sequence;
            keep(&mut self.rules_applied, (tick, sequence));
            keep(
                &mut self.latency_us,
                now_ns().saturating_sub(sent_ns) as f64 / 1000.0,
            );
        }
        Ok(())
    }

    /// The chunks waiting; a path they complete is in force from this tick.
    fn take_path(
        &mut self,
        port: &Sub<PathChunk>,
        params: ControlParams,
        record: &mut Record,
    ) -> Result<(), LiveError> {
        let mut completed = None;
        drain(port, |c| match self.paths.push(&c) {
            Ok(done) => {
                record.chunk(&c);
                completed = done.or(completed);
            }
            Err(e) => self.reject(e),
        })?;
        if let Some(id) = completed {
            if self.controller.is_none() {
                self.controller = Some(Controller::at_start(params, self.paths.path())?);
            }
            let tick = self.core_tick();
            self.path_id = id;
            keep(&mut self.paths_applied, (tick, id));
            record.event(Event::Path { tick, id });
        }
        Ok(())
    }
}

/// Heartbeat bookkeeping: lost when none came for the timeout (or none ever).
struct HostWatch {
    timeout_ticks: u64,
    last: Option<u64>,
    lost_at: Option<u64>,
}

impl HostWatch {
    fn update(&mut self, port: &Sub<Heartbeat>, loop_tick: u64) -> Result<bool, ShmError> {
        drain(port, |_| self.last = Some(loop_tick))?;
        let lost = self
            .last
            .is_none_or(|l| loop_tick.saturating_sub(l) > self.timeout_ticks);
        self.lost_at = match (lost, self.last) {
            (true, Some(_)) => self.lost_at.or(Some(loop_tick)),
            _ => None,
        };
        Ok(lost)
    }
}

/// Runs until `stop` is set or the tick budget is spent.
pub fn run(
    settings: &Settings,
    stop: &Arc<AtomicBool>,
    record: &mut Record,
) -> Result<Report, LiveError> {
    let bus = Bus::open(&settings.service)?;
    let ports = Ports {
        rules: bus.rules_subscriber()?,
        path: bus.path_subscriber()?,
        heartbeat: bus.heartbeat_subscriber()?,
        telemetry: bus.telemetry_publisher()?,
    };
    let realtime = realtime_setup(settings.cpu, settings.priority);
    for line in &realtime {
        eprintln!("controller: {line}");
    }
    eprintln!(
        "controller: bus {} at {} Hz ({} dead nodes cleaned)",
        settings.service,
        settings.rate_hz,
        bus.cleaned()
    );
    let mut state = State::new();
    let mut host = HostWatch {
        timeout_ticks: (settings.host_timeout.as_secs_f64() * f64::from(settings.rate_hz)) as u64,
        last: None,
        lost_at: None,
    };
    let mut digest = knack_core::Fnv64::new();
    let mut clock = RateClock::new(settings.rate_hz);
    let mut loop_tick = 0u64;
    while !stop.load(Ordering::Relaxed) && settings.ticks.is_none_or(|n| loop_tick < n) {
        clock.wait();
        state.take_rules(&ports.rules, record)?;
        state.take_path(&ports.path, settings.params, record)?;
        let lost = host.update(&ports.heartbeat, loop_tick)?;
        let path = state.paths.path();
        let output = state
            .controller
            .as_mut()
            .map(|c| c.step(path, &state.rules));
        if let Some(o) = &output {
            digest.write_output(o);
        }
        let mut t = Telemetry::new(loop_tick, output.as_ref());
        t.rule_sequence = state.rule_sequence;
        t.path_id = state.path_id;
        t.rejected = state.rejected;
        t.faults = fault_bits(lost, state.controller.is_none(), state.rejected, &clock);
        send(&ports.telemetry, t)?;
        loop_tick += 1;
    }
    record.finish(state.core_tick(), digest.finish());
    Ok(Report {
        service: settings.service.clone(),
        rate_hz: settings.rate_hz,
        realtime,
        cleaned_dead_nodes: bus.cleaned(),
        loop_ticks: loop_tick,
        core_ticks: state.core_tick(),
        jitter: clock.jitter.report(),
        rejected: state.rejected,
        last_rejection: state.last_rejection.map(|e| e.to_string()),
        rules_applied: state.rules_applied,
        paths_applied: state.paths_applied,
        update_latency_us: state.latency_us,
        host_lost_at_loop_tick: host.lost_at,
        digest: format!("{:#018x}", digest.finish()),
    })
}

/// Appends while there is room: the loop never reallocates (a report lists the first [`LOG`]).
fn keep<T>(log: &mut Vec<T>, item: T) {
    if log.len() < log.capacity() {
        log.push(item);
    }
}

fn fault_bits(lost: bool, no_path: bool, rejected: u32, clock: &RateClock) -> u32 {
    let mut f = 0;
    if lost {
        f |= fault::HOST_LOST;
    }
    if no_path {
        f |= fault::NO_PATH;
    }
    if rejected > 0 {
        f |= fault::REJECTED;
    }
    if clock.overran() {
        f |= fault::OVERRUN;
    }
    f
}
