//! The controller process: knack-core in a fixed-rate loop, fed over shared memory.
//!
//! Once per tick, without blocking: the newest valid rule set and the latest complete path are
//! taken from their subscribers and applied at the tick boundary ([`Running::apply`]), the core
//! steps once, and telemetry goes out. Invalid messages are counted and dropped. With no
//! heartbeat from the host for `host_timeout`, telemetry flags the host lost; the controller
//! carries on with the last valid rules.
//!
//! A tick allocates nothing, recorded or not. Publishing does (iceoryx2 0.10 allocates a
//! reference count for every sample it loans), so the tick hands its telemetry to a
//! lock-free queue and a second, ordinary thread publishes it; the loop thread alone gets
//! SCHED_FIFO and the CPU pinning.

use crate::realtime::{now_ns, realtime_setup, JitterReport, RateClock};
use crate::record::Recorder;
use crate::running::{Arrivals, Running, Took};
use crate::LiveError;
use heapless::spsc::{Consumer, Queue};
use knack_core::{ControlParams, Fnv64, RuleSet};
use knack_shm::{
    drain, fault, refresh, send, Bus, Heartbeat, PathAssembler, PathChunk, Resume, RobotMessage,
    RuleSetMessage, ShmError, Sub, Telemetry, WireError, PATH_CAPACITY,
};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

/// How a controller runs.
#[derive(Clone, Debug)]
pub struct Settings {
    /// Bus name.
    pub service: String,
    /// Stop after this many loop ticks (runs until SIGINT / SIGTERM otherwise).
    pub ticks: Option<u64>,
    pub host_timeout: Duration,
    pub cpu: Option<usize>,
    pub priority: u8,
    /// The robot, its rate included.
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
    /// The first loop tick at which the tool was stalled (`fault::STALLED`), if any.
    #[serde(default)]
    pub stalled_at_loop_tick: Option<u64>,
    /// FNV-1a digest of every core output, as `knack replay` recomputes it.
    pub digest: String,
    /// The record's buffers filled before the run ended: it stops early.
    #[serde(default)]
    pub record_cut_short: bool,
    /// Telemetry samples dropped because the publisher fell a whole queue behind.
    #[serde(default)]
    pub telemetry_dropped: u64,
    /// This controller run's id, as telemetry carries it (hex).
    #[serde(default)]
    pub run: String,
    /// Where this run resumed its first path, if it was restarted part-way along it.
    #[serde(default)]
    pub resumed: Option<Resumed>,
}

/// A restarted controller's resume point.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Resumed {
    /// The waypoint it went on from.
    pub next: u32,
    /// Where the tool was, m.
    pub position: [f32; 3],
}

/// The ports the loop uses.
struct Ports {
    rules: Sub<RuleSetMessage>,
    path: Sub<PathChunk>,
    heartbeat: Sub<Heartbeat>,
}

/// Telemetry samples the queue between the loop and its publisher holds.
pub const TELEMETRY_QUEUE: usize = 4096;

/// The queue between the loop and its publisher.
pub type TelemetryQueue = Queue<Telemetry, TELEMETRY_QUEUE>;

/// Logs keep this many entries (allocated up front: the loop never reallocates).
const LOG: usize = 1024;

/// Heartbeat bookkeeping: lost when none came for the timeout (or none ever).
struct HostWatch {
    timeout_ticks: u64,
    last: Option<u64>,
    lost_at: Option<u64>,
    /// Where the host last saw the tool, from its newest heartbeat.
    resume: Option<Resume>,
}

impl HostWatch {
    /// Takes the heartbeats waiting: whether the host is lost, and a rejected one's error.
    fn update(
        &mut self,
        port: &Sub<Heartbeat>,
        loop_tick: u64,
    ) -> Result<(bool, Option<WireError>), ShmError> {
        let mut refused = None;
        drain(port, |h| match h.resume() {
            Ok(resume) => {
                self.last = Some(loop_tick);
                self.resume = resume;
            }
            Err(e) => refused = Some(e),
        })?;
        let lost = self
            .last
            .is_none_or(|l| loop_tick.saturating_sub(l) > self.timeout_ticks);
        self.lost_at = match (lost, self.last) {
            (true, Some(_)) => self.lost_at.or(Some(loop_tick)),
            _ => None,
        };
        Ok((lost, refused))
    }
}

