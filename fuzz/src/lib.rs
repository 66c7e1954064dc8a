//! What the fuzz targets share: the readers take file names, so each case is written to a
//! file of this process's own (in /dev/shm where there is one) and read back from there.

use std::path::PathBuf;

/// Writes `bytes` to this process's case file with extension `ext` and returns its name.
pub fn case_file(bytes: &[u8], ext: &str) -> PathBuf {
    let dir = match std::path::Path::new("/dev/shm").is_dir() {
        true => PathBuf::from("/dev/shm"),
        false => std::env::temp_dir(),
    };
    let file = dir.join(format!("knack-fuzz-{}.{ext}", std::process::id()));
    std::fs::write(&file, bytes).expect("the case file can be written");
    file
}

/// Every value a reader returned is finite.
pub fn assert_finite(what: &str, values: impl IntoIterator<Item = f64>) {
    for v in values {
        assert!(v.is_finite(), "{what}: {v} was accepted");
    }
}

/// Every coordinate a reader in metres returned is finite and within the range knack accepts
/// (readers of files with declared units return them as written; the range is checked after
/// the units, by the command).
pub fn assert_in_range(what: &str, values: impl IntoIterator<Item = f64>) {
    let limit = f64::from(knack_core::MAX_COORDINATE_M);
    for v in values {
        assert!(
            v.is_finite() && v.abs() <= limit,
            "{what}: {v} was accepted"
        );
    }
}
