//! JSON files read into serde types, with errors that name the file, line and column.

use crate::text::QUOTE_LIMIT;
use crate::FileError;
use std::path::Path;

/// Reads a JSON file into `T`; a parse error names the file, line and column.
pub fn read_json<T: serde::de::DeserializeOwned>(file: &Path) -> Result<T, FileError> {
    let mut text = String::new();
    std::io::Read::read_to_string(&mut crate::open_regular(file)?, &mut text)
        .map_err(|e| FileError::io(file, e))?;
    parse_json(file, &text)
}

/// Parses JSON `text` read from `file` (named in errors).
pub fn parse_json<T: serde::de::DeserializeOwned>(file: &Path, text: &str) -> Result<T, FileError> {
    serde_json::from_str(text).map_err(|e| {
        FileError::invalid(
            file,
            e.line() as u64,
            format!("column {}: {}", e.column(), cut(&without_position(&e))),
        )
    })
}

/// serde_json's message without the " at line L column C" it appends (the error names the
/// line and column already).
fn without_position(e: &serde_json::Error) -> String {
    let text = e.to_string();
    let suffix = format!(" at line {} column {}", e.line(), e.column());
    text.strip_suffix(&suffix).unwrap_or(&text).to_string()
}

/// `message` cut so that a huge offending value is not echoed whole.
pub(crate) fn cut(message: &str) -> String {
    let limit = 2 * QUOTE_LIMIT;
    match message.char_indices().nth(limit) {
        Some((at, _)) => format!(
            "{}… ({} characters)",
            &message[..at],
            message.chars().count()
        ),
        None => message.to_string(),
    }
}