/// The controller loop on its bus, between ticks.
pub struct ControllerLoop {
    settings: Settings,
    ports: Ports,
    running: Running,
    paths: PathAssembler<PATH_CAPACITY>,
    host: HostWatch,
    record: Recorder,
    digest: Fnv64,
    loop_tick: u64,
    rejected: u32,
    last_rejection: Option<WireError>,
    rules_applied: Vec<(u64, u64)>,
    paths_applied: Vec<(u64, u64)>,
    latency_us: Vec<f64>,
    stalled_at: Option<u64>,
    /// The robot's fingerprint, which every telemetry sample carries.
    robot: u64,
    /// This controller run's id, which every telemetry sample carries.
    run: u64,
    resumed: Option<Resumed>,
    /// A completed path waiting for the host's first heartbeat.
    waiting_path: Option<u64>,
    /// Last, so that it is dropped after its ports: the last node of a bus cleans up.
    bus: Bus,
}

impl ControllerLoop {
    /// Opens the bus and its ports; `record` keeps what is applied when enabled.
    pub fn open(settings: &Settings, record: Recorder) -> Result<Self, LiveError> {
        let running = Running::new(settings.params)?;
        let bus = Bus::open(&settings.service)?;
        let ports = Ports {
            rules: bus.rules_subscriber()?,
            path: bus.path_subscriber()?,
            heartbeat: bus.heartbeat_subscriber()?,
        };
        let rate = f64::from(settings.params.rate_hz);
        Ok(Self {
            settings: settings.clone(),
            bus,
            ports,
            running,
            paths: PathAssembler::default(),
            host: HostWatch {
                timeout_ticks: (settings.host_timeout.as_secs_f64() * rate) as u64,
                last: None,
                lost_at: None,
                resume: None,
            },
            record,
            digest: Fnv64::new(),
            loop_tick: 0,
            rejected: 0,
            last_rejection: None,
            rules_applied: Vec::with_capacity(LOG),
            paths_applied: Vec::with_capacity(LOG),
            latency_us: Vec::with_capacity(LOG),
            stalled_at: None,
            robot: settings.params.fingerprint(),
            run: run_id(),
            resumed: None,
            waiting_path: None,
        })
    }

    /// Dead nodes whose resources were removed when the bus was opened.
    pub fn cleaned(&self) -> usize {
        self.bus.cleaned()
    }

    /// Counts `count` rejected messages, the last of them `last`.
    fn reject(&mut self, count: u32, last: Option<WireError>) {
        self.rejected = self.rejected.saturating_add(count);
        if last.is_some() {
            self.last_rejection = last;
        }
    }

    /// The newest valid rule set waiting, if any, with its publication time.
    fn take_rules(&mut self) -> Result<Option<(u64, RuleSet, u64)>, ShmError> {
        let mut newest = None;
        let (mut count, mut last) = (0, None);
        drain(&self.ports.rules, |m| match m.rule_set() {
            Ok(set) => newest = Some((m.sequence, set, m.sent_ns)),
            Err(e) => (count, last) = (count + 1, Some(e)),
        })?;
        self.reject(count, last);
        Ok(newest)
    }

    /// The chunks waiting; the id of a path they complete.
    fn take_path(&mut self) -> Result<Option<u64>, ShmError> {
        let mut completed = None;
        let (paths, record) = (&mut self.paths, &mut self.record);
        let (mut count, mut last) = (0, None);
        drain(&self.ports.path, |c| match paths.push(&c) {
            Ok(done) => {
                record.chunk(&c);
                completed = done.or(completed);
            }
            Err(e) => (count, last) = (count + 1, Some(e)),
        })?;
        self.reject(count, last);
        Ok(completed)
    }

