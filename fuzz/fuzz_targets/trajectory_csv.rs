//! Trajectory (demonstration) CSV: any bytes are read or refused; times increase and every
//! value read is finite. What is read is then prepared for the features as `knack infer`
//! prepares it (denoised and resampled, for the default robot and a fast one): no panic, and
//! every prepared sample finite with its time rising.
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
        let metres = knack_learning::features::travel(&samples);
        if metres.is_nan() || metres > knack_learning::features::MAX_TRAVEL {
            return; // refused by `knack infer` before it is prepared
        }
        let default = knack_learning::features::Pace::of(&knack_core::ControlParams::default());
        for pace in [default, default.faster(12.5)] {
            let (prepared, _) = knack_learning::features::prepare(samples.clone(), pace);
            for pair in prepared.windows(2) {
                assert!(pair[1].t >= pair[0].t, "prepared time must not fall");
            }
            for s in &prepared {
                knack_fuzz::assert_finite(
                    "prepared position",
                    s.position.iter().map(|&x| f64::from(x)),
                );
                knack_fuzz::assert_finite(
                    "prepared orientation",
                    s.orientation.coords.iter().map(|&x| f64::from(x)),
                );
            }
        }
    }
});
