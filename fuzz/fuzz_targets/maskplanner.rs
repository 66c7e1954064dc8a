//! MaskPlanner / PaintNet `trajectory.txt`: any bytes are read or refused; what is read is
//! finite and in range.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let file = knack_fuzz::case_file(data, "txt");
    if let Ok(path) = knack_formats::maskplanner::read_maskplanner(&file) {
        for w in &path {
            knack_fuzz::assert_in_range("waypoint", w.position.iter().map(|&x| f64::from(x)));
        }
    }
});
