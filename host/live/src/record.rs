//! The controller's record of what it applied and when, and its offline replay.
//!
//! A record holds every rule set and every path the controller took, each with the core tick
//! at whose start it took effect, the waypoints exactly as they came off the wire (before the
//! core's validation), the tick count and the digest of every output. `knack replay` feeds the
//! same arrivals through [`Running::apply`], as the live loop did; determinism means the
//! digests are equal.
//!
//! The live loop records into a [`Recorder`] whose buffers are allocated before the first tick
//! and never grow: a recorded tick allocates nothing. When they are full, the record stops at
//! that tick (with the digest up to it), so what was recorded still replays bit-identically.

use crate::running::{Arrivals, Running, Took};
use crate::HostPath;
use knack_core::{ControlParams, Fnv64, Output, Pose, Rule, RuleSet, Waypoint};
use knack_formats::FileError;
use knack_shm::{PathChunk, PATH_CAPACITY};
use serde::{Deserialize, Serialize};
use std::ops::Range;
use std::path::Path;

/// Record format written and read.
pub const FORMAT: u32 = 2;
/// Rule sets and paths a record holds.
pub const EVENTS: usize = 1024;
/// Longest run a record may claim, seconds at its robot's rate: a week.
pub const MAX_RECORD_SECONDS: u64 = 7 * 24 * 3600;
/// Path chunks a record holds: four paths of full capacity.
pub const CHUNKS: usize = 4 * (PATH_CAPACITY / knack_shm::CHUNK);

enum Event {
    Rules {
        tick: u64,
        sequence: u64,
        rules: RuleSet,
    },
    Path {
        tick: u64,
        id: u64,
        chunks: Range<usize>,
        resumed: Option<(Pose, u32)>,
    },
}

/// What the live loop records, in buffers of fixed capacity.
pub struct Recorder {
    params: ControlParams,
    enabled: bool,
    events: Vec<Event>,
    chunks: Vec<PathChunk>,
    /// Chunks of paths that took effect; those after are of the path being received.
    committed: usize,
    /// The chunks of the path being received did not fit.
    overflowed: bool,
    /// Where the record ends when the buffers filled: (core tick, digest up to it).
    cut: Option<(u64, u64)>,
    ticks: u64,
    digest: u64,
}

impl Recorder {
    /// A recorder that keeps what it is given when `enabled` (allocating its buffers now).
    pub fn new(enabled: bool, params: ControlParams) -> Self {
        let (events, chunks) = if enabled {
            (Vec::with_capacity(EVENTS), Vec::with_capacity(CHUNKS))
        } else {
            (Vec::new(), Vec::new())
        };
        Self {
            params,
            enabled,
            events,
            chunks,
            committed: 0,
            overflowed: false,
            cut: None,
            ticks: 0,
            digest: 0,
        }
    }

    fn recording(&self) -> bool {
        self.enabled && self.cut.is_none()
    }

    /// A path chunk as it was accepted (kept until its path completes or restarts).
    pub fn chunk(&mut self, c: &PathChunk) {
        if !self.recording() {
            return;
        }
        if c.index == 0 {
            self.chunks.truncate(self.committed);
            self.overflowed = false;
        }
        if self.chunks.len() < self.chunks.capacity() {
            self.chunks.push(*c);
        } else {
            self.overflowed = true;
        }
    }

    /// What took effect at a tick boundary, with the rules now in force and the digest of
    /// every output before this tick.
    pub fn took(&mut self, took: &Took, rules: &RuleSet, digest: &Fnv64) {
        if !self.recording() || (took.rules.is_none() && took.path.is_none()) {
            return;
        }
        let needed = usize::from(took.rules.is_some()) + usize::from(took.path.is_some());
        if self.events.len() + needed > self.events.capacity()
            || (took.path.is_some() && self.overflowed)
        {
            self.cut = Some((took.tick, digest.finish()));
            return;
        }
        if let Some(sequence) = took.rules {
            self.events.push(Event::Rules {
                tick: took.tick,
                sequence,
                rules: rules.clone(),
            });
        }
        if let Some(id) = took.path {
            self.events.push(Event::Path {
                tick: took.tick,
                id,
                chunks: self.committed..self.chunks.len(),
                resumed: took.resumed,
            });
            self.committed = self.chunks.len();
        }
    }

    /// The run's end: its core ticks and the digest of every output.
    pub fn finish(&mut self, ticks: u64, digest: u64) {
        (self.ticks, self.digest) = self.cut.unwrap_or((ticks, digest));
    }

    /// True when the buffers filled and the record stops early.
    pub fn cut_short(&self) -> bool {
        self.cut.is_some()
    }

