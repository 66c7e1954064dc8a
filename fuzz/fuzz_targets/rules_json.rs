//! Rules JSON: any bytes are read or refused; a rule set read passes the core's own checks and
//! survives a write and a read unchanged.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let file = knack_fuzz::case_file(data, "json");
    if let Ok(rules) = knack_formats::read_rules_json(&file) {
        let text = knack_formats::rules_to_json(rules.rules(), None);
        let again = knack_fuzz::case_file(text.as_bytes(), "json");
        let back = knack_formats::read_rules_json(&again).expect("what knack wrote reads back");
        assert_eq!(back.rules(), rules.rules());
    }
});
