//! The host's side of the wire (`knack host`): publishes a tagged path and rules to a
//! controller, keeps its heartbeat, can publish updated rules mid-run, and collects the
//! controller's telemetry.

use crate::realtime::now_ns;
use crate::{host_path, LiveError};
use knack_core::{ControlParams, Proximity, RuleSet, Waypoint};
use knack_formats::trajectory_csv::{Row, TrajectoryWriter};
use knack_shm::{
    drain, refresh, send, Bus, Heartbeat, PathChunk, RobotMessage, RuleSetMessage, Sub, Telemetry,
};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// What the host feeds and for how long.
#[derive(Clone, Debug)]
pub struct Feed {
    pub service: String,
    pub path: Vec<Waypoint>,
    pub rules: RuleSet,
    /// The robot the controller must be running: nothing is sent to one that runs another.
    pub robot: ControlParams,
    /// Publish `.1` as the next rule set `.0` after the path was published.
    pub update: Option<(Duration, RuleSet)>,
    /// Stop once the controller reports the path done under the last rule set sent.
    pub until_done: bool,
    /// Stop after this long in any case.
    pub timeout: Duration,
}

/// What came back.
#[derive(Clone, Debug, Default)]
pub struct Fed {
    pub path_id: u64,
    /// Every telemetry sample received, in order.
    pub telemetry: Vec<Telemetry>,
    /// Sequence, publication to first telemetry showing it (µs), per rule set sent.
    pub round_trips: Vec<(u64, Option<f64>)>,
    pub done: bool,
    /// Telemetry stopped for [`CONTROLLER_SILENCE`] after it had started.
    pub controller_lost: bool,
}

impl Fed {
    /// The telemetry split by controller run, in order: a controller restarted mid-path gives
    /// two runs, whose ticks and times each start again.
    pub fn runs(&self) -> Vec<&[Telemetry]> {
        self.telemetry.chunk_by(|a, b| a.run == b.run).collect()
    }
}

const HEARTBEAT_PERIOD: Duration = Duration::from_millis(20);
const POLL: Duration = Duration::from_millis(1);
/// How long the host waits for a controller before it says that none has answered yet.
pub const NO_CONTROLLER_NOTICE: Duration = Duration::from_secs(3);
/// Silence after which the host gives up on a controller it had heard.
pub const CONTROLLER_SILENCE: Duration = Duration::from_secs(2);

/// Feeds the controller on `feed.service` until done, timed out or `stop`.
pub fn run(feed: &Feed, stop: &AtomicBool) -> Result<Fed, LiveError> {
    let bus = Bus::open(&feed.service)?;
    let rules_out = bus.rules_publisher()?;
    let path_out = bus.path_publisher()?;
    let heartbeat_out = bus.heartbeat_publisher()?;
    let telemetry_in = bus.telemetry_subscriber()?;
    let path = host_path(&feed.path)?;
    let begun = Instant::now();
    let robot = bus.robot_subscriber()?;
    if !same_robot(&robot, &feed.robot, feed.timeout, stop, &feed.service)? {
        return Ok(Fed::default());
    }
    let fingerprint = feed.robot.fingerprint();
    // Updates are timed from the path's publication, after the robot check.
    let started = Instant::now();
    let mut fed = Fed {
        path_id: path.fingerprint().max(1),
        ..Fed::default()
    };
    let mut beat = 0u64;
    let mut next_beat = started;
    let mut pending: Vec<(u64, u64)> = Vec::new();
    let publish = |sequence: u64, rules: &RuleSet, fed: &mut Fed, pending: &mut Vec<(u64, u64)>| {
        let sent = now_ns();
        fed.round_trips.push((sequence, None));
        pending.push((sequence, sent));
        send(&rules_out, RuleSetMessage::new(sequence, rules, sent))
    };
    // The tool's last telemetry on our path: each heartbeat carries it, so that a restarted
    // controller resumes from there.
    let mut last: Option<Telemetry> = None;
    send(&heartbeat_out, Heartbeat::new(beat, None))?;
    publish(1, &feed.rules, &mut fed, &mut pending)?;
    for chunk in PathChunk::split(fed.path_id, &feed.path) {
        send(&path_out, chunk)?;
    }
    let mut update = feed.update.clone();
    let mut last_sequence = 1;
    let mut heard = None;
    while begun.elapsed() < feed.timeout && !stop.load(Ordering::Relaxed) {
        // The heartbeat first: a restarted controller learns where to resume before the path
        // in the history reaches it.
        refresh(&heartbeat_out)?;
        refresh(&rules_out)?;
        refresh(&path_out)?;
        if Instant::now() >= next_beat {
            beat += 1;
            send(&heartbeat_out, Heartbeat::new(beat, last.as_ref()))?;
            next_beat += HEARTBEAT_PERIOD;
        }
        if let Some((_, rules)) = update.take_if(|(after, _)| started.elapsed() >= *after) {
            last_sequence += 1;
            publish(last_sequence, &rules, &mut fed, &mut pending)?;
        }
        let mut other_robot = false;
        drain(&telemetry_in, |t| {
            other_robot |= t.robot != fingerprint;
            if fed.telemetry.last().is_some_and(|l| l.run != t.run) {
                eprintln!(
                    "host: the controller on bus {} restarted (run {:016x}); it goes on from waypoint {} of the path",
                    feed.service,
                    t.run,
                    last.map_or(0, |l| l.next_waypoint())
                );
            }
            if t.path_id == fed.path_id && t.tick > 0 {
                last = Some(t);
            }
            pending.retain(|&(sequence, sent)| {
                if t.rule_sequence == sequence {
                    let rtt = now_ns().saturating_sub(sent) as f64 / 1000.0;
                    if let Some(r) = fed.round_trips.iter_mut().find(|r| r.0 == sequence) {
                        r.1 = Some(rtt);
                    }
                    false
                } else {
                    true
                }
            });
            fed.done |= t.done == 1
                && t.path_id == fed.path_id
                && t.rule_sequence == last_sequence
                && update.is_none();
            fed.telemetry.push(t);
            heard = Some(Instant::now());
        })?;
        if other_robot {
            // A controller restarted with another robot: name the difference (its robot
            // message follows its first telemetry).
            same_robot(&robot, &feed.robot, CONTROLLER_SILENCE, stop, &feed.service)?;
            return Err(LiveError::OtherRobot {
                field: "fingerprint",
                ours: format!("{fingerprint:#018x}"),
                theirs: "another in its telemetry".into(),
            });
        }
        if heard.is_some_and(|h| h.elapsed() > CONTROLLER_SILENCE) {
            fed.controller_lost = true;
            break;
        }
        if feed.until_done && fed.done {
            break;
        }
        std::thread::sleep(POLL);
    }
    Ok(fed)
}