    /// One tick: takes what arrived, applies it at this boundary, steps the core. Returns the
    /// tick's telemetry, to be published.
    pub fn tick(&mut self, overran: bool) -> Result<Telemetry, LiveError> {
        let rules = self.take_rules()?;
        let arrived = self.take_path()?;
        // Heartbeats before the path is applied: one waiting in the bus's history says where a
        // restarted controller's robot is.
        let (lost, refused) = self.host.update(&self.ports.heartbeat, self.loop_tick)?;
        if refused.is_some() {
            self.reject(1, refused);
        }
        let path = self.path_heard(arrived);
        let took = self.apply(rules, path)?;
        self.log(&took);
        let output = self.running.step();
        if let Some(o) = &output {
            self.digest.write_output(o);
        }
        let rate = self.settings.params.rate_hz;
        let mut t = Telemetry::new(self.loop_tick, rate, self.robot, self.run, output.as_ref());
        t.rule_sequence = self.running.rule_sequence();
        t.path_id = self.running.path_id();
        t.rejected = self.rejected;
        t.faults = fault_bits(lost, self.running.idle(), self.rejected, overran);
        if output.is_some_and(|o| o.stalled) {
            t.faults |= fault::STALLED;
            self.stalled_at.get_or_insert(self.loop_tick);
        }
        self.loop_tick += 1;
        Ok(t)
    }

    /// The completed path to apply this tick. A path waits for the host's first heartbeat,
    /// which says whether the robot is part-way along it: a restarted controller can receive
    /// the path from the bus's history before the heartbeat that says where to resume.
    fn path_heard(&mut self, arrived: Option<u64>) -> Option<u64> {
        let path = arrived.or(self.waiting_path.take());
        if self.host.last.is_none() {
            self.waiting_path = path;
            return None;
        }
        path
    }

    /// Applies the arrivals through [`Running::apply`]; a completed path is swapped out of the
    /// assembler, not copied.
    fn apply(
        &mut self,
        rules: Option<(u64, RuleSet, u64)>,
        path: Option<u64>,
    ) -> Result<Took, LiveError> {
        let sent = rules.as_ref().map(|r| r.2);
        let resume = self
            .host
            .resume
            .filter(|r| Some(r.path_id) == path && self.running.idle())
            .map(|r| (r.at, r.next));
        let arrivals = Arrivals {
            rules: rules.map(|(sequence, set, _)| (sequence, set)),
            path: path.map(|id| (id, self.paths.completed_mut())),
            resume,
        };
        let took = self.running.apply(arrivals)?;
        if let Some(sent) = sent {
            keep(
                &mut self.latency_us,
                now_ns().saturating_sub(sent) as f64 / 1000.0,
            );
        }
        Ok(took)
    }

    fn log(&mut self, took: &Took) {
        if let Some(sequence) = took.rules {
            keep(&mut self.rules_applied, (took.tick, sequence));
        }
        if let Some(id) = took.path {
            keep(&mut self.paths_applied, (took.tick, id));
        }
        if let Some((at, next)) = took.resumed {
            let p = at.position;
            self.resumed = Some(Resumed {
                next,
                position: [p.x, p.y, p.z],
            });
        }
        self.record.took(took, self.running.rules(), &self.digest);
    }

    /// Ends the run: the report, and the record with its tick count and digest.
    pub fn finish(mut self, realtime: Vec<String>, jitter: JitterReport) -> (Report, Recorder) {
        let core_ticks = self.running.tick();
        self.record.finish(core_ticks, self.digest.finish());
        let report = Report {
            service: self.settings.service.clone(),
            rate_hz: self.settings.params.rate_hz,
            realtime,
            cleaned_dead_nodes: self.bus.cleaned(),
            loop_ticks: self.loop_tick,
            core_ticks,
            jitter,
            rejected: self.rejected,
            last_rejection: self.last_rejection.map(|e| e.to_string()),
            rules_applied: self.rules_applied,
            paths_applied: self.paths_applied,
            update_latency_us: self.latency_us,
            host_lost_at_loop_tick: self.host.lost_at,
            stalled_at_loop_tick: self.stalled_at,
            digest: format!("{:#018x}", self.digest.finish()),
            record_cut_short: self.record.cut_short(),
            telemetry_dropped: 0,
            run: format!("{:016x}", self.run),
            resumed: self.resumed,
        };
        (report, self.record)
    }
}

