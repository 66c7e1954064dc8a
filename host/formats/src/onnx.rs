//! The metadata and checksum of an ONNX model file, read from its bytes before any of it is
//! trusted (`docs/formats.md`, "Model files").
//!
//! An ONNX file is one protobuf `ModelProto`. Its metadata is the repeated field 14
//! (`metadata_props`), each entry a `StringStringEntryProto` (key field 1, value field 2).
//! knack's trainer appends one more entry as the file's very last field: key [`CHECKSUM_KEY`],
//! value the lowercase hex SHA-256 of every byte before that entry. Appending a field to a
//! protobuf message is a valid message, so every ONNX reader still reads the file; knack refuses
//! a file whose checksum is missing or does not match, so a flipped byte anywhere (weights,
//! graph or metadata) is caught before the model answers anything.

use sha2::{Digest, Sha256};
use std::collections::HashMap;

/// The metadata key of the checksum entry.
pub const CHECKSUM_KEY: &str = "knack_sha256";
/// `ModelProto.metadata_props`.
const METADATA_FIELD: u64 = 14;

/// What a model file's bytes say before the graph is read.
#[derive(Debug)]
pub struct ModelFile {
    /// Every metadata entry but the checksum; a key appears once.
    pub metadata: HashMap<String, String>,
}

/// Reads the metadata of the ONNX model in `bytes` and verifies its checksum. The error says
/// what is wrong, in words (the caller names the file).
pub fn read_model_file(bytes: &[u8]) -> Result<ModelFile, String> {
    let fields = top_level_fields(bytes)?;
    let mut metadata = HashMap::new();
    let mut checksum = None;
    for (i, field) in fields.iter().enumerate() {
        if field.number != METADATA_FIELD {
            continue;
        }
        let Body::Bytes(entry) = field.body else {
            return Err(format!(
                "field {METADATA_FIELD} (metadata) at byte {} is not length-delimited",
                field.start
            ));
        };
        let (key, value) = metadata_entry(entry)
            .map_err(|e| format!("metadata entry at byte {}: {e}", field.start))?;
        if key == CHECKSUM_KEY {
            if i + 1 != fields.len() {
                return Err(format!(
                    "metadata `{CHECKSUM_KEY}` is not the file's last field"
                ));
            }
            checksum = Some((value, field.start));
        } else if metadata.insert(key.clone(), value).is_some() {
            return Err(format!(
                "metadata `{}` appears twice",
                crate::json::cut(&key)
            ));
        }
    }
    let Some((expected, covered)) = checksum else {
        return Err(format!(
            "carries no checksum (metadata `{CHECKSUM_KEY}`); stamp it with `python -m knack_train.stamp FILE`"
        ));
    };
    let actual = sha256_hex(&bytes[..covered]);
    if expected != actual {
        return Err(format!(
            "checksum mismatch: the file is damaged or was changed after export (metadata says {}, its bytes hash to {actual})",
            crate::json::cut(&expected)
        ));
    }
    Ok(ModelFile { metadata })
}

/// `unstamped` with its checksum entry appended (what the trainer's `knack_train.stamp` does).
pub fn stamped(unstamped: &[u8]) -> Result<Vec<u8>, String> {
    // Bytes that do not parse to their end would swallow the stamp into their last field.
    top_level_fields(unstamped)?;
    let string = |number: u8, text: &[u8], out: &mut Vec<u8>| {
        out.push((number << 3) | 2);
        out.push(text.len() as u8);
        out.extend_from_slice(text);
    };
    let mut body = Vec::new();
    string(1, CHECKSUM_KEY.as_bytes(), &mut body);
    string(2, sha256_hex(unstamped).as_bytes(), &mut body);
    let mut out = unstamped.to_vec();
    string(METADATA_FIELD as u8, &body, &mut out);
    Ok(out)
}

/// `stamped` without its checksum entry, if it ends in one (valid or not).
pub fn unstamped(stamped: &[u8]) -> Option<&[u8]> {
    let fields = top_level_fields(stamped).ok()?;
    let last = fields.last()?;
    match last.body {
        Body::Bytes(entry) if last.number == METADATA_FIELD => {
            (metadata_entry(entry).ok()?.0 == CHECKSUM_KEY).then(|| &stamped[..last.start])
        }
        _ => None,
    }
}

/// Lowercase hex SHA-256 of `bytes`.
pub fn sha256_hex(bytes: &[u8]) -> String {
    Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// One top-level protobuf field: its number, where it starts and what it holds.
struct Field<'a> {
    number: u64,
    start: usize,
    body: Body<'a>,
}

enum Body<'a> {
    Scalar,
    Bytes(&'a [u8]),
}

