//! Trajectory CSV: `t,x,y,z,qw,qx,qy,qz,vx,vy,vz,speed,segment,stroke`, one row per sample:
//! seconds, metres, quaternion w-first, m/s, the segment class at the lookahead (`straight`,
//! `corner`, or `none` in transit and when done), the stroke id; for a path tagged with node
//! distances, then `edge_distance,crossing_distance`: the distances the proximity rules read
//! at that tick, metres (`inf`: none, and in transit).
//!
//! A demonstration is read from any CSV whose first columns are `t,x,y,z,qw,qx,qy,qz`
//! (knack's own trajectory CSV qualifies; further columns are ignored).

use crate::text::{fields, quoted, Cells, Columns, Line, Seconds};
use crate::FileError;
use knack_core::{Output, Proximity, Quat, SegmentClass, Vec3, UNIT_QUATERNION_TOLERANCE};
use nalgebra::Quaternion;
use std::io::Write;
use std::path::Path;

/// The trajectory CSV's header.
pub const TRAJECTORY_HEADER: &str = "t,x,y,z,qw,qx,qy,qz,vx,vy,vz,speed,segment,stroke";

/// The columns a demonstration must start with.
const DEMONSTRATION_COLUMNS: [&str; 8] = ["t", "x", "y", "z", "qw", "qx", "qy", "qz"];

/// One trajectory sample: time, position, orientation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample {
    /// Seconds.
    pub t: f64,
    /// Metres.
    pub position: Vec3,
    pub orientation: Quat,
}

/// Reads a demonstration: at least 3 samples, time increasing, unit quaternions. A row that
/// repeats the one before it exactly (time and pose, as some loggers write while nothing
/// moves) says nothing new and is dropped; a repeated time with another pose is an error.
pub fn read_trajectory_csv(file: &Path) -> Result<Vec<Sample>, FileError> {
    let header = |header: &[u8]| {
        if fields(header, b',')
            .take(DEMONSTRATION_COLUMNS.len())
            .eq(DEMONSTRATION_COLUMNS.iter().map(|c| c.as_bytes()))
        {
            return Ok(());
        }
        Err(FileError::invalid(
            file,
            1,
            match header.trim_ascii() {
                [] => format!(
                    "the file is empty or its first line is blank; the header must start with {}",
                    DEMONSTRATION_COLUMNS.join(",")
                ),
                found => format!(
                    "header must start with {} (lower case, comma-separated), found {}",
                    DEMONSTRATION_COLUMNS.join(","),
                    crate::text::quoted(found)
                ),
            },
        ))
    };
    let samples = crate::text::read_rows(file, header, |(), lines, rows| {
        samples_of(file, lines, rows)
    })?;
    let samples = across_seams(file, samples)?;
    if samples.len() < 3 {
        return Err(FileError::unusable(file, "fewer than 3 samples"));
    }
    Ok(samples)
}

/// The samples of pieces read on different cores, checked and repeats dropped across their
/// seams as within them, in place. A time that does not increase can only be at a seam here,
/// where no line number is at hand: the file is read again on one core to name the line.
fn across_seams(file: &Path, mut samples: Vec<Sample>) -> Result<Vec<Sample>, FileError> {
    samples.dedup();
    if samples.windows(2).all(|w| w[0].t < w[1].t) {
        return Ok(samples);
    }
    let text = crate::text::read_regular(file)?;
    let mut lines = crate::text::lines_of(&text).skip(1);
    Err(samples_of(file, &mut lines, &mut Vec::new())
        .err()
        .unwrap_or_else(|| FileError::unusable(file, "time must increase")))
}

