//! The shipped models answer the same whatever the scene's pose and the demonstration's pace:
//! demonstrations the core made on workpieces no data set used, with drawn rules, inferred as
//! recorded and then moved, rolled and retimed (MODELS.md, "Pose and pace", has the table of
//! many more).

use knack_core::{ControlParams, Rule, RuleSet};
use knack_geometry::{workpiece, Family, Segmenter};
use knack_learning::dataset::draw_rules;
use knack_learning::features::Pace;
use knack_learning::scene::{retimed, ScenePose};
use knack_learning::transfer::samples;
use knack_learning::RuleModel;
use knack_live::host_path;
use knack_live::simulate::simulate_all;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::Path;

fn model(family: Family) -> RuleModel {
    let file =
        Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../../models/{}.onnx", family.name()));
    RuleModel::load(&file).expect("shipped model")
}

/// Invariant: the same classes, and values within 0.02 (velocity factor) and 0.01 rad (tilt)
/// of the answer as recorded, for paces 0.25× and 4× (against a robot that much faster), a
/// wall, a ceiling, a tool rolled about its spray axis, and rotations drawn uniformly from
/// SO(3) with translations up to 20 m, and a recording that starts up to 200 ticks later (the
/// feature steps then fall elsewhere along the path).
#[test]
fn answers_do_not_depend_on_pose_or_pace() {
    let robot = ControlParams::default();
    let mut rng = ChaCha8Rng::seed_from_u64(23);
    let named = ScenePose::named();
    let pick = |name: &str| named.iter().find(|(n, _)| n.starts_with(name)).unwrap().1;
    let mut poses = vec![
        pick("wall (90° about x)"),
        pick("ceiling"),
        pick("tool rolled 90"),
    ];
    poses.extend((0..2).map(|_| ScenePose::uniform(&mut rng)));
    for family in [Family::Lshape, Family::Window] {
        let model = model(family);
        for i in 0..2 {
            let seed = 910_000 + i;
            let truth = draw_rules(&mut ChaCha8Rng::seed_from_u64(seed));
            let part = workpiece(family, seed);
            let path = host_path(&Segmenter::default().tag(&part.path())).unwrap();
            let run = simulate_all(&*path, &RuleSet::new(&truth).unwrap(), robot, None).unwrap();
            let demo = samples(&run, robot.rate_hz);
            let pace = Pace::of(&robot);
            let base = model
                .infer_demonstration(&demo, &part.mesh, pace)
                .unwrap()
                .rules;
            let same = |what: String, got: Vec<Rule>| {
                for (k, tolerance) in [(0, 0.02), (1, 0.01)] {
                    assert_eq!(
                        got[k].target, base[k].target,
                        "{what}: {got:?} against {base:?}"
                    );
                    assert!(
                        (got[k].value - base[k].value).abs() <= tolerance,
                        "{what}: {got:?} against {base:?}"
                    );
                }
            };
            for k in [0.25, 4.0] {
                let faster = pace.faster(k as f32);
                let got = model.infer_demonstration(&retimed(&demo, k), &part.mesh, faster);
                same(
                    format!("{} {i} at pace {k}", family.name()),
                    got.unwrap().rules,
                );
            }
            for (p, pose) in poses.iter().enumerate() {
                let got =
                    model.infer_demonstration(&pose.samples(&demo), &pose.mesh(&part.mesh), pace);
                same(
                    format!("{} {i} in pose {p} {pose:?}", family.name()),
                    got.unwrap().rules,
                );
            }
            // The recording started a tick or two later, up to a spacing along the path.
            for _ in 0..2 {
                let late = rng.random_range(1..200);
                let got = model.infer_demonstration(&demo[late..], &part.mesh, pace);
                same(
                    format!("{} {i} recorded from tick {late}", family.name()),
                    got.unwrap().rules,
                );
            }
        }
    }
}
