//! The live system's timing, measured one way for both loops, in one run:
//!
//! 1. a bare loop: absolute-deadline sleeps at 1 kHz and nothing else (same clock code, same
//!    real-time settings), for SECONDS;
//! 2. the `knack controller` process at 1 kHz for SECONDS, fed by this process over iceoryx2:
//!    a path, heartbeats, and a rule update every 20-21 ms (at a pseudo-random phase of the tick). The controller reports its wake-up
//!    jitter and each update's publication-to-application latency; this process measures the
//!    round trip (publication to the first telemetry sample carrying the new sequence, by
//!    busy-polling the telemetry subscriber, SCHED_FIFO below the controller, on CPU 0).
//!
//! `live_latency [SECONDS]` (default 60). Needs `target/release/knack` (cargo build --release).

use anyhow::{ensure, Context, Result};
use knack_core::{Proximity, Quat, Rule, RuleKind, RuleSet, SegmentClass, Target, Vec3, Waypoint};
use knack_live::realtime::{now_ns, realtime_setup, RateClock};
use knack_shm::{drain, refresh, send, Bus, Heartbeat, PathChunk, RuleSetMessage};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn main() -> Result<()> {
    let seconds: u64 = std::env::args().nth(1).map_or(Ok(60), |s| s.parse())?;
    let setup = realtime_setup(Some(1), 80);
    println!("real-time setup (bare loop): {}", setup.join("; "));
    let ticks = seconds * 1000;
    let mut clock = RateClock::new(1000);
    for _ in 0..ticks {
        clock.wait();
    }
    let bare = clock.jitter.report();
    // The feeding side busy-polls telemetry: give it a real-time priority below the
    // controller's, on the other CPU, so that background load does not starve it.
    let feeder = realtime_setup(Some(0), 70);
    println!("real-time setup (feeder): {}", feeder.join("; "));

    let exe = std::env::current_exe()?
        .parent()
        .context("bench binary directory")?
        .join("knack");
    let bus_name = format!("bench-{}", std::process::id());
    let bus = Bus::open(&bus_name)?;
    let rules_out = bus.rules_publisher()?;
    let path_out = bus.path_publisher()?;
    let beat_out = bus.heartbeat_publisher()?;
    let telemetry = bus.telemetry_subscriber()?;
    let child = Command::new(&exe)
        .args(["controller", "--cpu", "1", "--service", &bus_name])
        .args(["--ticks", &(ticks + 2000).to_string()])
        .stdout(Stdio::piped())
        .spawn()
        .with_context(|| format!("starting {}", exe.display()))?;
    for chunk in PathChunk::split(1, &loop_path()) {
        send(&path_out, chunk)?;
    }
    let sets = [
        RuleSet::new(&[Rule {
            kind: RuleKind::VelocityScale,
            target: Target::Corner,
            value: 0.5,
            threshold: 0.0,
        }])?,
        RuleSet::new(&[Rule {
            kind: RuleKind::OrientationOffset,
            target: Target::Straight,
            value: 0.3,
            threshold: 0.0,
        }])?,
    ];
    let started = Instant::now();
    let mut round_trips = Vec::new();
    let mut sequence = 0u64;
    let mut beat = 0u64;
    let mut phase = 7u64;
    while started.elapsed() < Duration::from_secs(seconds) {
        refresh(&rules_out)?;
        refresh(&path_out)?;
        beat += 1;
        send(&beat_out, Heartbeat::new(beat, None))?;
        sequence += 1;
        let sent = now_ns();
        send(
            &rules_out,
            RuleSetMessage::new(sequence, &sets[(sequence % 2) as usize], sent),
        )?;
        let mut seen = None;
        let deadline = Instant::now() + Duration::from_millis(50);
        while seen.is_none() && Instant::now() < deadline {
            drain(&telemetry, |t| {
                if seen.is_none() && t.rule_sequence == sequence {
                    seen = Some(now_ns());
                }
            })?;
        }
        if let Some(at) = seen {
            round_trips.push(at.saturating_sub(sent) as f64 / 1000.0);
        }
        // 20 ms plus a pseudo-random part of a tick, so that publications fall at every phase
        // of the controller's period rather than locking onto one.
        phase = phase
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        std::thread::sleep(Duration::from_micros(20_000 + (phase >> 33) % 1000));
    }
    let out = child.wait_with_output()?;
    ensure!(
        out.status.success(),
        "controller exited with {}",
        out.status
    );
    let report: knack_live::controller::Report = serde_json::from_slice(&out.stdout)?;
    println!(
        "real-time setup (controller): {}",
        report.realtime.join("; ")
    );
    let j = &report.jitter;
    println!(
        "wake-up jitter over {seconds} s at 1 kHz (us):   p50    p99  p99.9     max  overruns"
    );
    println!(
        "  bare absolute-sleep loop              {:>6.0} {:>6.0} {:>6.0} {:>7.0} {:>9}",
        bare.p50_us, bare.p99_us, bare.p999_us, bare.max_us, bare.overruns
    );
    println!(
        "  knack controller (shm, telemetry)     {:>6.0} {:>6.0} {:>6.0} {:>7.0} {:>9}",
        j.p50_us, j.p99_us, j.p999_us, j.max_us, j.overruns
    );
    println!(
        "  controller p99 minus bare p99: {:+.0} us",
        j.p99_us - bare.p99_us
    );
    let apply = stats(&report.update_latency_us);
    let rtt = stats(&round_trips);
    println!("rule update, publish -> applied in the loop (us): median {:.0}, p99 {:.0}, max {:.0} ({} updates)", apply.0, apply.1, apply.2, report.update_latency_us.len());
    println!("rule update, publish -> seen in telemetry (us):   median {:.0}, p99 {:.0}, max {:.0} ({} updates)", rtt.0, rtt.1, rtt.2, round_trips.len());
    Ok(())
}

fn stats(v: &[f64]) -> (f64, f64, f64) {
    let mut v = v.to_vec();
    v.sort_by(f64::total_cmp);
    let at = |q: f64| {
        v.get(((v.len() as f64 - 1.0) * q).round() as usize)
            .copied()
            .unwrap_or(f64::NAN)
    };
    (at(0.5), at(0.99), v.last().copied().unwrap_or(f64::NAN))
}

/// A square loop, 0.4 m a side, repeated as strokes: long enough for the run.
fn loop_path() -> Vec<Waypoint> {
    let corners = [(0.0, 0.0), (0.4, 0.0), (0.4, 0.4), (0.0, 0.4), (0.0, 0.0)];
    let mut out = Vec::new();
    for stroke in 0..4u16 {
        for w in corners.windows(2) {
            let ((x0, y0), (x1, y1)) = (w[0], w[1]);
            for i in 0..200 {
                let u = i as f32 / 200.0;
                let near = !(7..=193).contains(&i);
                out.push(Waypoint {
                    position: Vec3::new(x0 + (x1 - x0) * u, y0 + (y1 - y0) * u, 0.15),
                    orientation: Quat::identity(),
                    stroke,
                    segment: if near {
                        SegmentClass::Corner
                    } else {
                        SegmentClass::Straight
                    },
                    proximity: Proximity::NONE,
                });
            }
        }
    }
    out
}
