//! The record as an MCAP file with ROS 2 messages in CDR, which Foxglove, Rerun and `ros2 bag`
//! open without knack, and from which `knack replay` runs the record again.
//!
//! - `/knack/record` (`std_msgs/msg/String`, JSON): the record itself, the one source a replay
//!   reads. A `start` entry (format, robot), each rule set and path at the tick it took effect,
//!   an `end` entry (ticks, digest).
//! - Every core tick, stamped `tick / rate` s and with MCAP sequence number `tick`:
//!   `/tool/pose` (`geometry_msgs/msg/PoseStamped`), `/tool/speed` and `/tool/tilt`
//!   (`std_msgs/msg/Float32`, m/s and rad), `/tool/segment` (`std_msgs/msg/String`:
//!   `straight`, `corner` or `none`).
//! - At each change: `/knack/rules` (`std_msgs/msg/String`, JSON: the rule set in force) and
//!   `/path` (`nav_msgs/msg/Path`: the planned path).
//! - At the end: `/trajectory` (`nav_msgs/msg/Path`: the executed trajectory at 100 Hz).
//!
//! The tick channels are written from the replay of the record through knack-core, which is
//! bit-identical to the live run (its digest is checked): the live loop keeps only what took
//! effect, and allocates nothing per tick.

use crate::record::{Applied, PathApplied, RecordFile, ReplayError, RulesApplied};
use knack_core::{ControlParams, Output, Pose};
use knack_formats::ros2::{self, MessageType};
use knack_formats::{output, Destination, FileError};
use mcap::records::MessageHeader;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::io::Cursor;
use std::path::Path;

/// The topic that carries the record.
pub const RECORD_TOPIC: &str = "/knack/record";
/// The frame every pose is in: the workpiece's, as the path file gives it.
pub const FRAME: &str = "workpiece";
/// Rate of the `/trajectory` message's poses, Hz.
const TRAJECTORY_HZ: u32 = 100;
/// Largest record file read, bytes.
const MAX_BYTES: u64 = 4 << 30;
/// Largest chunk a run log may hold once decompressed, bytes (knack writes 1 MiB chunks, and
/// its largest message, `/trajectory`, is at most [`TRAJECTORY_POSES`] poses).
const MAX_CHUNK: u64 = 64 << 20;
/// Most poses `/trajectory` holds: a longer run is decimated further.
const TRAJECTORY_POSES: u64 = 100_000;

/// One message on [`RECORD_TOPIC`].
#[derive(Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
enum Entry {
    Start {
        format: u32,
        params: ControlParams,
        robot_fingerprint: String,
    },
    Rules(RulesApplied),
    Path(PathApplied),
    End {
        ticks: u64,
        digest: String,
        cut_short: bool,
    },
}

/// The channels of a run log.
struct Channels {
    record: u16,
    pose: u16,
    speed: u16,
    tilt: u16,
    segment: u16,
    rules: u16,
    path: u16,
    trajectory: u16,
}

struct Log {
    writer: mcap::Writer<Cursor<Vec<u8>>>,
    channels: Channels,
    rate: u32,
}

