//! Where an output goes, and writing it so that a failure leaves nothing half-written.
//!
//! knack writes regular files only. A file is written into a temporary file beside its target
//! and renamed over it once complete, so a reader never sees a partial file and a failure
//! leaves the old one untouched. `-` (or `/dev/stdout`) means standard output and `/dev/null`
//! discards. Any other
//! special file (a FIFO, a device, a socket) or a directory is refused: renaming a temporary
//! file over it would replace it with a regular file (as root, over `/dev/null`, every program
//! on the machine would then write into that file). A symbolic link is followed: its target is
//! what gets written.

use crate::FileError;
use std::fs::File;
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};

/// Where an output goes.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Destination {
    /// Standard output (`-`).
    Stdout,
    /// Nowhere (`/dev/null`).
    Discard,
    /// A regular file, which may not exist yet (a symbolic link is resolved to its target).
    File(PathBuf),
}

impl Destination {
    /// Checks where `arg` points and what is there.
    pub fn of(arg: &Path) -> Result<Self, FileError> {
        if arg.as_os_str() == "-" || arg == Path::new("/dev/stdout") {
            return Ok(Destination::Stdout);
        }
        let target = resolve(arg)?;
        match std::fs::metadata(&target) {
            Ok(m) if m.is_file() => Ok(Destination::File(target)),
            Ok(m) if is_null_device(&m) => Ok(Destination::Discard),
            Ok(m) => Err(FileError::unusable(
                arg,
                format!(
                    "is {}; knack writes regular files only (`-` is standard output)",
                    kind(&m)
                ),
            )),
            Err(e) if e.kind() == io::ErrorKind::NotFound => Ok(Destination::File(target)),
            Err(e) => Err(FileError::io(arg, e)),
        }
    }

    /// The file written, if it is one.
    pub fn file(&self) -> Option<&Path> {
        match self {
            Destination::File(f) => Some(f),
            _ => None,
        }
    }
}

impl std::fmt::Display for Destination {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Destination::Stdout => write!(f, "standard output"),
            Destination::Discard => write!(f, "/dev/null"),
            Destination::File(p) => write!(f, "{}", p.display()),
        }
    }
}

/// `arg` with every symbolic link on the way resolved (the file itself need not exist).
fn resolve(arg: &Path) -> Result<PathBuf, FileError> {
    let mut path = arg.to_path_buf();
    for _ in 0..40 {
        match std::fs::symlink_metadata(&path) {
            Ok(m) if m.file_type().is_symlink() => {
                let link = std::fs::read_link(&path).map_err(|e| FileError::io(arg, e))?;
                path = match path.parent() {
                    Some(dir) => dir.join(link),
                    None => link,
                };
            }
            _ => return Ok(path),
        }
    }
    Err(FileError::unusable(
        arg,
        "too many levels of symbolic links",
    ))
}

/// The same device as `/dev/null`, under whatever name.
fn is_null_device(m: &std::fs::Metadata) -> bool {
    use std::os::unix::fs::{FileTypeExt, MetadataExt};
    m.file_type().is_char_device()
        && std::fs::metadata("/dev/null").is_ok_and(|null| null.rdev() == m.rdev())
}

fn kind(m: &std::fs::Metadata) -> &'static str {
    use std::os::unix::fs::FileTypeExt;
    let t = m.file_type();
    if t.is_dir() {
        "a directory"
    } else if t.is_fifo() {
        "a FIFO"
    } else if t.is_char_device() || t.is_block_device() {
        "a device"
    } else if t.is_socket() {
        "a socket"
    } else {
        "not a regular file"
    }
}

/// An output being written. Its bytes become visible only through [`Staged::commit`]: a file's
/// temporary file is renamed over the target then, and removed if the `Staged` is dropped
/// uncommitted (standard output is written as it goes).
pub struct Staged {
    sink: Sink,
    destination: Destination,
}

enum Sink {
    Stdout(BufWriter<io::Stdout>),
    Discard,
    File {
        tmp: PathBuf,
        writer: Option<BufWriter<File>>,
    },
}

