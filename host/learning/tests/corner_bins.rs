//! `knack eval`'s corner bins on a real data set and the shipped model.

use knack_geometry::Family;
use knack_learning::corners::{sharpest, SHAPES};
use knack_learning::dataset::{generate, read_split, Spec};
use knack_learning::eval::evaluate;
use knack_learning::infer::RuleModel;
use knack_learning::labels::CORNER;

#[test]
fn every_corner_rule_of_a_demonstration_with_a_corner_is_counted_once() {
    // Invariant: over the four bins, each rule kind counts exactly the corner-targeting rules of
    // the demonstrations that have a corner run, each MAE lies within the errors' range, and a
    // window's demonstrations (right angles and reversals) never land under 60° or in arcs.
    let dir = tempfile::tempdir().unwrap();
    let spec = Spec {
        family: Family::Window,
        count: 30,
        seed: 13,
        demos_per_object: 3,
        recording: Default::default(),
        robot: knack_core::ControlParams::default(),
        vary_robot: false,
    };
    generate(&spec, dir.path(), &|_| {}).unwrap();
    let model = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models/window.onnx");
    let model = RuleModel::load(&model).unwrap();
    for split in ["train", "test"] {
        let data = read_split(dir.path(), split).unwrap();
        let evaluation = evaluate(&model, &data, &|_| {}).unwrap();
        assert_eq!(evaluation.corners.len(), SHAPES.len());
        for k in 0..2 {
            let expected = (0..data.len())
                .filter(|&i| {
                    data.classes[i][k] == CORNER && sharpest(data.features_of(i)).is_some()
                })
                .count();
            let bins = evaluation.corners.iter().map(|b| match k {
                0 => b.velocity_scale,
                _ => b.orientation_offset,
            });
            let counted: usize = bins.clone().map(|b| b.n).sum();
            assert_eq!(counted, expected, "{split}, rule {k}");
            for b in bins {
                assert_eq!(b.mae.is_some(), b.n > 0);
                assert!(b.mae.is_none_or(|m| (0.0..3.0).contains(&m)));
            }
        }
        for b in [&evaluation.corners[0], &evaluation.corners[3]] {
            assert_eq!(
                (b.velocity_scale.n, b.orientation_offset.n),
                (0, 0),
                "{b:?}"
            );
        }
    }
}
