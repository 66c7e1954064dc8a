//! Trajectory (demonstration) CSV: any bytes are read or refused; times increase and every
//! value read is finite.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let file = knack_fuzz::case_file(data, "csv");
    if let Ok(samples) = knack_formats::read_trajectory_csv(&file) {
        assert!(samples.len() >= 3);
        for pair in samples.windows(2) {
            assert!(pair[1].t > pair[0].t, "time must increase");
        }
        for s in &samples {
            knack_fuzz::assert_finite("sample position", s.position.iter().map(|&x| f64::from(x)));
            assert!(s.t.is_finite());
        }
    }
});