/// Buffered output is flushed in pieces of this size.
const BUFFER: usize = 1 << 16;

/// The folder `path` lies in (`.` for a bare name).
pub fn folder_of(path: &Path) -> &Path {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    }
}

/// True when `pid` (as written in a leftover's name) names a process that is no longer alive
/// (Linux: no `/proc/PID`). False when it cannot tell: not a pid, or no `/proc`.
pub fn dead_process(pid: &str) -> bool {
    Path::new("/proc/self").exists()
        && pid
            .parse::<u32>()
            .is_ok_and(|pid| !Path::new(&format!("/proc/{pid}")).exists())
}

/// Removes `.NAME.tmp-PID` files beside `target` whose process is no longer alive: what a run
/// killed while it wrote `target` left.
fn sweep_dead_runs(target: &Path, name: &str) {
    let prefix = format!(".{name}.tmp-");
    let Ok(entries) = std::fs::read_dir(folder_of(target)) else {
        return;
    };
    for entry in entries.filter_map(Result::ok) {
        let file = entry.file_name();
        let left = file.to_str().and_then(|f| f.strip_prefix(&prefix));
        if left.is_some_and(dead_process) {
            let _ = std::fs::remove_file(entry.path());
        }
    }
}

impl Staged {
    /// Starts writing to `destination`.
    pub fn create(destination: &Destination) -> Result<Self, FileError> {
        let sink = match destination {
            Destination::Stdout => Sink::Stdout(BufWriter::with_capacity(BUFFER, io::stdout())),
            Destination::Discard => Sink::Discard,
            Destination::File(target) => {
                let name = target
                    .file_name()
                    .map(|n| n.to_string_lossy().into_owned())
                    .unwrap_or_default();
                let tmp = target.with_file_name(format!(".{name}.tmp-{}", std::process::id()));
                // Leftovers of killed runs go first (this pid's too); the new file is made
                // afresh, never opened through a link planted under its name.
                sweep_dead_runs(target, &name);
                let _ = std::fs::remove_file(&tmp);
                let file = std::fs::OpenOptions::new()
                    .write(true)
                    .create_new(true)
                    .open(&tmp)
                    .map_err(|e| FileError::io(target, e))?;
                Sink::File {
                    tmp,
                    writer: Some(BufWriter::with_capacity(BUFFER, file)),
                }
            }
        };
        Ok(Self {
            sink,
            destination: destination.clone(),
        })
    }

    /// Where it goes.
    pub fn destination(&self) -> &Destination {
        &self.destination
    }

    /// An I/O error of this output, naming it.
    pub fn error(&self, e: io::Error) -> FileError {
        let name = match &self.destination {
            Destination::File(f) => f.clone(),
            other => PathBuf::from(other.to_string()),
        };
        FileError::Io {
            file: name,
            error: e,
        }
    }

    /// Makes what was written visible: flushed and renamed into place. (Not synced to the
    /// disk first: the rename keeps readers from a partial file, and a sync per output would
    /// cost more than writing it.)
    pub fn commit(mut self) -> Result<(), FileError> {
        let result = match &mut self.sink {
            Sink::Stdout(w) => w.flush(),
            Sink::Discard => Ok(()),
            Sink::File { tmp, writer } => match writer.take() {
                Some(w) => w.into_inner().map_err(|e| e.into_error()).and_then(|_| {
                    match &self.destination {
                        Destination::File(target) => std::fs::rename(&*tmp, target),
                        _ => Ok(()),
                    }
                }),
                None => Ok(()),
            },
        };
        result.map_err(|e| self.error(e))
    }
}

