//! Controller run log (MCAP): any bytes are read or refused; a record read replays without a
//! panic (replays of more than 20,000 ticks are skipped: their cost is the ticks they claim,
//! bounded by a week at the robot's rate, not a hang).
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let file = knack_fuzz::case_file(data, "mcap");
    if let Ok(record) = knack_live::record::RecordFile::read(&file) {
        if record.ticks <= 20_000 {
            let _ = record.replay(|_| {});
        }
    }
});