impl Log {
    fn new(rate: u32) -> mcap::McapResult<Self> {
        let mut writer = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Lz4))
            .profile("ros2")
            .library(concat!("knack ", env!("CARGO_PKG_VERSION")))
            .create(Cursor::new(Vec::new()))?;
        let mut channel = |topic: &str, t: MessageType| -> mcap::McapResult<u16> {
            let schema = writer.add_schema(t.name, "ros2msg", t.schema.as_bytes())?;
            writer.add_channel(schema, topic, "cdr", &BTreeMap::new())
        };
        let channels = Channels {
            record: channel(RECORD_TOPIC, ros2::STRING)?,
            pose: channel("/tool/pose", ros2::POSE_STAMPED)?,
            speed: channel("/tool/speed", ros2::FLOAT32)?,
            tilt: channel("/tool/tilt", ros2::FLOAT32)?,
            segment: channel("/tool/segment", ros2::STRING)?,
            rules: channel("/knack/rules", ros2::STRING)?,
            path: channel("/path", ros2::PATH)?,
            trajectory: channel("/trajectory", ros2::PATH)?,
        };
        Ok(Self {
            writer,
            channels,
            rate,
        })
    }

    /// Nanoseconds of core tick `tick`.
    fn ns(&self, tick: u64) -> u64 {
        (u128::from(tick) * 1_000_000_000 / u128::from(self.rate)) as u64
    }

    fn put(&mut self, channel: u16, tick: u64, data: &[u8]) -> mcap::McapResult<()> {
        let time = self.ns(tick);
        let header = MessageHeader {
            channel_id: channel,
            sequence: tick.min(u64::from(u32::MAX)) as u32,
            log_time: time,
            publish_time: time,
        };
        self.writer.write_to_known_channel(&header, data)
    }

    fn entry(&mut self, tick: u64, entry: &Entry) -> mcap::McapResult<()> {
        let text = serde_json::to_string(entry).unwrap_or_default();
        self.put(self.channels.record, tick, &ros2::string(&text))
    }

    /// An event, on the record and on its viewers' channel.
    fn event(&mut self, event: &Applied) -> mcap::McapResult<()> {
        match event {
            Applied::Rules(r) => {
                self.entry(r.tick, &Entry::Rules(r.clone()))?;
                let text = serde_json::to_string(r).unwrap_or_default();
                self.put(self.channels.rules, r.tick, &ros2::string(&text))
            }
            Applied::Path(p) => {
                self.entry(p.tick, &Entry::Path(p.clone()))?;
                let stamp = self.ns(p.tick);
                let poses: Vec<(u64, Pose)> = p
                    .waypoints
                    .iter()
                    .map(|w| {
                        let pose = Pose {
                            position: w.position,
                            orientation: w.orientation,
                        };
                        (stamp, pose)
                    })
                    .collect();
                self.put(
                    self.channels.path,
                    p.tick,
                    &ros2::path(stamp, FRAME, &poses),
                )
            }
        }
    }

    fn tick(&mut self, o: &Output) -> mcap::McapResult<()> {
        let stamp = self.ns(o.tick);
        let c = &self.channels;
        let (pose, speed, tilt, segment) = (c.pose, c.speed, c.tilt, c.segment);
        self.put(pose, o.tick, &ros2::pose_stamped(stamp, FRAME, &o.pose))?;
        self.put(speed, o.tick, &ros2::float32(o.speed))?;
        let axis_tilt = knack_core::angle_between(&o.pose.tool_axis(), &o.reference.tool_axis());
        self.put(tilt, o.tick, &ros2::float32(axis_tilt))?;
        let class = o.segment.map_or("none", |s| s.name());
        self.put(segment, o.tick, &ros2::string(class))
    }
}

/// Writes `record` to `to` as a run log; returns the digest of its replay, which equals the
/// record's when the core is as deterministic as it must be. Written whole or not at all.
pub fn write(record: &RecordFile, to: &Destination) -> Result<u64, ReplayError> {
    let (bytes, digest) = encode(record)?;
    output::write_with(to, |w| w.write_all(&bytes))?;
    Ok(digest)
}

/// The run log's bytes and the digest of the replay they were written from.
pub fn encode(record: &RecordFile) -> Result<(Vec<u8>, u64), ReplayError> {
    let failed = |e: mcap::McapError| ReplayError::Log(e.to_string());
    let params = record.params();
    let mut log = Log::new(params.rate_hz).map_err(failed)?;
    log.entry(
        0,
        &Entry::Start {
            format: record.format,
            params,
            robot_fingerprint: format!("{:016x}", params.fingerprint()),
        },
    )
    .map_err(failed)?;
    let mut events = record.events.iter().peekable();
    let mut trajectory = Vec::new();
    let every = u64::from((params.rate_hz / TRAJECTORY_HZ).max(1))
        .max(record.ticks.div_ceil(TRAJECTORY_POSES));
    let mut error = None;
    let digest = record.replay(|o| {
        if error.is_some() {
            return;
        }
        let mut put = || -> mcap::McapResult<()> {
            while let Some(e) = events.next_if(|e| e.tick() < o.tick) {
                log.event(e)?;
            }
            log.tick(o)
        };
        error = put().err();
        if o.tick % every == 0 || o.done {
            trajectory.push((log.ns(o.tick), o.pose));
        }
    })?;
    if let Some(e) = error {
        return Err(failed(e));
    }
    let end = record.ticks;
    let finish = || -> mcap::McapResult<()> {
        for e in events {
            log.event(e)?;
        }
        let stamp = log.ns(end);
        log.put(
            log.channels.trajectory,
            end,
            &ros2::path(stamp, FRAME, &trajectory),
        )?;
        log.entry(
            end,
            &Entry::End {
                ticks: end,
                digest: record.digest.clone(),
                cut_short: record.cut_short,
            },
        )?;
        log.writer.finish().map(|_| ())
    };
    finish().map_err(failed)?;
    let bytes = log.writer.into_inner().into_inner();
    Ok((bytes, digest))
}

