//! Dataset generation wall time: the paper's full L-shape set (10,000 demonstrations), or as
//! many of another family, through `knack_learning::dataset::generate`, on every core rayon
//! finds.
//!
//! `cargo run --release -p knack-bench --bin generate_time -- [COUNT] [FAMILY]`

use knack_geometry::Family;
use knack_learning::dataset::{generate, Spec};
use std::time::Instant;

fn main() -> anyhow::Result<()> {
    let count: usize = std::env::args().nth(1).map_or(Ok(10_000), |s| s.parse())?;
    let family: Family = std::env::args()
        .nth(2)
        .map_or(Ok(Family::Lshape), |s| s.parse())
        .map_err(anyhow::Error::msg)?;
    let dir = std::env::temp_dir().join(format!("knack-generate-time-{}", std::process::id()));
    let spec = Spec {
        family,
        count,
        seed: 7,
        demos_per_object: 10,
        recording: Default::default(),
        robot: knack_core::ControlParams::default(),
        vary_robot: false,
    };
    let started = Instant::now();
    let summary = generate(&spec, &dir, &|_| {})?;
    let seconds = started.elapsed().as_secs_f64();
    std::fs::remove_dir_all(&dir)?;
    println!(
        "{{\"family\": \"{family}\", \"demonstrations\": {count}, \"threads\": {}, \"seconds\": {seconds:.2}, \"steps\": {}}}",
        rayon::current_num_threads(),
        summary.steps.iter().sum::<usize>()
    );
    Ok(())
}