/// Splits a protobuf message into its fields, checking every length against the bytes.
fn top_level_fields(bytes: &[u8]) -> Result<Vec<Field<'_>>, String> {
    let mut fields = Vec::new();
    let mut at = 0;
    while at < bytes.len() {
        let start = at;
        let tag = varint(bytes, &mut at)?;
        let number = tag >> 3;
        if number == 0 {
            return Err(format!(
                "field number 0 at byte {start}: not a protobuf message"
            ));
        }
        let body = match tag & 7 {
            0 => varint(bytes, &mut at).map(|_| Body::Scalar)?,
            1 => skip(bytes, &mut at, 8).map(|_| Body::Scalar)?,
            5 => skip(bytes, &mut at, 4).map(|_| Body::Scalar)?,
            2 => {
                let len = varint(bytes, &mut at)?;
                let len = usize::try_from(len).map_err(|_| too_long(start))?;
                let from = at;
                skip(bytes, &mut at, len)?;
                Body::Bytes(&bytes[from..at])
            }
            other => {
                return Err(format!(
                    "wire type {other} at byte {start}: not a protobuf message"
                ))
            }
        };
        fields.push(Field {
            number,
            start,
            body,
        });
    }
    Ok(fields)
}

/// The key and value of a `StringStringEntryProto`.
fn metadata_entry(entry: &[u8]) -> Result<(String, String), String> {
    let (mut key, mut value) = (String::new(), String::new());
    for field in top_level_fields(entry)? {
        let slot = match field.number {
            1 => &mut key,
            2 => &mut value,
            _ => continue,
        };
        let Body::Bytes(text) = field.body else {
            return Err(format!("field {} is not a string", field.number));
        };
        *slot = std::str::from_utf8(text)
            .map_err(|_| format!("field {} is not UTF-8", field.number))?
            .to_string();
    }
    Ok((key, value))
}

fn varint(bytes: &[u8], at: &mut usize) -> Result<u64, String> {
    let start = *at;
    let mut value = 0u64;
    for shift in (0..64).step_by(7) {
        let Some(&b) = bytes.get(*at) else {
            return Err(format!(
                "the file ends inside a number at byte {start} (truncated?)"
            ));
        };
        *at += 1;
        value |= u64::from(b & 0x7f) << shift;
        if b & 0x80 == 0 {
            return Ok(value);
        }
    }
    Err(format!("a number at byte {start} runs past 10 bytes"))
}

fn skip(bytes: &[u8], at: &mut usize, len: usize) -> Result<(), String> {
    let end = at.checked_add(len).ok_or_else(|| too_long(*at))?;
    if end > bytes.len() {
        return Err(format!(
            "a field at byte {} runs {} bytes past the end of the file (truncated?)",
            *at,
            end - bytes.len()
        ));
    }
    *at = end;
    Ok(())
}

fn too_long(at: usize) -> String {
    format!("a field at byte {at} claims more bytes than can exist")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn string_field(number: u8, text: &str) -> Vec<u8> {
        let mut out = vec![(number << 3) | 2, text.len() as u8];
        out.extend_from_slice(text.as_bytes());
        out
    }

    fn entry(key: &str, value: &str) -> Vec<u8> {
        let body = [string_field(1, key), string_field(2, value)].concat();
        let mut out = vec![0x72, body.len() as u8];
        out.extend(body);
        out
    }

    /// A small message: ir_version (field 1, varint), a producer name, one metadata entry.
    fn unstamped() -> Vec<u8> {
        [
            vec![0x08, 0x08],
            string_field(2, "knack-test"),
            entry("format", "x"),
        ]
        .concat()
    }

    fn stamped() -> Vec<u8> {
        let body = unstamped();
        let sum = sha256_hex(&body);
        let out = [body.clone(), entry(CHECKSUM_KEY, &sum)].concat();
        assert_eq!(super::stamped(&body), Ok(out.clone()));
        assert_eq!(super::unstamped(&out), Some(&body[..]));
        out
    }

    #[test]
    fn a_stamped_file_gives_its_metadata_without_the_checksum() {
        let file = read_model_file(&stamped()).unwrap();
        assert_eq!(file.metadata.len(), 1);
        assert_eq!(file.metadata["format"], "x");
    }

    /// Invariant: a file with any one bit flipped, checksum entry included, is refused.
    #[test]
    fn every_flipped_bit_is_refused() {
        let good = stamped();
        for i in 0..good.len() {
            for bit in 0..8 {
                let mut bad = good.clone();
                bad[i] ^= 1 << bit;
                assert!(
                    read_model_file(&bad).is_err(),
                    "byte {i} bit {bit} flipped was accepted"
                );
            }
        }
    }

    #[test]
    fn unstamped_truncated_and_misplaced_checksums_are_refused_by_name() {
        let err = read_model_file(&unstamped()).unwrap_err();
        assert!(
            err.contains("no checksum") && err.contains("knack_train.stamp"),
            "{err}"
        );
        let good = stamped();
        for cut in 1..good.len() {
            assert!(
                read_model_file(&good[..cut]).is_err(),
                "cut at {cut} accepted"
            );
        }
        let late = [stamped(), entry("late", "y")].concat();
        assert!(read_model_file(&late).unwrap_err().contains("last field"));
        let twice = super::stamped(&[unstamped(), entry("format", "z")].concat()).unwrap();
        assert!(read_model_file(&twice).unwrap_err().contains("twice"));
        // A last field cut short would swallow a stamp (the fuzzer's find): refused, not stamped.
        let cut = [unstamped(), vec![0x42, 0x02, 0xee]].concat();
        assert!(super::stamped(&cut).is_err());
    }
}
