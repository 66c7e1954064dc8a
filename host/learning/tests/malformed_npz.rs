//! Split files that cannot be used are refused by `read_split` before any value is used, with
//! the file and the array named: every array's shape, every offset, class, workpiece and
//! PointNet++ index is checked against the others, values must be finite, and a header that
//! claims more elements than the file holds is refused without allocating them.

use knack_learning::dataset::read_split;
use knack_learning::features::FEATURES;
use ndarray::{Array1, Array2, Array3};
use ndarray_npy::NpzWriter;
use std::path::Path;

/// A valid split: 2 samples of 3 and 2 rows, one workpiece of 8 points, 4 and 2 centroids.
#[derive(Clone)]
struct Split {
    features: Array2<f32>,
    offsets: Array1<i64>,
    object: Array1<i64>,
    velocity_class: Array1<i64>,
    velocity_value: Array1<f32>,
    orientation_class: Array1<i64>,
    orientation_value: Array1<f32>,
    proximity_class: Array1<i64>,
    proximity_value: Array1<f32>,
    proximity_threshold: Array1<f32>,
    points: Array3<f32>,
    sa1_centroids: Array2<i32>,
    sa1_groups: Array3<i32>,
    sa2_centroids: Array2<i32>,
    sa2_groups: Array3<i32>,
}

fn valid() -> Split {
    Split {
        features: Array2::from_shape_fn((5, FEATURES), |(r, c)| (r * FEATURES + c) as f32 * 0.1),
        offsets: Array1::from(vec![0, 3, 5]),
        object: Array1::from(vec![0, 0]),
        velocity_class: Array1::from(vec![0, 2]),
        velocity_value: Array1::from(vec![0.5, 1.0]),
        orientation_class: Array1::from(vec![1, 2]),
        orientation_value: Array1::from(vec![0.2, 0.0]),
        proximity_class: Array1::from(vec![1, 2]),
        proximity_value: Array1::from(vec![0.7, 1.0]),
        proximity_threshold: Array1::from(vec![0.05, 0.0]),
        points: Array3::from_shape_fn((1, 8, 3), |(_, p, c)| (p + c) as f32 * 0.01),
        sa1_centroids: Array2::from_shape_fn((1, 4), |(_, i)| (2 * i) as i32),
        sa1_groups: Array3::from_shape_fn((1, 4, 2), |(_, i, j)| (2 * i + j) as i32),
        sa2_centroids: Array2::from_shape_fn((1, 2), |(_, i)| (2 * i) as i32),
        sa2_groups: Array3::from_shape_fn((1, 2, 2), |(_, i, j)| (2 * i + j) as i32),
    }
}

fn write(dir: &Path, s: &Split, skip: Option<&str>) {
    let mut npz = NpzWriter::new(std::fs::File::create(dir.join("test.npz")).unwrap());
    macro_rules! put {
        ($($name:ident),*) => {$(
            if skip != Some(stringify!($name)) {
                npz.add_array(stringify!($name), &s.$name).unwrap();
            }
        )*};
    }
    put!(
        features,
        offsets,
        object,
        velocity_class,
        velocity_value,
        orientation_class
    );
    put!(
        orientation_value,
        proximity_class,
        proximity_value,
        proximity_threshold,
        points,
        sa1_centroids,
        sa1_groups,
        sa2_centroids,
        sa2_groups
    );
    npz.finish().unwrap();
}

/// `read_split` refuses `s` with an error naming the file and containing `expected`.
fn refused(s: &Split, skip: Option<&str>, expected: &str) {
    let dir = tempfile::tempdir().unwrap();
    write(dir.path(), s, skip);
    let err = match read_split(dir.path(), "test") {
        Ok(_) => panic!("accepted; expected an error with {expected:?}"),
        Err(e) => e.to_string(),
    };
    assert!(err.contains("test.npz"), "{err:?} names the file");
    assert!(err.contains(expected), "{err:?} should say {expected:?}");
}

#[test]
fn the_valid_split_is_read() {
    let dir = tempfile::tempdir().unwrap();
    write(dir.path(), &valid(), None);
    let split = read_split(dir.path(), "test").unwrap();
    assert_eq!(split.len(), 2);
    assert_eq!(split.features_of(1).len(), 2);
    assert_eq!(split.clouds[0].centroids[1], vec![0, 2]);
}

#[test]
fn a_missing_array_or_wrong_type_is_refused_by_name() {
    refused(&valid(), Some("sa2_groups"), "sa2_groups");
    let dir = tempfile::tempdir().unwrap();
    let mut npz = NpzWriter::new(std::fs::File::create(dir.path().join("test.npz")).unwrap());
    npz.add_array("features", &Array2::<f64>::zeros((5, FEATURES)))
        .unwrap();
    npz.finish().unwrap();
    let err = read_split(dir.path(), "test").err().unwrap().to_string();
    assert!(err.contains("array features"), "{err}");
}

