//! Path CSV: any bytes are read or refused; what is read is finite (in the file's units).
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let file = knack_fuzz::case_file(data, "csv");
    if let Ok(path) = knack_formats::read_path_csv(&file) {
        for w in &path {
            knack_fuzz::assert_finite("path position", w.position.iter().map(|&x| f64::from(x)));
            assert!(w.orientation.coords.iter().all(|q| q.is_finite()));
        }
    }
});
