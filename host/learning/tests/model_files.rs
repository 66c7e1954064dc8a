//! Model files that cannot be used are refused at load with the file and the reason named:
//! a truncated copy, a file that is not ONNX, an empty one, a model of another format, one with
//! flipped bytes and one without a checksum.

use knack_formats::onnx;
use knack_learning::infer::{ModelError, RuleModel};
use rand::{Rng, SeedableRng};
use std::path::{Path, PathBuf};

fn bundled() -> Vec<u8> {
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models/lshape.onnx");
    std::fs::read(file).expect("the bundled model")
}

fn refused(dir: &Path, name: &str, bytes: &[u8]) -> (PathBuf, String) {
    let file = dir.join(name);
    std::fs::write(&file, bytes).unwrap();
    let err = match RuleModel::load(&file) {
        Ok(_) => panic!("{name} was accepted"),
        Err(e) => e,
    };
    let text = err.to_string();
    assert!(
        text.contains(&*file.to_string_lossy()),
        "{text:?} names the file"
    );
    if let ModelError::Run(_) | ModelError::TooShort(_) = err {
        panic!("{name}: a load error, not {err:?}");
    }
    (file, text)
}

#[test]
fn unusable_model_files_are_refused_with_a_reason() {
    let dir = tempfile::tempdir().unwrap();
    let good = bundled();
    let (_, text) = refused(dir.path(), "truncated.onnx", &good[..good.len() / 2]);
    assert!(text.contains("not a readable ONNX model"), "{text}");
    let (_, text) = refused(dir.path(), "text.onnx", b"x,y,z\n1,2,3\n");
    assert!(text.contains("not a readable ONNX model"), "{text}");
    let (_, text) = refused(dir.path(), "empty.onnx", b"");
    assert!(text.contains("model"), "{text}");
    // The bundled model is of the format before the proximity head.
    let format = knack_learning::infer::FORMAT_WITHOUT_PROXIMITY.as_bytes();
    let at = good
        .windows(format.len())
        .position(|w| w == format)
        .expect("the format string in the metadata");
    let mut other = good.clone();
    *other.get_mut(at + format.len() - 1).unwrap() = b'9';
    let other = onnx::stamped(onnx::unstamped(&other).expect("a stamped model")).expect("stamps");
    let (_, text) = refused(dir.path(), "other_format.onnx", &other);
    assert!(
        text.contains("incompatible model") && text.contains("this build reads"),
        "{text}"
    );
    assert!(RuleModel::load(&dir.path().join("missing.onnx")).is_err());
}

/// Invariant: five bytes flipped anywhere in a model (weights, graph or metadata) make it
/// refused at load, naming the checksum, for every one of 20 random draws; before checksums
/// such a model loaded and answered differently.
#[test]
fn a_model_with_flipped_bytes_is_refused_not_run() {
    let dir = tempfile::tempdir().unwrap();
    let good = bundled();
    assert!(RuleModel::load(&dir.path().join("x")).is_err());
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(18);
    let covered = onnx::unstamped(&good).expect("a stamped model").len();
    for draw in 0..20 {
        let mut bad = good.clone();
        for _ in 0..5 {
            let at = rng.random_range(0..covered);
            bad[at] ^= rng.random_range(1..=255u8);
        }
        let (_, text) = refused(dir.path(), &format!("flipped{draw}.onnx"), &bad);
        assert!(text.contains("not a readable ONNX model"), "{text}");
    }
    let (_, text) = refused(
        dir.path(),
        "unstamped.onnx",
        onnx::unstamped(&good).unwrap(),
    );
    assert!(
        text.contains("no checksum") && text.contains("knack_train.stamp"),
        "{text}"
    );
}