impl Write for Staged {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        match &mut self.sink {
            Sink::Stdout(w) => w.write(buf),
            Sink::Discard => Ok(buf.len()),
            Sink::File { writer, .. } => match writer {
                Some(w) => w.write(buf),
                None => Err(io::Error::other("already committed")),
            },
        }
    }

    fn write_all(&mut self, buf: &[u8]) -> io::Result<()> {
        match &mut self.sink {
            Sink::Stdout(w) => w.write_all(buf),
            Sink::Discard => Ok(()),
            Sink::File { writer, .. } => match writer {
                Some(w) => w.write_all(buf),
                None => Err(io::Error::other("already committed")),
            },
        }
    }

    fn flush(&mut self) -> io::Result<()> {
        match &mut self.sink {
            Sink::Stdout(w) => w.flush(),
            Sink::Discard => Ok(()),
            Sink::File { writer, .. } => writer.as_mut().map_or(Ok(()), |w| w.flush()),
        }
    }
}

impl Drop for Staged {
    fn drop(&mut self) {
        if let Sink::File {
            tmp,
            writer: Some(_),
        } = &self.sink
        {
            let _ = std::fs::remove_file(tmp);
        }
    }
}

/// Writes `destination` whole through `fill`, or not at all.
pub fn write_with(
    destination: &Destination,
    fill: impl FnOnce(&mut dyn Write) -> io::Result<()>,
) -> Result<(), FileError> {
    let mut staged = Staged::create(destination)?;
    fill(&mut staged).map_err(|e| staged.error(e))?;
    staged.commit()
}

/// Writes the file or output `arg` names whole through `fill`, or not at all.
pub fn write_to(
    arg: &Path,
    fill: impl FnOnce(&mut dyn Write) -> io::Result<()>,
) -> Result<(), FileError> {
    write_with(&Destination::of(arg)?, fill)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn what_a_killed_run_left_is_swept_and_a_planted_link_is_not_followed() {
        // Invariant: a `.NAME.tmp-PID` of a dead process is gone after the next write of
        // NAME, and a symbolic link planted under this process's temp name is replaced, not
        // written through.
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("out.csv");
        let dead = dir.path().join(".out.csv.tmp-4000000000");
        std::fs::write(&dead, "half").unwrap();
        let victim = dir.path().join("victim");
        std::fs::write(&victim, "keep").unwrap();
        let planted = dir
            .path()
            .join(format!(".out.csv.tmp-{}", std::process::id()));
        std::os::unix::fs::symlink(&victim, &planted).unwrap();
        write_to(&file, |w| w.write_all(b"new")).unwrap();
        assert_eq!(std::fs::read_to_string(&file).unwrap(), "new");
        assert_eq!(std::fs::read_to_string(&victim).unwrap(), "keep");
        assert!(!dead.exists() && !planted.exists());
    }

    #[test]
    fn files_are_replaced_whole_and_special_files_are_left_alone() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("out.csv");
        write_to(&file, |w| w.write_all(b"one")).unwrap();
        let failed = write_to(&file, |w| {
            w.write_all(b"two, half")?;
            Err(io::Error::other("broke"))
        });
        assert!(failed.unwrap_err().to_string().contains("broke"));
        assert_eq!(std::fs::read(&file).unwrap(), b"one", "the old file stands");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1, "no temp");

        let link = dir.path().join("link.csv");
        std::os::unix::fs::symlink("out.csv", &link).unwrap();
        write_to(&link, |w| w.write_all(b"three")).unwrap();
        assert!(std::fs::symlink_metadata(&link).unwrap().is_symlink());
        assert_eq!(
            std::fs::read(&file).unwrap(),
            b"three",
            "the target written"
        );

        assert_eq!(
            Destination::of(Path::new("/dev/null")).unwrap(),
            Destination::Discard
        );
        write_to(Path::new("/dev/null"), |w| w.write_all(b"gone")).unwrap();
        use std::os::unix::fs::FileTypeExt;
        let null = std::fs::metadata("/dev/null").unwrap().file_type();
        assert!(null.is_char_device(), "/dev/null is still the device");
        let e = Destination::of(dir.path()).unwrap_err().to_string();
        assert!(e.contains("is a directory"), "{e}");
        let e = Destination::of(Path::new("/dev/zero"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("is a device"), "{e}");
        assert_eq!(
            Destination::of(Path::new("-")).unwrap(),
            Destination::Stdout
        );
    }
}
