//! `knack scenario`: the firmware's built-in scenario, on this host.

use anyhow::{Context, Result};
use knack_core::scenario;
use knack_formats::{output, Destination};

/// Run the built-in firmware scenario on the host.
#[derive(clap::Args)]
pub struct Args {
    /// Print the digest line (and samples) that the firmware prints under QEMU.
    #[arg(long)]
    digest: bool,
}

pub fn run(args: Args) -> Result<()> {
    let mut report = scenario::Report::new();
    let d = scenario::run(|o| report.observe(o)).map_err(|e| anyhow::anyhow!("{e:?}"))?;
    let mut text = String::new();
    report
        .write(d, &mut text)
        .context("formatting the report")?;
    if !args.digest {
        text = format!(
            "scenario: {} ticks at 1 kHz; pass --digest to print its digest\n",
            scenario::TICKS
        );
    }
    Ok(output::write_with(&Destination::Stdout, |w| {
        w.write_all(text.as_bytes())
    })?)
}