/// Appends the samples of a demonstration's lines to `rows`, exact repeats (of the sample
/// before, the last of `rows` for the first line) dropped; the first bad line named.
fn samples_of(
    file: &Path,
    lines: &mut dyn Iterator<Item = (u64, &[u8])>,
    rows: &mut Vec<Sample>,
) -> Result<(), FileError> {
    for (number, line) in lines {
        if line.trim_ascii().is_empty() {
            continue;
        }
        let invalid = |what: String| FileError::invalid(file, number, what);
        let v = finite_columns(line, b',', DEMONSTRATION_COLUMNS).map_err(invalid)?;
        let q = Quaternion::new(v[4], v[5], v[6], v[7]).cast::<f32>();
        let norm = q.norm();
        if (norm - 1.0).abs() > UNIT_QUATERNION_TOLERANCE {
            return Err(invalid(format!(
                "columns 5-8: quaternion norm {norm} is not 1 (within {UNIT_QUATERNION_TOLERANCE})"
            )));
        }
        let position = Vec3::new(v[1] as f32, v[2] as f32, v[3] as f32);
        if let Some(k) = position.iter().position(|x| !x.is_finite()) {
            return Err(invalid(format!(
                "column {} ({}): {:e} is beyond single precision (±3.4e38)",
                k + 2,
                DEMONSTRATION_COLUMNS[k + 1],
                v[k + 1]
            )));
        }
        let sample = Sample {
            t: v[0],
            position,
            orientation: Quat::new_unchecked(q / norm),
        };
        if follows(rows.last(), &sample).map_err(invalid)? {
            rows.push(sample);
        }
    }
    Ok(())
}

/// Whether `sample` is kept after `before`: not when it repeats it exactly, an error when its
/// time does not increase otherwise.
fn follows(before: Option<&Sample>, sample: &Sample) -> Result<bool, String> {
    match before {
        Some(before) if before == sample => Ok(false),
        Some(before) if sample.t <= before.t => Err(format!(
            "column 1 (t): time must increase: {} after {} (only a row that repeats the one before it exactly may repeat its time)",
            sample.t, before.t
        )),
        _ => Ok(true),
    }
}

/// The first `N` fields of `line` as finite numbers; the first that is not is named by its
/// column.
pub fn finite_columns<const N: usize>(
    line: &[u8],
    delimiter: u8,
    names: [&str; N],
) -> Result<[f64; N], String> {
    let mut values = [0f64; N];
    let mut cells = Cells::new(line, delimiter);
    for (k, (slot, name)) in values.iter_mut().zip(names).enumerate() {
        let bad = |cell: &[u8]| {
            format!(
                "column {} ({name}): expected a finite number, found {}",
                k + 1,
                quoted(cell)
            )
        };
        *slot = match cells.f64() {
            Some(Ok(x)) if x.is_finite() => x,
            Some(Ok(_)) => return Err(bad(fields(line, delimiter).nth(k).unwrap_or_default())),
            Some(Err(cell)) => return Err(bad(cell)),
            None => return Err(bad(b"")),
        };
    }
    Ok(values)
}

/// One trajectory row.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Row {
    /// Controller ticks since the run began; the time column is `tick / rate_hz`.
    pub tick: u64,
    pub position: [f32; 3],
    /// (w, x, y, z).
    pub orientation: [f32; 4],
    pub velocity: [f32; 3],
    pub speed: f32,
    /// `None` in transit and when done.
    pub segment: Option<SegmentClass>,
    pub stroke: u32,
    /// The node distances read at this tick (written only by a writer made `with_distances`).
    pub proximity: Proximity,
}

impl From<&Output> for Row {
    fn from(o: &Output) -> Self {
        let (p, q, v) = (
            &o.pose.position,
            o.pose.orientation.quaternion(),
            &o.velocity,
        );
        Row {
            tick: o.tick,
            position: [p.x, p.y, p.z],
            orientation: [q.w, q.i, q.j, q.k],
            velocity: [v.x, v.y, v.z],
            speed: o.speed,
            segment: o.segment,
            stroke: u32::from(o.stroke),
            proximity: o.proximity,
        }
    }
}

/// Writes a trajectory CSV row by row, memory bounded by a block of rows, formatted on every
/// core. With `every` N, only every Nth row is kept, and the last row always is.
pub struct TrajectoryWriter<W: Write> {
    out: W,
    rate_hz: u32,
    every: u64,
    distances: bool,
    seen: u64,
    pending: Option<Row>,
    block: Vec<Row>,
    formatter: crate::text::Formatter,
}

