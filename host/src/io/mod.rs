//! Files knack reads and writes (INTERFACE.md). Every reader names the file, line and column of
//! what it refuses; every writer writes a temporary file beside the target and renames it, so a
//! failure leaves nothing half-written.

mod atomic;
mod maskplanner;
mod path_csv;
mod rules_json;
mod trajectory_csv;
mod trajectory_read;

pub use atomic::write_atomically;
pub use maskplanner::read_maskplanner;
pub use path_csv::{
    read_path_csv, to_path, write_path_csv, write_path_rows, write_planned_csv, PlannedWaypoint,
};
pub use rules_json::{read_json, read_rules_json, rules_to_json};
pub use trajectory_csv::write_trajectory_csv;
pub use trajectory_read::read_trajectory_csv;

use std::path::PathBuf;

/// What went wrong with a file.
#[derive(Debug, thiserror::Error)]
pub enum IoError {
    /// The file could not be opened, read or written.
    #[error("{file}: {source}")]
    Io {
        file: PathBuf,
        source: std::io::Error,
    },
    /// A value in the file is malformed or invalid.
    #[error("{file}:{line}: {what}")]
    Invalid {
        file: PathBuf,
        line: u64,
        what: String,
    },
    /// The file as a whole is unusable.
    #[error("{file}: {what}")]
    Unusable { file: PathBuf, what: String },
}

/// A CSV reader on `file` (fields trimmed) and its header row.
fn open_csv(
    file: &std::path::Path,
) -> Result<(csv::Reader<std::fs::File>, csv::StringRecord), IoError> {
    let mut reader = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_path(file)
        .map_err(|e| IoError::Io {
            file: file.to_path_buf(),
            source: e.into(),
        })?;
    let header = reader
        .headers()
        .map_err(|e| IoError::Invalid {
            file: file.to_path_buf(),
            line: 1,
            what: e.to_string(),
        })?
        .clone();
    Ok((reader, header))
}

/// The first `N` fields as finite numbers; the first that is not is named by its column.
fn finite_columns<'a, const N: usize>(
    file: &std::path::Path,
    line: u64,
    names: [&str; N],
    fields: impl IntoIterator<Item = &'a str>,
) -> Result<[f64; N], IoError> {
    let mut values = [0f64; N];
    let mut fields = fields.into_iter();
    for (k, (slot, name)) in values.iter_mut().zip(names).enumerate() {
        let text = fields.next().unwrap_or("");
        *slot = text
            .parse::<f64>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| IoError::Invalid {
                file: file.to_path_buf(),
                line,
                what: format!(
                    "column {} ({name}): expected a finite number, found {text:?}",
                    k + 1
                ),
            })?;
    }
    Ok(values)
}
