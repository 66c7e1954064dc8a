//! Segmentation against the generator's ground-truth corner labels, on every family.

use knack_geometry::{workpiece, Family, Segmenter};

#[test]
fn segmentation_agrees_with_ground_truth_on_every_family() {
    let segmenter = Segmenter::default();
    for family in Family::ALL {
        let (mut agree, mut total, mut corners) = (0usize, 0usize, 0usize);
        for seed in 0..40 {
            let path = workpiece(family, seed).path();
            let tagged = segmenter.tag(&path);
            for (truth, got) in path.iter().zip(&tagged) {
                agree += usize::from(truth.segment == Some(got.segment));
                corners += usize::from(truth.segment == Some(knack_core::SegmentClass::Corner));
                total += 1;
            }
        }
        let agreement = agree as f64 / total as f64;
        eprintln!(
            "{}: {agreement:.5} agreement over {total} waypoints ({corners} corner)",
            family.name()
        );
        assert!(agreement >= 0.98, "{}: {agreement}", family.name());
    }
}
