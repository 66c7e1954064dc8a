//! `knack replay`: a controller's record run again offline, checked bit for bit.

use crate::args::{EveryArg, RobotArg};
use anyhow::Result;
use knack_formats::trajectory_csv::{Row, TrajectoryWriter};
use knack_formats::{Destination, Staged};
use knack_live::record::RecordFile;
use std::path::PathBuf;

/// Replay a controller's record offline through knack-core and check it is bit-identical.
#[derive(clap::Args)]
pub struct Args {
    /// The run log `knack controller --record` or `knack simulate --mcap` wrote.
    #[arg(value_name = "RUN.mcap")]
    record: PathBuf,
    /// Trajectory CSV of the replayed run, written only when it is bit-identical (`-`:
    /// standard output) [default: none].
    #[arg(long, value_name = "TRAJ.csv")]
    out: Option<PathBuf>,
    #[command(flatten)]
    every: EveryArg,
    // The replay always runs the robot the record carries; --robot checks that it is this one.
    #[command(flatten)]
    robot: RobotArg,
}

pub fn run(args: Args) -> Result<()> {
    let destination = args.out.as_deref().map(Destination::of).transpose()?;
    let record = RecordFile::read(&args.record)?;
    if args.robot.robot.is_some() {
        let given = args.robot.params("replay")?;
        if let Some(field) = record.params().first_difference(&given) {
            anyhow::bail!(
                "{} was recorded by another robot: {field} differs from the robot file's",
                args.record.display()
            );
        }
    }
    let mut staged = destination.as_ref().map(Staged::create).transpose()?;
    let rate = record.params().rate_hz;
    let csv = staged
        .as_mut()
        .map(|s| TrajectoryWriter::new(s, rate, args.every.every, record.tagged_near()))
        .transpose()?;
    // The trajectory is formatted and written while the replay goes on.
    let (digest, written) = match csv {
        Some(csv) => {
            let (digest, written) = csv.alongside(|rows| record.replay(|o| rows(&Row::from(o))));
            (digest?, Some(written))
        }
        None => (record.replay(|_| {})?, None),
    };
    let digest = format!("{digest:#018x}");
    anyhow::ensure!(
        digest == record.digest,
        "replay digest {digest} differs from the live run's {}",
        record.digest
    );
    if let Some(written) = written {
        written?;
    }
    if let Some(staged) = staged {
        staged.commit()?;
    }
    eprintln!(
        "replay: {} ticks, digest {digest}: bit-identical to the live run{}",
        record.ticks,
        if record.cut_short {
            " (the record stops early: its buffers were full)"
        } else {
            ""
        }
    );
    Ok(())
}
