//! # knack-formats
//!
//! The files knack reads and writes (`docs/formats.md`): path, trajectory and MaskPlanner CSV,
//! rules JSON, robot TOML, OBJ and STL meshes, npz arrays, and where an output goes.
//!
//! Every reader names the file, line and column of what it refuses. Every writer goes through
//! [`output`]: regular files are written beside their target and renamed over it only when
//! complete, `-` is standard output, `/dev/null` discards, and nothing else is written.

#![forbid(unsafe_code)]

pub mod json;
pub mod maskplanner;
pub mod mesh;
pub mod npz;
pub mod onnx;
pub mod output;
pub mod path_csv;
pub mod robot;
pub mod ros2;
pub mod rules_json;
pub mod text;
pub mod trajectory_csv;

pub use json::read_json;
pub use mesh::{read_mesh, read_mesh_scaled, write_obj, Mesh};
pub use output::{Destination, Staged};
pub use path_csv::{read_path_csv, PlannedWaypoint, PATH_COLUMNS};
pub use robot::{describe_robot, read_robot, robot_to_toml};
pub use rules_json::{read_rules_json, rules_to_json};
pub use trajectory_csv::{read_trajectory_csv, Sample, TrajectoryWriter, TRAJECTORY_HEADER};

use std::path::{Path, PathBuf};

/// What went wrong with a file.
#[derive(Debug, thiserror::Error)]
pub enum FileError {
    /// The file could not be opened, read or written.
    #[error("{}: {error}", file.display())]
    Io {
        file: PathBuf,
        /// Not exposed as a source: the message above already says it.
        error: std::io::Error,
    },
    /// A value in the file is malformed or invalid.
    #[error("{}:{line}: {what}", file.display())]
    Invalid {
        file: PathBuf,
        line: u64,
        what: String,
    },
    /// The file as a whole is unusable.
    #[error("{}: {what}", file.display())]
    Unusable { file: PathBuf, what: String },
}

impl FileError {
    /// An I/O error on `file`.
    pub fn io(file: &Path, error: std::io::Error) -> Self {
        FileError::Io {
            file: file.to_path_buf(),
            error,
        }
    }

    /// Something wrong on `line` of `file`.
    pub fn invalid(file: &Path, line: u64, what: impl Into<String>) -> Self {
        FileError::Invalid {
            file: file.to_path_buf(),
            line,
            what: what.into(),
        }
    }

    /// Something wrong with `file` as a whole.
    pub fn unusable(file: &Path, what: impl Into<String>) -> Self {
        FileError::Unusable {
            file: file.to_path_buf(),
            what: what.into(),
        }
    }
}

/// Opens `file` for reading if it is a regular file: a device could be read forever, and
/// opening a FIFO waits for a writer that may never come.
pub fn open_regular(file: &Path) -> Result<std::fs::File, FileError> {
    let refuse = || {
        FileError::unusable(
            file,
            "is not a regular file; knack reads regular files only",
        )
    };
    if !std::fs::metadata(file)
        .map_err(|e| FileError::io(file, e))?
        .is_file()
    {
        return Err(refuse());
    }
    let f = std::fs::File::open(file).map_err(|e| FileError::io(file, e))?;
    // Checked again on what was opened, in case the name was swapped in between.
    match f.metadata() {
        Ok(m) if m.is_file() => Ok(f),
        Ok(_) => Err(refuse()),
        Err(e) => Err(FileError::io(file, e)),
    }
}
