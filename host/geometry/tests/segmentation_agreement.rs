//! Segmentation against the generator's ground truth (the definition of a corner applied
//! exactly to the clean path), on every family and every freeform shape kind, clean and with
//! position noise. `cargo run --release -p knack-bench --bin segmentation` tabulates the same.

use knack_geometry::agreement::by_kind;
use knack_geometry::workpiece::freeform::KINDS;
use knack_geometry::{Family, Segmenter};

/// Waypoints within this much arc length of a class change of the truth are not counted.
const BAND: f64 = 0.016;

fn seeds(family: Family, freeform: u64) -> std::ops::Range<u64> {
    if family == Family::Freeform {
        0..freeform
    } else {
        0..40
    }
}

#[test]
fn clean_paths_agree_on_98_percent_outside_the_bands_for_every_shape_kind() {
    // Invariant: on every family, and on each freeform kind on its own, at least 98 % of the
    // waypoints farther than 16 mm from a class change get the truth's class.
    let mut seen = Vec::new();
    for family in Family::ALL {
        let found = by_kind(&Segmenter::default(), family, seeds(family, 300), 0.0, BAND);
        for (kind, a) in found {
            eprintln!(
                "{family} {kind}: {:.5} of {}",
                a.outside(),
                a.outside_bands.1
            );
            assert!(a.outside() >= 0.98, "{family} {kind}: {}", a.outside());
            seen.push(kind);
        }
    }
    for kind in KINDS {
        assert!(seen.contains(&kind), "no {kind} strokes drawn");
    }
}

#[test]
fn clean_rectilinear_paths_agree_on_every_waypoint() {
    // Invariant: with no band excluded, the right-angle families agree on 98 % or more (the
    // residual segmentation this one replaced: 0.9935 / 0.9981 / 0.9925 / 0.9949).
    for family in [
        Family::Lshape,
        Family::Window,
        Family::Ushape,
        Family::Tshape,
    ] {
        let found = by_kind(&Segmenter::default(), family, 0..40, 0.0, BAND);
        let a = found[family.name()];
        eprintln!(
            "{family}: {:.5} over all {} waypoints",
            a.overall(),
            a.all.1
        );
        assert!(a.overall() >= 0.98, "{family}: {}", a.overall());
    }
}

#[test]
fn noisy_paths_agree_on_95_percent_outside_the_bands() {
    // Invariant: with Gaussian noise of 0.1, 0.5 and 1 mm on every coordinate, every family
    // and every freeform kind keeps 95 % agreement outside the bands.
    for sigma in [1e-4, 5e-4, 1e-3] {
        for family in Family::ALL {
            let found = by_kind(
                &Segmenter::default(),
                family,
                seeds(family, 150),
                sigma,
                BAND,
            );
            for (kind, a) in found {
                eprintln!("σ {sigma}: {family} {kind}: {:.5}", a.outside());
                assert!(
                    a.outside() >= 0.95,
                    "σ {sigma}: {family} {kind}: {}",
                    a.outside()
                );
            }
        }
    }
}