#[test]
fn shapes_that_disagree_are_refused_naming_the_array() {
    let mut s = valid();
    s.features = Array2::zeros((5, FEATURES + 1));
    refused(&s, None, "array features");
    let mut s = valid();
    s.velocity_value = Array1::from(vec![1.0]);
    refused(&s, None, "array velocity_value: 1 labels for 2 samples");
    let mut s = valid();
    s.points = Array3::zeros((1, 8, 2));
    refused(&s, None, "array points");
    let mut s = valid();
    s.sa1_groups = Array3::zeros((2, 4, 2));
    refused(&s, None, "sa1_groups");
}

#[test]
fn offsets_that_go_back_or_miss_the_rows_are_refused() {
    for (offsets, expected) in [
        (vec![0, 3], "array offsets: 2 entries for 2 samples"),
        (vec![0, 4, 3], "entry 2 (3) goes back"),
        (vec![0, 3, 6], "past the 5 feature rows"),
        (vec![1, 3, 5], "must run from 0"),
        (vec![0, 3, 4], "must run from 0 to the 5"),
        (vec![0, -1, 5], "entry 1"),
    ] {
        let mut s = valid();
        s.offsets = Array1::from(offsets);
        refused(&s, None, expected);
    }
}

#[test]
fn classes_workpieces_and_pointnet_indices_out_of_range_are_refused() {
    let mut s = valid();
    s.velocity_class[1] = 3;
    refused(&s, None, "array velocity_class: sample 1 has class 3");
    let mut s = valid();
    s.orientation_class[0] = -1;
    refused(&s, None, "array orientation_class: sample 0 has class -1");
    let mut s = valid();
    s.proximity_class[1] = 3;
    refused(&s, None, "array proximity_class: sample 1 has class 3");
    let mut s = valid();
    s.object[1] = 1;
    refused(
        &s,
        None,
        "array object: sample 1 refers to workpiece 1, there are 1",
    );
    let mut s = valid();
    s.sa1_centroids[[0, 3]] = 8;
    refused(
        &s,
        None,
        "array sa1_centroids: index 8 outside the 8 points",
    );
    let mut s = valid();
    s.sa2_groups[[0, 1, 1]] = 4;
    refused(&s, None, "array sa2_groups: index 4 outside the 4 points");
    let mut s = valid();
    s.sa1_groups[[0, 0, 0]] = -7;
    refused(&s, None, "array sa1_groups: index -7");
}

#[test]
fn values_that_are_not_finite_are_refused_naming_the_array() {
    let mut s = valid();
    s.features[[4, 2]] = f32::NAN;
    refused(&s, None, "array features: row 4 column 2 is NaN");
    let mut s = valid();
    s.orientation_value[1] = f32::INFINITY;
    refused(&s, None, "array orientation_value: sample 1 is inf");
    let mut s = valid();
    s.proximity_threshold[0] = f32::NAN;
    refused(&s, None, "array proximity_threshold: sample 0 is NaN");
    let mut s = valid();
    s.points[[0, 5, 1]] = f32::NEG_INFINITY;
    refused(&s, None, "array points: workpiece 0 point 5 is -inf");
}

/// A truncated file, a file that is not a zip, and an npy header that claims far more elements
/// than the file holds (a memory bomb if believed) are refused, never read.
#[test]
fn truncated_files_and_lying_headers_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    write(dir.path(), &valid(), None);
    let file = dir.path().join("test.npz");
    let good = std::fs::read(&file).unwrap();
    for cut in [good.len() / 3, good.len() - 10] {
        std::fs::write(&file, &good[..cut]).unwrap();
        let err = read_split(dir.path(), "test").err().unwrap().to_string();
        assert!(err.contains("test.npz"), "cut at {cut}: {err}");
    }
    std::fs::write(&file, b"features,offsets\n").unwrap();
    let err = read_split(dir.path(), "test").err().unwrap().to_string();
    assert!(err.contains("not an npz file"), "{err}");

    // The features header, rewritten to claim 10^12 rows (same length, so the zip stays valid
    // apart from its CRC, which a stored entry's reader checks only at the end).
    let claim = format!("({}, {FEATURES})", 1_000_000_000_000u64);
    let real = format!("(5, {FEATURES})");
    let at = good
        .windows(real.len())
        .position(|w| w == real.as_bytes())
        .expect("the features shape in its header");
    let mut bomb = good[..at].to_vec();
    bomb.extend_from_slice(claim.as_bytes());
    // npy pads its header with spaces before the newline: take the extra bytes from there.
    let rest = &good[at + real.len()..];
    let pad = rest.iter().position(|&b| b == b'\n').unwrap();
    let spare = claim.len() - real.len();
    assert!(pad >= spare, "the header has room for the claim");
    bomb.extend_from_slice(&rest[..pad - spare]);
    bomb.extend_from_slice(&rest[pad..]);
    assert_eq!(bomb.len(), good.len());
    std::fs::write(&file, &bomb).unwrap();
    let err = read_split(dir.path(), "test").err().unwrap().to_string();
    assert!(err.contains("array features"), "{err}");
}
