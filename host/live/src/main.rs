//! `knack-controller`: the fixed-rate controller process. It runs what a host publishes on bus
//! `--service` and prints its report (JSON) on standard output when it stops (SIGINT,
//! SIGTERM or `--ticks`). It links knack-core, knack-shm, knack-formats and knack-live only:
//! no learning, plotting or thread-pool code is mapped, let alone locked, in a real-time
//! process. `knack controller` runs this binary.

use clap::Parser;
use knack_core::ControlParams;
use knack_live::controller::{self, Settings};
use knack_live::record::Recorder;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use std::time::Duration;

/// The fixed-rate controller process: runs what the host publishes on bus `--service`;
/// prints its report (JSON) on exit (SIGINT, SIGTERM or --ticks).
#[derive(Parser)]
#[command(name = "knack-controller", version)]
struct Args {
    /// Robot file (TOML: rate, lookahead, gains, body; presets in robots/) [default: knack's
    /// default robot, 0.04 m/s at 1 kHz].
    #[arg(long, value_name = "ROBOT.toml")]
    robot: Option<PathBuf>,
    /// Bus name shared with the host (1 to 40 of [A-Za-z0-9_-]).
    #[arg(long, value_name = "NAME")]
    service: String,
    /// Stop after this many loop ticks [default: run until SIGINT or SIGTERM].
    #[arg(long, value_name = "N")]
    ticks: Option<u64>,
    /// Flag the host lost after this long without its heartbeat, milliseconds.
    #[arg(long, default_value_t = 200, value_name = "MS")]
    host_timeout_ms: u64,
    /// Pin the loop to this CPU [default: not pinned].
    #[arg(long, value_name = "CPU")]
    cpu: Option<usize>,
    /// SCHED_FIFO priority (1-99), where permitted.
    #[arg(long, default_value_t = 80, value_name = "PRIORITY")]
    priority: u8,
    /// Write the run's MCAP log at exit: the record of what was applied when, for `knack
    /// replay`, and the tool's pose, speed, tilt and segment every tick as ROS 2 messages, for
    /// Foxglove, Rerun or `ros2 bag` (`-`: standard output) [default: none].
    #[arg(long, value_name = "RUN.mcap")]
    record: Option<PathBuf>,
}

fn main() -> ExitCode {
    match run(Args::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("knack-controller: {e}");
            ExitCode::FAILURE
        }
    }
}

fn run(args: Args) -> Result<(), Box<dyn std::error::Error>> {
    let stop = Arc::new(AtomicBool::new(false));
    for signal in [signal_hook::consts::SIGTERM, signal_hook::consts::SIGINT] {
        signal_hook::flag::register(signal, stop.clone())?;
    }
    let params = match &args.robot {
        Some(file) => knack_formats::read_robot(file)?,
        None => ControlParams::default(),
    };
    params
        .validate()
        .map_err(|e| format!("controller parameters: {e}"))?;
    if let Some(file) = &args.robot {
        eprintln!(
            "controller: robot {}: {}",
            file.display(),
            knack_formats::describe_robot(&params)
        );
    }
    let record_file = args
        .record
        .as_deref()
        .map(knack_formats::Destination::of)
        .transpose()?;
    let settings = Settings {
        service: args.service,
        ticks: args.ticks,
        host_timeout: Duration::from_millis(args.host_timeout_ms),
        cpu: args.cpu,
        priority: args.priority,
        params,
    };
    let recorder = Recorder::new(record_file.is_some(), params);
    let (report, recorder) = controller::run(&settings, &stop, recorder)?;
    if let Some(file) = &record_file {
        let record = recorder.to_file();
        let replayed = record.write(file)?;
        if format!("{replayed:#018x}") != record.digest {
            eprintln!(
                "controller: the record's replay (digest {replayed:#018x}) differs from the live run ({}): its tick channels are the replay's",
                record.digest
            );
        }
    }
    let j = &report.jitter;
    eprintln!(
        "controller: {} ticks, jitter p50 {} us p99 {} us p99.9 {} us max {:.0} us, {} overruns, {} rejected{}",
        j.ticks,
        j.p50_us,
        j.p99_us,
        j.p999_us,
        j.max_us,
        j.overruns,
        report.rejected,
        if report.record_cut_short { "; the record was cut short (buffers full)" } else { "" }
    );
    println!("{}", serde_json::to_string_pretty(&report)?);
    Ok(())
}
