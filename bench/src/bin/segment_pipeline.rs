//! What `knack segment --path IN --out OUT` does, in one process and timed by stage, on a path of
//! any length: `knack segment` refuses a path longer than the controller holds (16,384
//! waypoints), so paths as long as the Python baseline's (`bench/python/segment.py`, 2,000,000
//! points) are segmented here, by the same library calls: read the path CSV, prepare it
//! (metres, checks, resampling to 2 mm) with the capacity lifted, segment it, write it tagged.
//!
//! `segment_pipeline IN.csv OUT.csv [RUNS]` (default 3) prints each stage's median seconds in the
//! form `segment.py` prints them (`read`, `compute`, `write`, `whole (main)`), for `bench.py`.

use anyhow::{Context, Result};
use knack_formats::{output, path_csv, read_path_csv};
use knack_geometry::{Preparation, Segmenter};
use std::time::Instant;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() -> Result<()> {
    let args: Vec<String> = std::env::args().collect();
    let (Some(input), Some(out)) = (args.get(1), args.get(2)) else {
        anyhow::bail!("usage: segment_pipeline IN.csv OUT.csv [RUNS]");
    };
    let runs: usize = args.get(3).map_or(Ok(3), |s| s.parse())?;
    let (input, out) = (std::path::Path::new(input), std::path::Path::new(out));
    let mut stages = [Vec::new(), Vec::new(), Vec::new(), Vec::new()];
    let mut points = 0;
    for _ in 0..runs.max(1) {
        let start = Instant::now();
        let mut planned = read_path_csv(input)?;
        planned.iter_mut().for_each(|w| w.segment = None);
        let read = start.elapsed().as_secs_f64();
        let preparation = Preparation {
            units: None,
            capacity: usize::MAX,
        };
        let prepared = preparation
            .prepare(planned)
            .with_context(|| input.display().to_string())?;
        let tagged = Segmenter::default().tag(&prepared.waypoints);
        let computed = start.elapsed().as_secs_f64();
        output::write_to(out, |w| path_csv::write_tagged(w, &tagged))?;
        let whole = start.elapsed().as_secs_f64();
        points = tagged.len();
        for (stage, t) in stages
            .iter_mut()
            .zip([read, computed - read, whole - computed, whole])
        {
            stage.push(t);
        }
    }
    eprintln!("segment_pipeline: {points} points, median of {runs} runs");
    for (name, stage) in ["read", "compute", "write", "whole (main)"]
        .into_iter()
        .zip(stages)
    {
        eprintln!("  {name} {:.3} s", median(stage));
    }
    Ok(())
}
