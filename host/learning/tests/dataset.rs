//! `knack generate`'s files: byte-identical for any thread count, and complete.

use knack_geometry::Family;
use knack_learning::dataset::{generate, Spec};
use knack_learning::features::FEATURES;
use knack_learning::recording::Recording;
use ndarray::{Array1, Array2, Array3};
use ndarray_npy::NpzReader;

fn run(family: Family, threads: usize, dir: &std::path::Path) {
    run_recorded(family, threads, dir, Recording::default());
}

fn run_recorded(family: Family, threads: usize, dir: &std::path::Path, recording: Recording) {
    let spec = Spec {
        family,
        count: 30,
        seed: 11,
        demos_per_object: 3,
        recording,
        robot: knack_core::ControlParams::default(),
        vary_robot: false,
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| generate(&spec, dir, &|_| {})).unwrap();
}

/// Invariant: the four files are the same bytes whatever the thread count.
fn same_for_one_and_two_threads(family: Family) -> tempfile::TempDir {
    let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    run(family, 1, a.path());
    run(family, 2, b.path());
    for name in ["train.npz", "val.npz", "test.npz", "manifest.json"] {
        let (x, y) = (
            std::fs::read(a.path().join(name)).unwrap(),
            std::fs::read(b.path().join(name)).unwrap(),
        );
        assert!(x == y, "{family}: {name} differs between 1 and 2 threads");
    }
    a
}

#[test]
fn freeform_output_is_byte_identical_for_one_and_two_threads() {
    let a = same_for_one_and_two_threads(Family::Freeform);
    let manifest: serde_json::Value =
        serde_json::from_slice(&std::fs::read(a.path().join("manifest.json")).unwrap()).unwrap();
    assert_eq!(manifest["spec"]["family"], "freeform", "{manifest}");
}

#[test]
fn output_is_byte_identical_for_one_and_two_threads_and_reads_back() {
    let a = same_for_one_and_two_threads(Family::Lshape);
    let mut npz = NpzReader::new(std::fs::File::open(a.path().join("train.npz")).unwrap()).unwrap();
    let features: Array2<f32> = npz.by_name("features").unwrap();
    let offsets: Array1<i64> = npz.by_name("offsets").unwrap();
    let object: Array1<i64> = npz.by_name("object").unwrap();
    let vclass: Array1<i64> = npz.by_name("velocity_class").unwrap();
    let points: Array3<f32> = npz.by_name("points").unwrap();
    let groups: Array3<i32> = npz.by_name("sa1_groups").unwrap();
    assert_eq!(features.ncols(), FEATURES);
    assert_eq!(offsets.len(), object.len() + 1);
    assert_eq!(*offsets.last().unwrap() as usize, features.nrows());
    assert_eq!(object.len(), 24, "8 of 10 objects, 3 demonstrations each");
    assert_eq!(points.shape(), &[8, 1024, 3]);
    assert_eq!(groups.shape(), &[8, 512, 32]);
    assert!(vclass.iter().all(|&c| (0..3).contains(&c)));
    assert!(features.iter().all(|v| v.is_finite()));
    let manifest: serde_json::Value =
        serde_json::from_slice(&std::fs::read(a.path().join("manifest.json")).unwrap()).unwrap();
    assert_eq!(manifest["shapes"]["train"]["features"][1], FEATURES);
    assert_eq!(manifest["feature_std"].as_array().unwrap().len(), FEATURES);
    assert_eq!(manifest["features"][FEATURES - 1], "corner");
}

/// Invariant: a degraded recording changes the features but not the labels (the rules are
/// drawn from their own stream), is the same bytes for one and two threads, and is in the
/// manifest.
#[test]
fn a_recording_degrades_the_features_and_keeps_the_labels() {
    let device = Recording {
        rate_hz: Some(20.0),
        position_noise: 0.001,
        orientation_noise: 0.01,
        tremor: 0.001,
        time_jitter: 0.002,
        varied: false,
    };
    let manifest = degrades_alike_for_one_and_two_threads(Family::Ushape, device);
    assert_eq!(manifest["recording"]["rate_hz"], 20.0, "{manifest}");
}

#[test]
fn a_set_is_replaced_whole_and_leftovers_of_dead_runs_are_swept() {
    // Invariant: generating over an existing set replaces its four files together, keeps the
    // user's other files, and leaves nothing hidden beside the folder; what a killed run
    // (a pid no longer alive) left there is removed by the next run.
    let root = tempfile::tempdir().unwrap();
    let out = root.path().join("set");
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("manifest.json"), "{\"old\": true}").unwrap();
    std::fs::write(out.join("notes.txt"), "mine").unwrap();
    let dead = root.path().join(".set.knack-generate-4000000000");
    std::fs::create_dir_all(&dead).unwrap();
    std::fs::write(dead.join("train.npz"), "half").unwrap();
    run(Family::Lshape, 2, &out);
    let manifest: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("manifest.json")).unwrap()).unwrap();
    assert_eq!(manifest["spec"]["family"], "lshape", "{manifest}");
    assert_eq!(
        std::fs::read_to_string(out.join("notes.txt")).unwrap(),
        "mine"
    );
    let mut names: Vec<String> = std::fs::read_dir(root.path())
        .unwrap()
        .filter_map(Result::ok)
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names, ["set"], "nothing beside the set");
    let mut inside: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .filter_map(Result::ok)
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    inside.sort();
    assert_eq!(
        inside,
        [
            "manifest.json",
            "notes.txt",
            "test.npz",
            "train.npz",
            "val.npz"
        ]
    );
}

/// Invariant: a varied recording (each demonstration drawing its own) is the same bytes for
/// one and two threads, keeps the exact set's labels, changes its features, and is in the
/// manifest as varied.
#[test]
fn a_varied_recording_is_deterministic_and_keeps_the_labels() {
    let device = Recording {
        rate_hz: Some(10.0),
        position_noise: 0.002,
        orientation_noise: 0.01,
        tremor: 0.002,
        time_jitter: 0.002,
        varied: true,
    };
    let manifest = degrades_alike_for_one_and_two_threads(Family::Lshape, device);
    assert_eq!(manifest["recording"]["varied"], true, "{manifest}");
}

/// `family`'s set recorded by `device` on one and on two threads: the same bytes, the exact
/// set's labels, other features than the exact set's. Its manifest.
fn degrades_alike_for_one_and_two_threads(family: Family, device: Recording) -> serde_json::Value {
    let (exact, one, two) = (
        tempfile::tempdir().unwrap(),
        tempfile::tempdir().unwrap(),
        tempfile::tempdir().unwrap(),
    );
    run(family, 2, exact.path());
    run_recorded(family, 1, one.path(), device);
    run_recorded(family, 2, two.path(), device);
    let read = |dir: &std::path::Path, name: &str| std::fs::read(dir.join(name)).unwrap();
    for name in ["train.npz", "val.npz", "test.npz", "manifest.json"] {
        assert!(
            read(one.path(), name) == read(two.path(), name),
            "{name} differs"
        );
    }
    let array = |dir: &std::path::Path, name: &str| -> Array1<i64> {
        let mut npz = NpzReader::new(std::fs::File::open(dir.join("train.npz")).unwrap()).unwrap();
        npz.by_name(name).unwrap()
    };
    for name in ["velocity_class", "orientation_class", "object"] {
        assert_eq!(array(exact.path(), name), array(one.path(), name), "{name}");
    }
    assert!(read(exact.path(), "train.npz") != read(one.path(), "train.npz"));
    serde_json::from_slice(&read(one.path(), "manifest.json")).unwrap()
}