/// Reads the record from a run log: the entries on [`RECORD_TOPIC`], in order. Not checked
/// further here: see [`RecordFile::read`].
pub fn read(file: &Path) -> Result<RecordFile, ReplayError> {
    let bytes = read_capped(file)?;
    let refuse = |what: String| ReplayError::Format {
        file: file.to_path_buf(),
        what,
    };
    if bytes.first() == Some(&b'{') {
        return Err(refuse(
            "a JSON record of knack 0.9 or before; records are MCAP run logs now: record the run again".into(),
        ));
    }
    let mut record = RecordFile::default();
    let (mut started, mut ended) = (false, false);
    let count = messages(&bytes, |topic, tick, data| {
        if topic != RECORD_TOPIC {
            return Ok(());
        }
        let at = |what: String| format!("{RECORD_TOPIC} message at tick {tick}: {what}");
        let text = ros2::read_string(data).map_err(|e| at(e.to_string()))?;
        let entry: Entry = serde_json::from_str(text).map_err(|e| at(e.to_string()))?;
        if ended || started == matches!(entry, Entry::Start { .. }) {
            return Err(at(
                "out of place: a record is one start, its events, one end".into(),
            ));
        }
        match entry {
            Entry::Start {
                format,
                params,
                robot_fingerprint,
            } => {
                (record.format, record.params) = (format, Some(params));
                record.robot_fingerprint = Some(robot_fingerprint);
                started = true;
            }
            Entry::Rules(r) => record.events.push(Applied::Rules(r)),
            Entry::Path(p) => record.events.push(Applied::Path(p)),
            Entry::End {
                ticks,
                digest,
                cut_short,
            } => {
                (record.ticks, record.digest, record.cut_short) = (ticks, digest, cut_short);
                ended = true;
            }
        }
        Ok(())
    })
    .map_err(refuse)?;
    if !ended {
        return Err(refuse(format!(
            "no {RECORD_TOPIC} end entry in {count} messages: the file stops before the record's end"
        )));
    }
    Ok(record)
}

/// Hands `visit` each message of MCAP `bytes` (its topic, sequence number and data) in file
/// order; returns how many there were. Every length is bounded: a record or a chunk over
/// [`MAX_CHUNK`] is refused, and so is a chunk whose CRC does not match before any record in
/// it is believed. (mcap 0.26's `MessageStream` sets no bound: a flipped bit in a chunk made it
/// allocate 7.8 EB and abort.)
fn messages(
    bytes: &[u8],
    mut visit: impl FnMut(&str, u32, &[u8]) -> Result<(), String>,
) -> Result<usize, String> {
    use mcap::records::Record;
    use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};
    let mut reader = LinearReader::new_with_options(
        LinearReaderOptions::default()
            .with_record_length_limit(MAX_CHUNK as usize)
            .with_prevalidate_chunk_crcs(true),
    );
    let (mut rest, mut count) = (bytes, 0usize);
    let mut topics: std::collections::HashMap<u16, String> = Default::default();
    let damaged = |count: usize, e: &dyn std::fmt::Display| {
        format!("a damaged MCAP file after {count} messages (cut short?): {e}")
    };
    while let Some(event) = reader.next_event() {
        match event.map_err(|e| damaged(count, &e))? {
            LinearReadEvent::ReadRequest(need) => {
                let n = need.min(rest.len());
                reader.insert(n).copy_from_slice(&rest[..n]);
                reader.notify_read(n);
                rest = &rest[n..];
            }
            LinearReadEvent::Record { data, opcode } => {
                match mcap::parse_record(opcode, data).map_err(|e| damaged(count, &e))? {
                    Record::Channel(c) => {
                        topics.insert(c.id, c.topic);
                    }
                    Record::Message { header, data } => {
                        let topic = topics.get(&header.channel_id).ok_or_else(|| {
                            damaged(
                                count,
                                &format!("channel {} was never declared", header.channel_id),
                            )
                        })?;
                        visit(topic, header.sequence, &data)?;
                        count += 1;
                    }
                    _ => {}
                }
            }
        }
    }
    Ok(count)
}

fn read_capped(file: &Path) -> Result<Vec<u8>, FileError> {
    use std::io::Read;
    let mut bytes = Vec::new();
    knack_formats::open_regular(file)?
        .take(MAX_BYTES + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| FileError::io(file, e))?;
    if bytes.len() as u64 > MAX_BYTES {
        return Err(FileError::unusable(
            file,
            format!("over {} GiB: not a record knack wrote", MAX_BYTES >> 30),
        ));
    }
    Ok(bytes)
}