impl<W: Write> TrajectoryWriter<W> {
    /// Writes the header. `rate_hz` turns ticks into seconds; `every` is at least 1; with
    /// `distances` (the path run was tagged with node distances) the two distance columns
    /// follow.
    pub fn new(mut out: W, rate_hz: u32, every: u64, distances: bool) -> std::io::Result<Self> {
        if distances {
            writeln!(out, "{TRAJECTORY_HEADER},edge_distance,crossing_distance")?;
        } else {
            writeln!(out, "{TRAJECTORY_HEADER}")?;
        }
        Ok(Self {
            out,
            rate_hz,
            every: every.max(1),
            distances,
            seen: 0,
            pending: None,
            block: Vec::with_capacity(crate::text::BLOCK),
            formatter: crate::text::Formatter::default(),
        })
    }

    /// Takes the next row.
    pub fn row(&mut self, row: &Row) -> std::io::Result<()> {
        let keep = self.seen.is_multiple_of(self.every);
        self.seen += 1;
        if keep {
            self.pending = None;
            self.block.push(*row);
            if self.block.len() >= self.block.capacity() {
                self.flush_block()?;
            }
        } else {
            self.pending = Some(*row);
        }
        Ok(())
    }

    /// Takes the next rows: [`TrajectoryWriter::row`] of each.
    fn rows(&mut self, rows: &[Row]) -> std::io::Result<()> {
        if self.every > 1 || !self.block.is_empty() {
            return rows.iter().try_for_each(|r| self.row(r));
        }
        // Every row is kept and none is waiting: they are written as they are.
        self.seen += rows.len() as u64;
        Self::format(
            &mut self.formatter,
            &mut self.out,
            rows,
            self.rate_hz,
            self.distances,
        )
    }

    fn flush_block(&mut self) -> std::io::Result<()> {
        let (out, block) = (&mut self.out, &self.block);
        Self::format(
            &mut self.formatter,
            out,
            block,
            self.rate_hz,
            self.distances,
        )?;
        self.block.clear();
        Ok(())
    }

    fn format(
        formatter: &mut crate::text::Formatter,
        out: &mut W,
        rows: &[Row],
        rate_hz: u32,
        distances: bool,
    ) -> std::io::Result<()> {
        let seconds = Seconds::at(rate_hz);
        formatter.write(out, rows, |piece, out| {
            let (mut columns, mut near) = (Columns::<12>::default(), Columns::<2>::default());
            for r in piece {
                let mut line = out.line();
                push_row(&mut columns, &mut line, r, &seconds);
                if distances {
                    crate::path_csv::push_distances(&mut near, &mut line, &r.proximity);
                }
                line.push(b'\n');
            }
        })
    }

    /// Writes the last row if it was skipped, flushes, and hands back the writer.
    pub fn finish(mut self) -> std::io::Result<W> {
        if let Some(last) = self.pending.take() {
            self.block.push(last);
        }
        self.flush_block()?;
        self.out.flush()?;
        Ok(self.out)
    }
}

impl<W: Write + Send> TrajectoryWriter<W> {
    /// Runs `produce`, which hands its rows to the sink it is given, while the rows are
    /// formatted and written on other threads a block at a time: a simulation goes on while the
    /// block before is written. Memory stays bounded by a few blocks. The bytes are the ones
    /// [`TrajectoryWriter::row`] and [`TrajectoryWriter::finish`] write. Gives what `produce`
    /// returned, and the writer handed back by `finish` (or the first write error, after which
    /// rows are dropped).
    pub fn alongside<R>(
        self,
        produce: impl FnOnce(&mut dyn FnMut(&Row)) -> R,
    ) -> (R, std::io::Result<W>) {
        let block_rows = self.block.capacity();
        let (blocks, received) = std::sync::mpsc::sync_channel::<Vec<Row>>(1);
        std::thread::scope(|scope| {
            let writing = scope.spawn(move || {
                let mut writer = self;
                for block in received {
                    writer.rows(&block)?;
                }
                writer.finish()
            });
            let (mut block, mut open) = (Vec::with_capacity(block_rows), true);
            let produced = produce(&mut |row: &Row| {
                block.push(*row);
                if block.len() == block_rows {
                    let full = std::mem::replace(&mut block, Vec::with_capacity(block_rows));
                    // A closed channel means the writer failed: its error comes from the join.
                    open = open && blocks.send(full).is_ok();
                }
            });
            if open {
                // Refused only if the writer failed, whose error comes from the join.
                let _ = blocks.send(block);
            }
            drop(blocks);
            let written = writing.join().unwrap_or_else(|_| {
                Err(std::io::Error::other(
                    "the trajectory writer's thread panicked",
                ))
            });
            (produced, written)
        })
    }
}