    /// The record as written to a file.
    pub fn to_file(&self) -> RecordFile {
        let events = self
            .events
            .iter()
            .map(|e| match e {
                Event::Rules {
                    tick,
                    sequence,
                    rules,
                } => Applied::Rules(RulesApplied {
                    tick: *tick,
                    sequence: *sequence,
                    rules: rules.rules().to_vec(),
                }),
                Event::Path {
                    tick,
                    id,
                    chunks,
                    resumed,
                } => Applied::Path(PathApplied {
                    tick: *tick,
                    id: *id,
                    waypoints: waypoints(self.chunks.get(chunks.clone()).unwrap_or_default()),
                    resume: resumed.map(|(at, next)| ResumeAt { at, next }),
                }),
            })
            .collect();
        RecordFile {
            format: FORMAT,
            params: Some(self.params),
            robot_fingerprint: Some(format!("{:016x}", self.params.fingerprint())),
            ticks: self.ticks,
            digest: format!("{:#018x}", self.digest),
            cut_short: self.cut.is_some(),
            events,
        }
    }
}

/// A recorded resume pose, checked as the wire checks it.
fn resumed_pose(at: &Pose) -> Result<Pose, String> {
    knack_core::checked_pose(&at.position, &at.orientation)
        .map(|orientation| Pose {
            position: at.position,
            orientation,
        })
        .map_err(|e| format!("resume: {e}"))
}

