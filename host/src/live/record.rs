//! The controller's record of what it applied and when, and its offline replay.
//!
//! A record holds every rule set and every path the controller took, each with the core tick
//! at whose start it took effect, the waypoints exactly as they came off the wire (before the
//! core's validation), the tick count and the digest of every output. `knack replay` runs the
//! same events through knack-core offline; determinism means the digests are equal.

use crate::io::{write_atomically, IoError};
use crate::HostPath;
use knack_core::{ControlParams, Controller, Fnv64, Path, RuleSet, Waypoint};
use knack_shm::PathChunk;
use serde::{Deserialize, Serialize};

/// An event as the loop sees it (a path's waypoints come from the chunks given to
/// [`Record::chunk`]).
pub enum Event {
    Rules {
        tick: u64,
        sequence: u64,
        rules: RuleSet,
    },
    Path {
        tick: u64,
        id: u64,
    },
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct RulesApplied {
    pub tick: u64,
    pub sequence: u64,
    pub rules: Vec<knack_core::Rule>,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct PathApplied {
    pub tick: u64,
    pub id: u64,
    /// As received: quaternions not yet renormalised (the path does that, here as live).
    pub waypoints: Vec<Waypoint>,
}

/// One controller run, replayable.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct Record {
    pub format: u32,
    pub params: Option<ControlParams>,
    pub ticks: u64,
    pub digest: String,
    /// In the order applied (rules before a path at the same tick, as the loop does).
    pub events: Vec<Applied>,
    #[serde(skip)]
    enabled: bool,
    #[serde(skip)]
    chunks: Vec<PathChunk>,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum Applied {
    Rules(RulesApplied),
    Path(PathApplied),
}

#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    #[error(transparent)]
    Io(#[from] IoError),
    #[error("{file}: not a controller record: {what}")]
    Format {
        file: std::path::PathBuf,
        what: String,
    },
    #[error("record event {index}: {what}")]
    Event { index: usize, what: String },
}

impl Record {
    /// A record that keeps events when `enabled` (a run without one keeps nothing).
    pub fn new(enabled: bool, params: ControlParams) -> Self {
        Self {
            format: 1,
            params: Some(params),
            enabled,
            ..Self::default()
        }
    }

    /// A path chunk as it was accepted (kept until its path completes or restarts).
    pub fn chunk(&mut self, c: &PathChunk) {
        if self.enabled {
            if c.index == 0 {
                self.chunks.clear();
            }
            self.chunks.push(*c);
        }
    }

    pub fn event(&mut self, e: Event) {
        if !self.enabled {
            return;
        }
        let applied = match e {
            Event::Rules {
                tick,
                sequence,
                rules,
            } => Applied::Rules(RulesApplied {
                tick,
                sequence,
                rules: rules.rules().to_vec(),
            }),
            Event::Path { tick, id } => Applied::Path(PathApplied {
                tick,
                id,
                waypoints: self
                    .chunks
                    .drain(..)
                    .flat_map(|c| {
                        let n = c.count as usize;
                        (0..n).filter_map(move |k| {
                            c.waypoints.get(k).and_then(|w| w.waypoint(k).ok())
                        })
                    })
                    .collect(),
            }),
        };
        self.events.push(applied);
    }

    pub fn finish(&mut self, ticks: u64, digest: u64) {
        self.ticks = ticks;
        self.digest = format!("{digest:#018x}");
    }

    pub fn write(&self, file: &std::path::Path) -> Result<(), IoError> {
        let text = serde_json::to_string(self).unwrap_or_default();
        write_atomically(file, |w| w.write_all(text.as_bytes()))
    }

    pub fn read(file: &std::path::Path) -> Result<Self, ReplayError> {
        let r: Record = crate::io::read_json(file)?;
        if r.format != 1 {
            return Err(ReplayError::Format {
                file: file.to_path_buf(),
                what: format!("format {}, expected 1", r.format),
            });
        }
        Ok(r)
    }

    /// Runs the record's events through knack-core; `visit` sees every output. Returns the
    /// digest of the outputs.
    pub fn replay(&self, mut visit: impl FnMut(&knack_core::Output)) -> Result<u64, ReplayError> {
        let params = self.params.unwrap_or_default();
        let mut path: Box<HostPath> = Box::default();
        let mut rules = RuleSet::empty();
        let mut controller: Option<Controller> = None;
        let mut digest = Fnv64::new();
        let mut events = self.events.iter().enumerate().peekable();
        for tick in 0..self.ticks {
            while let Some((index, e)) = events.next_if(|(_, e)| e.tick() == tick) {
                let bad = |what: String| ReplayError::Event { index, what };
                match e {
                    Applied::Rules(r) => {
                        rules = RuleSet::new(&r.rules).map_err(|e| bad(e.to_string()))?
                    }
                    Applied::Path(p) => {
                        *path = Path::from_waypoints(p.waypoints.iter().copied())
                            .map_err(|e| bad(e.to_string()))?;
                        if controller.is_none() {
                            controller = Some(
                                Controller::at_start(params, &path)
                                    .map_err(|e| bad(e.to_string()))?,
                            );
                        }
                    }
                }
            }
            let Some(c) = controller.as_mut() else {
                continue;
            };
            let o = c.step(&path, &rules);
            digest.write_output(&o);
            visit(&o);
        }
        Ok(digest.finish())
    }
}

impl Applied {
    fn tick(&self) -> u64 {
        match self {
            Applied::Rules(r) => r.tick,
            Applied::Path(p) => p.tick,
        }
    }
}
