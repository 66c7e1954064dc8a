//! Model files that cannot be used are refused at load with the file and the reason named:
//! a truncated copy, a file that is not ONNX, an empty one, and a model of another format.

use knack_learning::infer::{ModelError, RuleModel};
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
    let format = knack_learning::infer::FORMAT.as_bytes();
    let at = good
        .windows(format.len())
        .position(|w| w == format)
        .expect("the format string in the metadata");
    let mut other = good.clone();
    *other.get_mut(at + format.len() - 1).unwrap() = b'9';
    let (_, text) = refused(dir.path(), "other_format.onnx", &other);
    assert!(
        text.contains("incompatible model") && text.contains("this build reads"),
        "{text}"
    );
    assert!(RuleModel::load(&dir.path().join("missing.onnx")).is_err());
}
