//! The features do not depend on the scene's pose or on the demonstration's pace: drawn
//! demonstrations on freeform workpieces (any turn, arcs, cylinders, bent sheets) and on every
//! named family, by the core, with drawn rules.

use knack_core::{ControlParams, RuleSet};
use knack_geometry::{workpiece, Family, Segmenter};
use knack_learning::dataset::{demonstrate, draw_rules, mesh_skeleton};
use knack_learning::features::{features, Pace, CORNER_FLAG, FEATURES, FEATURE_NAMES};
use knack_learning::scene::{retimed, ScenePose};
use knack_live::host_path;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// Resampled demonstrations with their rules drawn from `seed`, each with its workpiece's mesh.
fn demonstrations(seed: u64) -> Vec<(Vec<knack_formats::Sample>, knack_formats::Mesh)> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let families = [
        Family::Freeform,
        Family::Freeform,
        Family::Lshape,
        Family::Window,
    ];
    families
        .iter()
        .enumerate()
        .map(|(i, &family)| {
            let part = workpiece(family, seed * 10 + i as u64);
            let path = host_path(&Segmenter::default().tag(&part.path())).unwrap();
            let rules = RuleSet::new(&draw_rules(&mut rng)).unwrap();
            let demo = demonstrate(&*path, &rules, ControlParams::default())
                .unwrap()
                .samples;
            (demo, part.mesh)
        })
        .collect()
}

/// Largest difference per column between two feature sequences of one length, and how many
/// steps' corner flags differ.
fn differences(a: &[[f32; FEATURES]], b: &[[f32; FEATURES]]) -> ([f32; FEATURES], usize) {
    assert_eq!(a.len(), b.len());
    let mut worst = [0.0f32; FEATURES];
    let mut flags = 0;
    for (x, y) in a.iter().zip(b) {
        for k in 0..FEATURES {
            worst[k] = worst[k].max((x[k] - y[k]).abs());
        }
        flags += usize::from(x[CORNER_FLAG] != y[CORNER_FLAG]);
    }
    (worst, flags)
}

/// Invariant: rotating (uniformly over SO(3), and the named walls, ceilings and headings) and
/// translating (up to 20 m) the scene, and rolling the tool about its spray axis, changes no
/// feature by more than float rounding of single-precision positions far from the origin (the
/// node distances, read from the moved mesh's own skeleton, by the 2 mm raster's resolution:
/// 6 mm of the 150 mm range), and no corner flag on more than 1 % of the steps.
#[test]
fn features_do_not_depend_on_pose() {
    let pace = Pace::of(&ControlParams::default());
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let mut poses: Vec<(String, ScenePose)> = ScenePose::named();
    poses.extend((0..6).map(|i| (format!("uniform {i}"), ScenePose::uniform(&mut rng))));
    // Positions are single precision: at 20 m a coordinate is good to 2 µm, a 4 mm step's
    // direction to 1e-3 rad.
    // The robot columns are the robot's own: the same in any pose, exactly.
    let tolerance = [
        5e-3, 5e-3, 5e-3, 5e-3, 5e-3, 0.0, 0.0, 0.0, 0.0, 0.04, 0.04, 1.0,
    ];
    for (demo, mesh) in demonstrations(1) {
        let base = features(&demo, pace, &mesh_skeleton(&mesh));
        for (name, pose) in &poses {
            let skeleton = mesh_skeleton(&pose.mesh(&mesh));
            let moved = features(&pose.samples(&demo), pace, &skeleton);
            let (worst, flags) = differences(&base, &moved);
            for k in 0..FEATURES {
                assert!(
                    worst[k] <= tolerance[k],
                    "{name}: {} off by {}",
                    FEATURE_NAMES[k],
                    worst[k]
                );
            }
            assert!(
                flags * 100 <= base.len(),
                "{name}: {flags} corner flags of {}",
                base.len()
            );
        }
    }
}

/// Invariant: the same demonstration replayed k times as fast, measured against a robot k times
/// as fast, gives the same features, for k from 0.25 to 4.
#[test]
fn features_do_not_depend_on_pace() {
    let robot = ControlParams::default();
    let base_pace = Pace::of(&robot);
    for (demo, mesh) in demonstrations(2) {
        let skeleton = mesh_skeleton(&mesh);
        let base = features(&demo, base_pace, &skeleton);
        for k in [0.25, 0.5, 2.0, 4.0, 3.7] {
            let pace = base_pace.faster(k as f32);
            let moved = features(&retimed(&demo, k), pace, &skeleton);
            let (worst, flags) = differences(&base, &moved);
            assert_eq!(flags, 0, "pace {k}");
            assert!(worst.iter().all(|&d| d < 1e-4), "pace {k}: {worst:?}");
        }
    }
}

/// Invariant (that it can fail): a declared pace that is wrong shifts the time and speed
/// columns, and only those (the robot columns, its lookahead and its responses in its own time
/// scale, by float rounding at most).
#[test]
fn a_wrong_pace_shows() {
    let robot = ControlParams::default();
    let (demo, mesh) = &demonstrations(3)[0];
    let skeleton = mesh_skeleton(mesh);
    let right = features(demo, Pace::of(&robot), &skeleton);
    let wrong = features(demo, Pace::of(&robot).faster(1.2), &skeleton);
    let (worst, _) = differences(&right, &wrong);
    assert!((worst[0] - 1.2f32.ln()).abs() < 1e-4, "{worst:?}");
    assert!(worst[1] > 0.1, "{worst:?}");
    assert!(worst[2..].iter().all(|&d| d <= 1e-6), "{worst:?}");
}
