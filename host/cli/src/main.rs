//! `knack`: the command line of knack (docs/cli.md). Results go to standard output as JSON or
//! CSV, messages and progress to standard error; every error is said once, on one line.

#![forbid(unsafe_code)]

mod args;
mod commands;
mod plot;
mod progress;

use clap::{Parser, Subcommand};
use commands::*;
use std::process::ExitCode;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

#[derive(Parser)]
#[command(
    name = "knack",
    version,
    about = "Expert execution rules injected into planned paths"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    Simulate(simulate::Args),
    Infer(infer::Args),
    Transfer(transfer::Args),
    Eval(eval::Args),
    Generate(generate::Args),
    Workpiece(workpiece::Args),
    Segment(segment::Args),
    ImportMaskplanner(import_maskplanner::Args),
    Demo(demo::Args),
    Controller(controller::Args),
    Host(host::Args),
    Replay(replay::Args),
    Scenario(scenario::Args),
}

/// A flag that SIGTERM or SIGINT sets (the live processes finish their tick and report).
fn stop_on_signals() -> anyhow::Result<Arc<AtomicBool>> {
    let stop = Arc::new(AtomicBool::new(false));
    for signal in [signal_hook::consts::SIGTERM, signal_hook::consts::SIGINT] {
        signal_hook::flag::register(signal, stop.clone())?;
    }
    Ok(stop)
}

fn main() -> ExitCode {
    let result = match Cli::parse().command {
        Command::Simulate(a) => simulate::run(a),
        Command::Infer(a) => infer::run(a),
        Command::Transfer(a) => transfer::run(a),
        Command::Eval(a) => eval::run(a),
        Command::Generate(a) => generate::run(a),
        Command::Workpiece(a) => workpiece::run(a),
        Command::Segment(a) => segment::run(a),
        Command::ImportMaskplanner(a) => import_maskplanner::run(a),
        Command::Demo(a) => demo::run(a),
        Command::Controller(a) => controller::run(a),
        Command::Host(a) => host::run(a),
        Command::Replay(a) => replay::run(a),
        Command::Scenario(a) => scenario::run(a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        // A reader that went away (`knack eval | head`) ends the command quietly.
        Err(e) if broken_pipe(&e) => ExitCode::from(141),
        Err(e) => {
            eprintln!("knack: {e:#}");
            ExitCode::FAILURE
        }
    }
}

fn broken_pipe(e: &anyhow::Error) -> bool {
    e.chain().any(|cause| {
        let io = match cause.downcast_ref::<knack_formats::FileError>() {
            Some(knack_formats::FileError::Io { error, .. }) => Some(error),
            _ => cause.downcast_ref::<std::io::Error>(),
        };
        io.is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
    })
}