/// Runs until `stop` is set or the tick budget is spent.
pub fn run(
    settings: &Settings,
    stop: &AtomicBool,
    record: Recorder,
) -> Result<(Report, Recorder), LiveError> {
    let mut lp = ControllerLoop::open(settings, record)?;
    let mut queue: Box<TelemetryQueue> = Box::default();
    let (mut producer, consumer) = queue.split();
    let finished = AtomicBool::new(false);
    // Set when the publisher thread ends early (a busy bus, a shared-memory error): the loop
    // stops at once rather than tick without telemetry.
    let publisher_failed = AtomicBool::new(false);
    std::thread::scope(|scope| {
        // Spawned before the loop asks for SCHED_FIFO, so that it does not inherit it; a small
        // stack, since every page of it is locked.
        let publisher = std::thread::Builder::new()
            .name("telemetry".into())
            .stack_size(PUBLISHER_STACK)
            .spawn_scoped(scope, || {
                let published = publish(settings, consumer, &finished);
                publisher_failed.store(published.is_err(), Ordering::Relaxed);
                published
            })
            .map_err(|e| LiveError::Publisher(e.to_string()))?;
        let realtime = realtime_setup(settings.cpu, settings.priority);
        for line in &realtime {
            eprintln!("controller: {line}");
        }
        eprintln!(
            "controller: bus {} at {} Hz ({} dead nodes cleaned)",
            settings.service,
            settings.params.rate_hz,
            lp.cleaned()
        );
        let mut clock = RateClock::new(settings.params.rate_hz);
        let mut ticks = 0u64;
        let mut dropped = 0u64;
        let mut result = Ok(());
        while !stop.load(Ordering::Relaxed)
            && !publisher_failed.load(Ordering::Relaxed)
            && settings.ticks.is_none_or(|n| ticks < n)
        {
            clock.wait();
            match lp.tick(clock.overran()) {
                Ok(t) => dropped += u64::from(producer.enqueue(t).is_err()),
                Err(e) => {
                    result = Err(e);
                    break;
                }
            }
            ticks += 1;
        }
        finished.store(true, Ordering::Relaxed);
        let published = publisher
            .join()
            .unwrap_or_else(|_| Err(LiveError::Publisher("the publisher thread panicked".into())));
        result?;
        published?;
        let (mut report, record) = lp.finish(realtime, clock.jitter.report());
        report.telemetry_dropped = dropped;
        Ok((report, record))
    })
}

/// Stack of the publisher thread, bytes: what opening the bus takes.
const PUBLISHER_STACK: usize = knack_shm::PORT_STACK;

/// Pause of the publisher between two looks at the queue.
const PUBLISH_POLL: Duration = Duration::from_micros(100);

/// The publisher thread: publishes the robot (and hands it to every host that connects
/// later), and sends what the loop queued until the loop has finished and the queue is empty.
fn publish(
    settings: &Settings,
    mut queue: Consumer<'_, Telemetry>,
    finished: &AtomicBool,
) -> Result<(), LiveError> {
    let bus = Bus::open(&settings.service)?;
    let telemetry = bus.telemetry_publisher()?;
    let robot = bus.robot_publisher()?;
    send(&robot, RobotMessage::new(&settings.params))?;
    loop {
        let last = finished.load(Ordering::Relaxed);
        refresh(&robot)?;
        while let Some(t) = queue.dequeue() {
            send(&telemetry, t)?;
        }
        if last {
            return Ok(());
        }
        std::thread::sleep(PUBLISH_POLL);
    }
}

/// An id for this controller run: the clock and the process id mixed, never 0.
fn run_id() -> u64 {
    let mut h = Fnv64::new();
    h.write(&now_ns().to_le_bytes());
    h.write(&std::process::id().to_le_bytes());
    h.finish().max(1)
}

/// Appends while there is room: the loop never reallocates (a report lists the first [`LOG`]).
fn keep<T>(log: &mut Vec<T>, item: T) {
    if log.len() < log.capacity() {
        log.push(item);
    }
}

fn fault_bits(lost: bool, no_path: bool, rejected: u32, overran: bool) -> u32 {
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
    if overran {
        f |= fault::OVERRUN;
    }
    f
}