#[inline(always)]
fn push_row(columns: &mut Columns<12>, line: &mut Line, r: &Row, seconds: &Seconds) {
    seconds.push(line, r.tick);
    let ([x, y, z], [w, i, j, k], [vx, vy, vz]) = (r.position, r.orientation, r.velocity);
    // An array of fixed length, which the compiler unrolls (a chain of iterators it does not).
    for (c, v) in [x, y, z, w, i, j, k, vx, vy, vz, r.speed]
        .into_iter()
        .enumerate()
    {
        line.push(b',');
        columns.push_f32(c, line, v);
    }
    line.push(b',');
    line.push_short(r.segment.map_or("none", SegmentClass::name).as_bytes());
    line.push(b',');
    line.push_u64(u64::from(r.stroke));
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_coordinate_beyond_single_precision_is_refused_by_column() {
        // Found by the trajectory_csv fuzz target: 3e88 is a finite f64 and an infinite f32.
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("t.csv");
        let rows = "0,0,0,0,1,0,0,0\n0.1,0,3e88,0,1,0,0,0\n0.2,0,0,0,1,0,0,0\n";
        std::fs::write(&file, format!("t,x,y,z,qw,qx,qy,qz\n{rows}")).unwrap();
        let err = read_trajectory_csv(&file).unwrap_err().to_string();
        assert!(
            err.contains(":3: column 3 (y): 3e88 is beyond single precision"),
            "{err}"
        );
    }

    #[test]
    fn a_row_repeated_exactly_is_dropped_and_a_repeated_time_with_another_pose_is_refused() {
        // Invariant: exact repeats, within a piece and across the seams of a file read in
        // pieces on every core, leave the samples of the file without them; a repeated time
        // whose pose differs is refused by its line.
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("t.csv");
        let row = |i: usize| format!("{},{},0,0.1,1,0,0,0\n", i as f64 * 0.01, i as f64 * 1e-4);
        let rows = 200_000; // over the size read in pieces
        let once: String = (0..rows).map(row).collect();
        let twice: String = (0..rows).map(|i| row(i).repeat(1 + i % 2)).collect();
        std::fs::write(&file, format!("t,x,y,z,qw,qx,qy,qz\n{once}")).unwrap();
        let expected = read_trajectory_csv(&file).unwrap();
        std::fs::write(&file, format!("t,x,y,z,qw,qx,qy,qz\n{twice}")).unwrap();
        assert_eq!(read_trajectory_csv(&file).unwrap(), expected);
        let moved =
            "0,0,0,0,1,0,0,0\n0.1,0,0,0,1,0,0,0\n0.1,0.001,0,0,1,0,0,0\n0.2,0,0,0,1,0,0,0\n";
        std::fs::write(&file, format!("t,x,y,z,qw,qx,qy,qz\n{moved}")).unwrap();
        let err = read_trajectory_csv(&file).unwrap_err().to_string();
        assert!(
            err.contains(":4: column 1 (t): time must increase: 0.1 after 0.1"),
            "{err}"
        );
    }

    #[test]
    fn a_time_that_goes_back_at_a_seam_is_named_by_its_line() {
        // Invariant: the check across the seams of pieces read on different cores drops exact
        // repeats there and names the line of a time that does not increase, as the check
        // within a piece does (here given the rows unchecked, as if every line were a seam).
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("t.csv");
        let times = [0.0, 0.1, 0.1, 0.2, 0.15, 0.3];
        let rows: String = times
            .iter()
            .enumerate()
            .map(|(i, t)| format!("{t},{},0,0,1,0,0,0\n", if i == 2 { 0.1 } else { *t }))
            .collect();
        std::fs::write(&file, format!("t,x,y,z,qw,qx,qy,qz\n{rows}")).unwrap();
        let sample = |t: f64, x: f32| Sample {
            t,
            position: Vec3::new(x, 0.0, 0.0),
            orientation: Quat::identity(),
        };
        let unchecked: Vec<Sample> = times
            .iter()
            .enumerate()
            .map(|(i, &t)| sample(t, if i == 2 { 0.1 } else { t as f32 }))
            .collect();
        let kept = across_seams(&file, unchecked[..4].to_vec()).unwrap();
        assert_eq!(kept.len(), 3, "the exact repeat of 0.1 is dropped");
        let err = across_seams(&file, unchecked).unwrap_err().to_string();
        assert!(
            err.contains(":6: column 1 (t): time must increase: 0.15 after 0.2"),
            "{err}"
        );
    }

    #[test]
    fn rows_are_decimated_keeping_the_last_and_read_back() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("t.csv");
        crate::output::write_to(&file, |w| {
            let mut t = TrajectoryWriter::new(w, 1000, 10, false)?;
            for tick in 0..=95u64 {
                t.row(&Row {
                    tick,
                    position: [tick as f32 * 4e-5, 0.0, 0.15],
                    orientation: [0.0, 1.0, 0.0, 0.0],
                    velocity: [0.04, 0.0, 0.0],
                    speed: 0.04,
                    segment: Some(SegmentClass::Straight),
                    stroke: 0,
                    proximity: Proximity::NONE,
                })?;
            }
            t.finish().map(drop)
        })
        .unwrap();
        let samples = read_trajectory_csv(&file).unwrap();
        let times: Vec<f64> = samples.iter().map(|s| s.t).collect();
        assert_eq!(times.len(), 11);
        assert_eq!(times[1], 0.01);
        assert_eq!(*times.last().unwrap(), 0.095, "the last row is kept");
        let text = std::fs::read_to_string(&file).unwrap();
        assert!(text.starts_with(TRAJECTORY_HEADER));
        assert!(text
            .lines()
            .nth(1)
            .unwrap()
            .starts_with("0,0,0,0.15,0,1,0,0,0.04,"));
    }

    /// A row of a run that changes every tick, as a simulation's does.
    fn moving(tick: u64) -> Row {
        let x = tick as f32 * 3.7e-5;
        Row {
            tick,
            position: [x, x.sin() * 0.01, 0.15],
            orientation: [0.0, 1.0, (x * 0.1).sin(), 0.0],
            velocity: [0.04, x.cos() * 1e-3, 0.0],
            speed: 0.04 + x * 1e-4,
            segment: [None, Some(SegmentClass::Straight)][(tick / 1000 % 2) as usize],
            stroke: (tick / 50_000) as u32,
            proximity: Proximity::NONE,
        }
    }

    /// Invariant: rows handed over while they are produced (blocks written on other threads)
    /// give the bytes that row-by-row writing gives, for any decimation and for counts off a
    /// block's edge; and a failing writer's error comes back, with what was produced.
    #[test]
    fn rows_written_alongside_are_the_rows_written_one_by_one() {
        for (count, every) in [
            (0u64, 1u64),
            (1, 1),
            (65_535, 1),
            (65_536, 1),
            (200_001, 1),
            (200_001, 7),
        ] {
            let mut plain = TrajectoryWriter::new(Vec::new(), 1000, every, false).unwrap();
            for tick in 0..count {
                plain.row(&moving(tick)).unwrap();
            }
            let plain = plain.finish().unwrap();
            let writer = TrajectoryWriter::new(Vec::new(), 1000, every, false).unwrap();
            let (produced, alongside) = writer.alongside(|rows| {
                (0..count).for_each(|tick| rows(&moving(tick)));
                count
            });
            assert_eq!(produced, count);
            assert!(alongside.unwrap() == plain, "{count} rows, every {every}");
        }
        /// Takes `room` bytes, then fails.
        struct Full(usize);
        impl Write for Full {
            fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
                if b.len() > self.0 {
                    return Err(std::io::Error::other("no space left"));
                }
                self.0 -= b.len();
                Ok(b.len())
            }
            fn flush(&mut self) -> std::io::Result<()> {
                Ok(())
            }
        }
        let writer = TrajectoryWriter::new(Full(1 << 20), 1000, 1, false).unwrap();
        let (produced, written) = writer.alongside(|rows| {
            (0..300_000).for_each(|tick| rows(&moving(tick)));
            "done"
        });
        assert_eq!(produced, "done");
        assert_eq!(
            written.err().map(|e| e.to_string()).as_deref(),
            Some("no space left")
        );
    }
}
