//! `knack controller`: runs the lean controller binary, `knack-controller`, found beside this
//! one. The real-time process maps no learning, plotting or thread-pool code.

use anyhow::{Context, Result};
use std::ffi::OsString;
use std::os::unix::process::CommandExt;
use std::path::PathBuf;

/// The fixed-rate controller process (runs `knack-controller` with these arguments; see
/// `knack controller --help`).
#[derive(clap::Args)]
#[command(disable_help_flag = true)]
pub struct Args {
    /// Arguments for knack-controller (--service NAME, --robot FILE, --ticks N,
    /// --host-timeout-ms MS, --cpu CPU, --priority P, --record RUN.mcap, --help).
    #[arg(
        trailing_var_arg = true,
        allow_hyphen_values = true,
        value_name = "ARGS"
    )]
    args: Vec<OsString>,
}

/// The `knack-controller` executable beside the running `knack`.
pub fn binary() -> Result<PathBuf> {
    let exe = std::env::current_exe().context("finding the knack executable")?;
    let lean = exe.with_file_name("knack-controller");
    anyhow::ensure!(
        lean.is_file(),
        "{} is missing: knack controller runs the lean controller binary beside knack \
         (build it with `cargo build --release -p knack-live`)",
        lean.display()
    );
    Ok(lean)
}

pub fn run(args: Args) -> Result<()> {
    let lean = binary()?;
    let error = std::process::Command::new(&lean).args(&args.args).exec();
    Err(error).with_context(|| format!("running {}", lean.display()))
}