/// Waits up to `wait` for the controller's robot on bus `bus` and compares it with `ours`:
/// `Ok(true)` when it is the same robot, `Ok(false)` when `stop` came first, an error naming
/// the first differing field when it is another robot (or the bus, when no controller
/// answered). A controller still missing after [`NO_CONTROLLER_NOTICE`] is said on stderr.
fn same_robot(
    port: &Sub<RobotMessage>,
    ours: &ControlParams,
    wait: Duration,
    stop: &AtomicBool,
    bus: &str,
) -> Result<bool, LiveError> {
    let begun = Instant::now();
    let deadline = begun + wait;
    let mut noticed = false;
    loop {
        let mut theirs = None;
        drain(port, |m| theirs = Some(m.robot()))?;
        if let Some(theirs) = theirs {
            let theirs = theirs.map_err(LiveError::Robot)?;
            let Some(field) = ours.first_difference(&theirs) else {
                return Ok(true);
            };
            let value = |p: &ControlParams| match field {
                "rate_hz" => p.rate_hz.to_string(),
                _ => p
                    .fields()
                    .iter()
                    .find(|(name, _)| *name == field)
                    .map_or(String::new(), |(_, v)| v.to_string()),
            };
            return Err(LiveError::OtherRobot {
                field,
                ours: value(ours),
                theirs: value(&theirs),
            });
        }
        if stop.load(Ordering::Relaxed) {
            return Ok(false);
        }
        if Instant::now() >= deadline {
            return Err(LiveError::NoController {
                bus: bus.into(),
                waited: wait,
            });
        }
        if !noticed && begun.elapsed() >= NO_CONTROLLER_NOTICE && wait > NO_CONTROLLER_NOTICE {
            noticed = true;
            eprintln!(
                "host: no controller on bus {bus} yet; waiting up to {} s in all for one (`knack controller --service {bus}`)",
                wait.as_secs_f64()
            );
        }
        std::thread::sleep(POLL);
    }
}

/// The telemetry of one controller run (one of [`Fed::runs`], from its path's first tick) as
/// a trajectory CSV: each sample's time is its core tick over the rate the controller reports.
pub fn write_telemetry(w: &mut dyn std::io::Write, telemetry: &[Telemetry]) -> std::io::Result<()> {
    let rate = telemetry
        .iter()
        .map(|t| t.rate_hz)
        .find(|&r| r > 0)
        .unwrap_or(1);
    let near = |s: &Telemetry| Proximity {
        edge: s.edge_distance,
        crossing: s.crossing_distance,
    };
    let distances = telemetry.iter().any(|s| near(s).is_tagged());
    let mut out = TrajectoryWriter::new(w, rate, 1, distances)?;
    for s in telemetry.iter().filter(|s| s.path_id != 0) {
        out.row(&Row {
            tick: s.tick,
            position: s.position,
            orientation: s.orientation,
            velocity: s.velocity,
            speed: s.speed,
            segment: s.segment_class(),
            stroke: s.stroke,
            proximity: near(s),
        })?;
    }
    out.finish().map(drop)
}
