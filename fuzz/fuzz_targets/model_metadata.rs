//! ONNX model files, up to the graph: any bytes have their metadata read and their checksum
//! verified, or are refused; nothing unchecked reaches tract. Bytes that parse are stamped, and
//! the stamped bytes are read, or refused for their metadata, never for their checksum.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = knack_formats::onnx::read_model_file(data);
    let Ok(stamped) = knack_formats::onnx::stamped(data) else {
        return;
    };
    if let Err(e) = knack_formats::onnx::read_model_file(&stamped) {
        assert!(!e.contains("mismatch"), "a fresh stamp did not verify: {e}");
    }
});
