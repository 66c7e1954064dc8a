//! `knack generate`: a dataset of demonstrations simulated by knack.

use anyhow::Result;
use knack_geometry::Family;
use knack_learning::dataset::{generate, Spec};
use std::path::PathBuf;

/// Generate a dataset: DIR/{train,val,test}.npz (split 80/10/10 by workpiece) and
/// DIR/manifest.json. Byte-identical for any thread count.
#[derive(clap::Args)]
pub struct Args {
    /// Workpiece family: lshape, window, ushape or tshape.
    #[arg(long)]
    family: Family,
    /// Demonstrations in all.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(1..))]
    count: u64,
    /// Seed of the workpieces and rules drawn.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Demonstrations (rule draws) per workpiece; splits are by workpiece.
    #[arg(long, default_value_t = 10, value_name = "N", value_parser = clap::value_parser!(u64).range(1..))]
    demos_per_object: u64,
    /// Dataset folder to write (made if missing; the four files in it are replaced).
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
}

pub fn run(args: Args) -> Result<()> {
    let spec = Spec {
        family: args.family,
        count: args.count as usize,
        seed: args.seed,
        demos_per_object: args.demos_per_object as usize,
    };
    let bar = crate::progress::bar(args.count, "demonstrations");
    let started = std::time::Instant::now();
    let summary = generate(&spec, &args.out, &|n| bar.inc(n))?;
    bar.finish_and_clear();
    eprintln!(
        "generate: {} demonstrations ({} / {} / {}) of {} workpieces in {:.1} s, longest {} steps -> {}",
        args.count,
        summary.samples[0],
        summary.samples[1],
        summary.samples[2],
        summary.objects.iter().sum::<usize>(),
        started.elapsed().as_secs_f64(),
        summary.longest,
        args.out.display()
    );
    Ok(())
}
