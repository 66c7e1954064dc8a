//! Robot TOML: any bytes are read or refused; a robot read passes the core's validation.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let file = knack_fuzz::case_file(data, "toml");
    if let Ok(robot) = knack_formats::read_robot(&file) {
        assert!(robot.validate().is_ok());
        let _ = knack_formats::describe_robot(&robot);
    }
});
