//! Segmentation against the generator's ground truth, per family and freeform shape kind, with
//! Gaussian position noise of 0 to 1 mm on every coordinate: the share of waypoints that get
//! the truth's class outside ±16 mm bands around the truth's class changes (the issue's
//! measure) and over every waypoint. Prints a Markdown table for BENCHMARKS.md.
//!
//! Run: `cargo run --release -p knack-bench --bin segmentation [SEEDS]` (freeform draws;
//! default 300; 40 draws of each rectilinear family).

use knack_geometry::agreement::by_kind;
use knack_geometry::{Family, Segmenter};

const SIGMAS_MM: [f64; 5] = [0.0, 0.05, 0.1, 0.5, 1.0];

fn main() {
    let freeform: u64 = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(300);
    let header: Vec<String> = SIGMAS_MM.iter().map(|s| format!("σ {s} mm")).collect();
    println!("| family / kind | waypoints | {} |", header.join(" | "));
    println!("| --- | ---: |{}", " ---: |".repeat(SIGMAS_MM.len()));
    for family in Family::ALL {
        let seeds = if family == Family::Freeform {
            0..freeform
        } else {
            0..40
        };
        let runs: Vec<_> = SIGMAS_MM
            .iter()
            .map(|s| {
                by_kind(
                    &Segmenter::default(),
                    family,
                    seeds.clone(),
                    s * 1e-3,
                    0.016,
                )
            })
            .collect();
        for (kind, clean) in &runs[0] {
            let cells: Vec<String> = runs
                .iter()
                .map(|r| {
                    let a = r[kind];
                    format!("{:.4} ({:.4})", a.outside(), a.overall())
                })
                .collect();
            let name = if kind == &family.name() {
                kind.to_string()
            } else {
                format!("{family}: {kind}")
            };
            println!("| {name} | {} | {} |", clean.all.1, cells.join(" | "));
        }
    }
    println!("\nEach cell: agreement outside the bands (over every waypoint).");
}