/// The waypoints of `chunks` as they came off the wire (codes checked, numbers not).
fn waypoints(chunks: &[PathChunk]) -> Vec<Waypoint> {
    chunks
        .iter()
        .flat_map(|c| {
            let n = (c.count as usize).min(c.waypoints.len());
            (0..n).filter_map(move |k| c.waypoints.get(k).and_then(|w| w.waypoint(k).ok()))
        })
        .collect()
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct RulesApplied {
    pub tick: u64,
    pub sequence: u64,
    pub rules: Vec<Rule>,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct PathApplied {
    pub tick: u64,
    pub id: u64,
    /// As received: quaternions not yet renormalised (the path does that, here as live).
    pub waypoints: Vec<Waypoint>,
    /// The controller was restarted: its robot was at `at` and went on from waypoint `next`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub resume: Option<ResumeAt>,
}

/// Where a restarted controller's robot was, and the waypoint it went on from.
#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
pub struct ResumeAt {
    pub at: Pose,
    pub next: u32,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum Applied {
    Rules(RulesApplied),
    Path(PathApplied),
}

impl Applied {
    pub(crate) fn tick(&self) -> u64 {
        match self {
            Applied::Rules(r) => r.tick,
            Applied::Path(p) => p.tick,
        }
    }
}

/// One controller run, replayable: the record file's contents.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct RecordFile {
    pub format: u32,
    pub params: Option<ControlParams>,
    /// `ControlParams::fingerprint` of `params`, 16 hex digits (checked when read).
    #[serde(default)]
    pub robot_fingerprint: Option<String>,
    pub ticks: u64,
    pub digest: String,
    /// The live run went on past `ticks`, but the record's buffers were full.
    #[serde(default)]
    pub cut_short: bool,
    /// In the order applied (rules before a path at the same tick, as the loop does).
    pub events: Vec<Applied>,
}

#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    #[error(transparent)]
    File(#[from] FileError),
    #[error("{}: not a controller record: {what}", file.display())]
    Format {
        file: std::path::PathBuf,
        what: String,
    },
    #[error("record event {index}: {what}")]
    Event { index: usize, what: String },
    #[error("run log: {0}")]
    Log(String),
}

impl RecordFile {
    /// Writes the record as an MCAP run log ([`crate::run_log`]); returns the digest of the
    /// replay its tick channels were written from.
    pub fn write(&self, to: &knack_formats::Destination) -> Result<u64, ReplayError> {
        crate::run_log::write(self, to)
    }

    /// Reads a run log's record and checks that a live run could have written it.
    pub fn read(file: &Path) -> Result<Self, ReplayError> {
        let r = crate::run_log::read(file)?;
        if r.format != FORMAT {
            return Err(ReplayError::Format {
                file: file.to_path_buf(),
                what: format!("format {}, expected {FORMAT}", r.format),
            });
        }
        r.check().map_err(|what| ReplayError::Format {
            file: file.to_path_buf(),
            what,
        })?;
        if let (Some(params), Some(recorded)) = (&r.params, &r.robot_fingerprint) {
            let computed = format!("{:016x}", params.fingerprint());
            if *recorded != computed {
                return Err(ReplayError::Format {
                    file: file.to_path_buf(),
                    what: format!(
                        "robot_fingerprint {recorded} does not match its params' {computed} (edited or damaged)"
                    ),
                });
            }
        }
        Ok(r)
    }

    /// What a live run could not have written: more ticks than [`MAX_RECORD_SECONDS`] at the
    /// robot's rate (a replay of them would not end), more events than [`EVENTS`], an event
    /// at or past the end, or events out of tick order (at one tick, rules come before a
    /// path, as the loop applies them; several rule sets may share tick 0, before the first
    /// path, and the last one holds).
    fn check(&self) -> Result<(), String> {
        let most = u64::from(self.params().rate_hz) * MAX_RECORD_SECONDS;
        if self.ticks > most {
            return Err(format!(
                "ticks {}: more than {MAX_RECORD_SECONDS} s at {} Hz ({most})",
                self.ticks,
                self.params().rate_hz
            ));
        }
        if self.events.len() > EVENTS {
            return Err(format!("events: {} of at most {EVENTS}", self.events.len()));
        }
        let order = |e: &Applied| (e.tick(), matches!(e, Applied::Path(_)));
        for (k, e) in self.events.iter().enumerate() {
            if e.tick() >= self.ticks {
                return Err(format!(
                    "events[{k}]: tick {} is not before the record's end, tick {}",
                    e.tick(),
                    self.ticks
                ));
            }
            if let Some(before) = k.checked_sub(1).and_then(|b| self.events.get(b)) {
                if order(e) < order(before) {
                    return Err(format!(
                        "events[{k}] (tick {}) is out of order after events[{}] (tick {}): events go in tick order, rules before a path",
                        e.tick(),
                        k - 1,
                        before.tick()
                    ));
                }
            }
        }
        Ok(())
    }

    /// The record of an offline run: `rules` (sequence 1) and `path` from tick 0, `ticks`
    /// ticks whose outputs have `digest`.
    pub fn offline(
        params: ControlParams,
        rules: &RuleSet,
        path: &HostPath,
        ticks: u64,
        digest: u64,
    ) -> Self {
        let rules = Applied::Rules(RulesApplied {
            tick: 0,
            sequence: 1,
            rules: rules.rules().to_vec(),
        });
        let path = Applied::Path(PathApplied {
            tick: 0,
            id: path.fingerprint().max(1),
            waypoints: path.waypoints().copied().collect(),
            resume: None,
        });
        Self {
            format: FORMAT,
            params: Some(params),
            robot_fingerprint: Some(format!("{:016x}", params.fingerprint())),
            ticks,
            digest: format!("{digest:#018x}"),
            cut_short: false,
            events: vec![rules, path],
        }
    }

    /// The recorded robot's parameters (the defaults for a record that carries none).
    pub fn params(&self) -> ControlParams {
        self.params.unwrap_or_default()
    }

    /// True when a path the record ran was tagged with node distances.
    pub fn tagged_near(&self) -> bool {
        self.events.iter().any(|e| match e {
            Applied::Path(p) => p.waypoints.iter().any(|w| w.proximity.is_tagged()),
            Applied::Rules(_) => false,
        })
    }

    /// Runs the record's arrivals through [`Running::apply`] and the core; `visit` sees every
    /// output. Returns the digest of the outputs.
    pub fn replay(&self, mut visit: impl FnMut(&Output)) -> Result<u64, ReplayError> {
        let bad = |index: usize, what: String| ReplayError::Event { index, what };
        let mut running = Running::new(self.params()).map_err(|e| bad(0, e.to_string()))?;
        let mut spare: Box<HostPath> = Box::default();
        let mut digest = Fnv64::new();
        let mut events = self.events.iter().enumerate().peekable();
        for tick in 0..self.ticks {
            let (mut first, mut rules, mut path) = (None, None, None);
            while let Some((index, e)) = events.next_if(|(_, e)| e.tick() == tick) {
                first.get_or_insert(index);
                match e {
                    Applied::Rules(r) => rules = Some((index, r)),
                    Applied::Path(p) => path = Some((index, p)),
                }
            }
            if let Some(first) = first {
                let rules = match rules {
                    Some((index, r)) => Some((
                        r.sequence,
                        RuleSet::new(&r.rules).map_err(|e| bad(index, e.to_string()))?,
                    )),
                    None => None,
                };
                let path = match path {
                    Some((index, p)) => {
                        spare.clear();
                        for w in &p.waypoints {
                            spare.push(*w).map_err(|e| bad(index, e.to_string()))?;
                        }
                        Some((index, p.id, p.resume))
                    }
                    None => None,
                };
                let resume = match path.and_then(|(index, _, r)| Some((index, r?))) {
                    Some((index, r)) => {
                        Some((resumed_pose(&r.at).map_err(|e| bad(index, e))?, r.next))
                    }
                    None => None,
                };
                let path = path.map(|(_, id, _)| (id, &mut spare));
                running
                    .apply(Arrivals {
                        rules,
                        path,
                        resume,
                    })
                    .map_err(|e| bad(first, e.to_string()))?;
            }
            if let Some(o) = running.step() {
                digest.write_output(&o);
                visit(&o);
            }
        }
        Ok(digest.finish())
    }
}
