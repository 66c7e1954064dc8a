//! `knack controller`: knack-core in a fixed-rate loop, fed over shared memory.
//!
//! Once per tick, without blocking: the newest valid rule set and the latest complete path are
//! taken from their subscribers and swapped in at the tick boundary (the tick at which each took
//! effect is logged), the core steps once, and telemetry goes out. Invalid messages are counted
//! and dropped. With no heartbeat from the host for `host_timeout`, telemetry flags the host
//! lost; the controller carries on with the last valid rules.

use super::record::{Event, Record};
use crate::realtime::{now_ns, realtime_setup, JitterReport, RateClock};
use knack_core::{ControlParams, Controller, RuleSet};
use knack_shm::{drain, fault, send, Bus, PathAssembler, Telemetry, WireError, PATH_CAPACITY};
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

/// The latest state taken from the wire.
struct Inputs {
    rules: RuleSet,
    rule_sequence: u64,
    paths: PathAssembler<PATH_CAPACITY>,
    path_id: u64,
    rejected: u32,
    last_rejection: Option<WireError>,
}

impl Inputs {
    fn reject(&mut self, e: WireError) {
        self.rejected = self.rejected.saturating_add(1);
        self.last_rejection = Some(e);
    }
}

/// Runs until `stop` is set or the tick budget is spent.
pub fn run(
    settings: &Settings,
    stop: &Arc<AtomicBool>,
    record: &mut Record,
) -> Result<Report, super::LiveError> {
    let bus = Bus::open(&settings.service)?;
    let rules_in = bus.rules_subscriber()?;
    let path_in = bus.path_subscriber()?;
    let heartbeat_in = bus.heartbeat_subscriber()?;
    let telemetry_out = bus.telemetry_publisher()?;
    let realtime = realtime_setup(settings.cpu, settings.priority);
    for line in &realtime {
        eprintln!("controller: {line}");
    }
    let mut inputs = Inputs {
        rules: RuleSet::empty(),
        rule_sequence: 0,
        paths: PathAssembler::default(),
        path_id: 0,
        rejected: 0,
        last_rejection: None,
    };
    let mut controller: Option<Controller> = None;
    let mut digest = knack_core::Fnv64::new();
    let (mut rules_applied, mut paths_applied) =
        (Vec::with_capacity(1024), Vec::with_capacity(1024));
    let mut latency = Vec::with_capacity(1024);
    let timeout_ticks = (settings.host_timeout.as_secs_f64() * f64::from(settings.rate_hz)) as u64;
    let (mut last_heartbeat, mut heard, mut host_lost_at) = (0u64, false, None);
    let mut clock = RateClock::new(settings.rate_hz);
    let mut loop_tick = 0u64;
    eprintln!(
        "controller: bus {} at {} Hz ({} dead nodes cleaned)",
        settings.service,
        settings.rate_hz,
        bus.cleaned()
    );
    while !stop.load(Ordering::Relaxed) && settings.ticks.is_none_or(|n| loop_tick < n) {
        clock.wait();
        let core_tick = controller.as_ref().map_or(0, Controller::tick);
        let mut new_rules = None;
        drain(&rules_in, |m| match m.rule_set() {
            Ok(set) => new_rules = Some((m.sequence, set, m.sent_ns)),
            Err(e) => inputs.reject(e),
        })?;
        if let Some((sequence, set, sent_ns)) = new_rules {
            record.event(Event::Rules {
                tick: core_tick,
                sequence,
                rules: set.clone(),
            });
            inputs.rules = set;
            inputs.rule_sequence = sequence;
            keep(&mut rules_applied, (core_tick, sequence));
            keep(
                &mut latency,
                now_ns().saturating_sub(sent_ns) as f64 / 1000.0,
            );
        }
        let mut completed = None;
        drain(&path_in, |c| match inputs.paths.push(&c) {
            Ok(done) => {
                record.chunk(&c);
                completed = done.or(completed);
            }
            Err(e) => inputs.reject(e),
        })?;
        if let Some(id) = completed {
            if controller.is_none() {
                controller = Some(Controller::at_start(settings.params, inputs.paths.path())?);
            }
            let tick = controller.as_ref().map_or(0, Controller::tick);
            inputs.path_id = id;
            keep(&mut paths_applied, (tick, id));
            record.event(Event::Path { tick, id });
        }
        drain(&heartbeat_in, |_| {
            last_heartbeat = loop_tick;
            heard = true;
        })?;
        let lost = !heard || loop_tick.saturating_sub(last_heartbeat) > timeout_ticks;
        if lost && heard && host_lost_at.is_none() {
            host_lost_at = Some(loop_tick);
        }
        if !lost {
            host_lost_at = None;
        }
        let output = controller
            .as_mut()
            .map(|c| c.step(inputs.paths.path(), &inputs.rules));
        if let Some(o) = &output {
            digest.write_output(o);
        }
        let mut t = Telemetry::new(loop_tick, output.as_ref());
        t.rule_sequence = inputs.rule_sequence;
        t.path_id = inputs.path_id;
        t.rejected = inputs.rejected;
        t.faults = fault_bits(lost, controller.is_none(), inputs.rejected, &clock);
        send(&telemetry_out, t)?;
        loop_tick += 1;
    }
    record.finish(
        controller.as_ref().map_or(0, Controller::tick),
        digest.finish(),
    );
    Ok(Report {
        service: settings.service.clone(),
        rate_hz: settings.rate_hz,
        realtime,
        cleaned_dead_nodes: bus.cleaned(),
        loop_ticks: loop_tick,
        core_ticks: controller.as_ref().map_or(0, Controller::tick),
        jitter: clock.jitter.report(),
        rejected: inputs.rejected,
        last_rejection: inputs.last_rejection.map(|e| e.to_string()),
        rules_applied,
        paths_applied,
        update_latency_us: latency,
        host_lost_at_loop_tick: host_lost_at,
        digest: format!("{:#018x}", digest.finish()),
    })
}

/// Appends while there is room: the loop never reallocates (a report lists the first 1024).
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
