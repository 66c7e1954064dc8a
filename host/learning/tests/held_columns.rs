//! A feature column the training split held at one value is held there by the network itself
//! (`knack_train.model.TrajectoryEncoder.hold`): the general models' freeform parts have no
//! crossings, so their `crossing_near` was 1 on every training step, and a T-shape's junction
//! must not move their answers.

use knack_core::{ControlParams, RuleSet};
use knack_geometry::{workpiece, Family, Segmenter};
use knack_learning::dataset::{demonstrate, draw_rules, mesh_skeleton};
use knack_learning::features::{features, Pace, EDGE_NEAR};
use knack_learning::infer::RuleModel;
use knack_live::host_path;
use rand::SeedableRng;

fn model(name: &str) -> RuleModel {
    let file = format!("{}/../../models/{name}.onnx", env!("CARGO_MANIFEST_DIR"));
    RuleModel::load(std::path::Path::new(&file)).unwrap()
}

/// Invariant: on T-shape and window demonstrations with rules drawn as the data sets draw them,
/// the general models give the same classes and values to the bit whether the steps carry
/// their distances to the part's crossings or say there is none near; the window model, which
/// saw crossings, does not (so the check can fail).
#[test]
fn a_column_the_training_never_varied_does_not_move_the_answer() {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(20);
    let models = [
        model("general"),
        model("general_recorded"),
        model("window_proximity"),
    ];
    let mut moved = 0;
    for seed in 0..6u64 {
        let family = [Family::Tshape, Family::Window][seed as usize % 2];
        let part = workpiece(family, 40 + seed);
        let path = host_path(&Segmenter::default().tag(&part.path())).unwrap();
        let rules = RuleSet::new(&draw_rules(&mut rng)).unwrap();
        let demo = demonstrate(&*path, &rules, ControlParams::default())
            .unwrap()
            .samples;
        let pace = Pace::of(&ControlParams::default());
        let near = features(&demo, pace, &mesh_skeleton(&part.mesh));
        assert!(
            near.iter().any(|f| f[EDGE_NEAR + 1] < 0.5),
            "no crossing near"
        );
        let far: Vec<_> = near
            .iter()
            .map(|f| {
                let mut f = *f;
                f[EDGE_NEAR + 1] = 1.0;
                f
            })
            .collect();
        for (i, m) in models.iter().enumerate() {
            let cloud = m.cloud_spec().cloud(&part.mesh, 0);
            let [a, b] = [&near, &far].map(|f| m.infer(f, &cloud).unwrap());
            if i < 2 {
                assert_eq!(a.class_index, b.class_index, "{}", family.name());
                assert_eq!(a.raw_values, b.raw_values, "{}", family.name());
            } else {
                moved += usize::from(a.raw_values != b.raw_values);
            }
        }
    }
    assert!(moved >= 5, "the window model moved on {moved} of 6");
}
