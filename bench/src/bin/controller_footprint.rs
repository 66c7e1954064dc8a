//! What a controller process costs before it does anything: the binary's size, its start time
//! (process start to exit after one tick, median of runs, which includes opening the bus), and
//! the memory it has resident and locked while it runs (VmRSS from /proc/PID/status, and the
//! resident pages locked, `Locked` of /proc/PID/smaps_rollup; VmLck, which also counts address
//! space reserved but never touched, such as a thread's malloc arena, is shown beside them).
//!
//! `controller_footprint [--runs N] -- CMD ARGS... [-- CMD ARGS...]`: each command is a
//! controller invocation without `--service` and `--ticks` (for example
//! `target/release/knack-controller` or `old/knack controller`); both are added here.

use anyhow::{ensure, Context, Result};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn main() -> Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mut runs = 20usize;
    let mut commands: Vec<Vec<String>> = Vec::new();
    let mut it = args.into_iter().peekable();
    while let Some(a) = it.next() {
        match a.as_str() {
            "--runs" => runs = it.next().context("--runs N")?.parse()?,
            "--" => commands.push(Vec::new()),
            other => commands
                .last_mut()
                .context("commands come after --")?
                .push(other.to_string()),
        }
    }
    ensure!(
        !commands.is_empty(),
        "usage: controller_footprint [--runs N] -- CMD ... [-- CMD ...]"
    );
    println!("| controller | binary size | start time (median of {runs}) | VmRSS | locked resident | VmLck |");
    println!("| --- | --- | --- | --- | --- | --- |");
    for (k, cmd) in commands.iter().enumerate() {
        let (program, rest) = cmd.split_first().context("an empty command")?;
        let size = std::fs::metadata(program)?.len();
        let mut starts = Vec::new();
        for run in 0..runs {
            let bus = format!("footprint-{}-{k}-{run}", std::process::id());
            let t = Instant::now();
            let status = Command::new(program)
                .args(rest)
                .args(["--service", &bus, "--ticks", "1"])
                .stdout(Stdio::null())
                .stderr(Stdio::null())
                .status()?;
            ensure!(status.success(), "{cmd:?} failed: {status}");
            starts.push(t.elapsed().as_secs_f64());
        }
        starts.sort_by(f64::total_cmp);
        let bus = format!("footprint-{}-{k}-long", std::process::id());
        let mut child = Command::new(program)
            .args(rest)
            .args(["--service", &bus, "--ticks", "3000"])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()?;
        std::thread::sleep(Duration::from_millis(1500));
        let status = std::fs::read_to_string(format!("/proc/{}/status", child.id()))?
            + &std::fs::read_to_string(format!("/proc/{}/smaps_rollup", child.id()))?;
        child.wait()?;
        let field = |name: &str| {
            status
                .lines()
                .find(|l| l.starts_with(name))
                .map_or("?".to_string(), |l| {
                    l.trim_start_matches(name).trim().to_string()
                })
        };
        println!(
            "| `{}` | {:.1} MB | {:.1} ms | {} | {} | {} |",
            cmd.join(" "),
            size as f64 / 1e6,
            starts[runs / 2] * 1e3,
            field("VmRSS:"),
            field("Locked:"),
            field("VmLck:")
        );
    }
    Ok(())
}
