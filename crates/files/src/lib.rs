//! tintlab-files: the one home of how tintlab writes output files and opens input files.
//!
//! Outputs: every command that writes a file goes through [`write_output`] (or one of its
//! forms). The file is written to a temporary file in the destination's directory, flushed to
//! disk (`fsync`), and renamed over the destination, so a full disk or a kill never leaves a
//! truncated output: the destination holds either its old content or the complete new one. An
//! existing destination is refused unless the caller passes [`Overwrite::Replace`] (the
//! commands' `--force`), and a destination that is one of the command's inputs is always
//! refused.
//!
//! Inputs: [`check_input`] refuses anything that is not a regular file (a FIFO would block the
//! reader forever, a device could be endless) before it is opened, and [`check_size`] refuses a
//! file larger than a stated limit.

use std::fs::File;
use std::io::{self, Write};
use std::path::{Path, PathBuf};

use thiserror::Error;

/// Why a file could not be written or read.
#[derive(Debug, Error)]
pub enum FileError {
    #[error("{path} already exists; pass --force to replace it, or choose another output path")]
    Exists { path: PathBuf },
    #[error("{path} is one of this command's inputs; write the output to another file")]
    IsInput { path: PathBuf },
    #[error("{path} is {kind}, not a regular file; give the path of a regular file")]
    NotRegular { path: PathBuf, kind: &'static str },
    #[error("{path} is {bytes} bytes, over tintlab's limit of {limit} bytes for {what}; check that this is the right file")]
    TooLarge {
        path: PathBuf,
        bytes: u64,
        limit: u64,
        what: &'static str,
    },
    #[error("cannot {action} {path}: {source}")]
    Io {
        action: &'static str,
        path: PathBuf,
        source: io::Error,
    },
}

pub type Result<T, E = FileError> = std::result::Result<T, E>;

fn io_err<'p>(action: &'static str, path: &'p Path) -> impl FnOnce(io::Error) -> FileError + 'p {
    move |source| FileError::Io {
        action,
        path: path.to_path_buf(),
        source,
    }
}

/// What to do when the destination exists already.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Overwrite {
    /// Refuse (the default of every command).
    Refuse,
    /// Replace it (`--force`).
    Replace,
}

impl Overwrite {
    /// `--force` given or not.
    pub fn from_force(force: bool) -> Overwrite {
        if force {
            Overwrite::Replace
        } else {
            Overwrite::Refuse
        }
    }
}

/// Where an output goes and under which rules.
#[derive(Debug, Clone)]
pub struct Output<'a> {
    pub path: &'a Path,
    pub overwrite: Overwrite,
    /// The command's input files and folders: the output may be none of them nor lie inside a
    /// folder among them that the command reads as a whole (a capture folder).
    pub inputs: &'a [&'a Path],
}

impl<'a> Output<'a> {
    pub fn new(path: &'a Path, overwrite: Overwrite) -> Output<'a> {
        Output {
            path,
            overwrite,
            inputs: &[],
        }
    }

    pub fn with_inputs(mut self, inputs: &'a [&'a Path]) -> Output<'a> {
        self.inputs = inputs;
        self
    }

    /// Check the rules without writing: call it before expensive work, so a refused output
    /// costs nothing. [`write_output`] checks again.
    pub fn check(&self) -> Result<()> {
        if self.inputs.iter().any(|input| same_file(self.path, input)) {
            return Err(FileError::IsInput {
                path: self.path.to_path_buf(),
            });
        }
        match std::fs::symlink_metadata(self.path) {
            Ok(meta) => {
                if meta.is_dir() {
                    return Err(FileError::NotRegular {
                        path: self.path.to_path_buf(),
                        kind: "a directory",
                    });
                }
                if self.overwrite == Overwrite::Refuse {
                    return Err(FileError::Exists {
                        path: self.path.to_path_buf(),
                    });
                }
                let target = std::fs::metadata(self.path).ok();
                if let Some(t) = target {
                    if !t.is_file() {
                        return Err(FileError::NotRegular {
                            path: self.path.to_path_buf(),
                            kind: kind_of(&t),
                        });
                    }
                }
                Ok(())
            }
            Err(e) if e.kind() == io::ErrorKind::NotFound => Ok(()),
            Err(e) => Err(io_err("inspect", self.path)(e)),
        }
    }
}

/// Whether `a` and `b` name the same file (after symlinks; false when either does not exist).
pub fn same_file(a: &Path, b: &Path) -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        if let (Ok(ma), Ok(mb)) = (std::fs::metadata(a), std::fs::metadata(b)) {
            return ma.dev() == mb.dev() && ma.ino() == mb.ino();
        }
        false
    }
    #[cfg(not(unix))]
    {
        match (a.canonicalize(), b.canonicalize()) {
            (Ok(x), Ok(y)) => x == y,
            _ => false,
        }
    }
}

fn kind_of(meta: &std::fs::Metadata) -> &'static str {
    if meta.is_dir() {
        return "a directory";
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        let t = meta.file_type();
        if t.is_fifo() {
            return "a FIFO (named pipe)";
        }
        if t.is_char_device() {
            return "a character device";
        }
        if t.is_block_device() {
            return "a block device";
        }
        if t.is_socket() {
            return "a socket";
        }
    }
    "not a regular file"
}

/// Write `out` atomically; `write` gets the open temporary file and writes the whole content.
pub fn write_output(
    out: &Output<'_>,
    write: impl FnOnce(&mut File) -> io::Result<()>,
) -> Result<()> {
    write_output_via_path(out, |tmp| {
        let mut f = std::fs::OpenOptions::new()
            .write(true)
            .truncate(true)
            .open(tmp)
            .map_err(io_err("write", out.path))?;
        write(&mut f)
            .and_then(|()| f.flush())
            .map_err(io_err("write", out.path))
    })
}

/// Write `bytes` to `out` atomically.
pub fn write_output_bytes(out: &Output<'_>, bytes: &[u8]) -> Result<()> {
    write_output(out, |f| f.write_all(bytes))
}

/// The form for writers that need a path (an SQLite backup, an image encoder): `write` fills the
/// (already created, empty) temporary file at the path it is given, with its own error type.
pub fn write_output_via_path<E: From<FileError>>(
    out: &Output<'_>,
    write: impl FnOnce(&Path) -> std::result::Result<(), E>,
) -> std::result::Result<(), E> {
    out.check()?;
    let dest = out.path;
    let dir = parent_dir(dest);
    let name = dest
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "output".into());
    let tmp = tempfile::Builder::new()
        .prefix(&format!(".{name}."))
        .suffix(".tmp")
        .tempfile_in(&dir)
        .map_err(io_err("create a temporary file in", &dir))?;
    write(tmp.path())?;
    // fsync through a handle of our own: the writer may have closed its handle.
    File::open(tmp.path())
        .and_then(|f| f.sync_all())
        .map_err(io_err("flush to disk", dest))?;
    match out.overwrite {
        Overwrite::Replace => {
            tmp.persist(dest)
                .map_err(|e| io_err("replace", dest)(e.error))?;
        }
        Overwrite::Refuse => {
            tmp.persist_noclobber(dest).map_err(|e| {
                if e.error.kind() == io::ErrorKind::AlreadyExists {
                    FileError::Exists {
                        path: dest.to_path_buf(),
                    }
                } else {
                    io_err("create", dest)(e.error)
                }
            })?;
        }
    }
    sync_dir(&dir);
    Ok(())
}

fn parent_dir(p: &Path) -> PathBuf {
    match p.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// Flush a directory's entries (the rename) to disk; best effort where the platform cannot.
fn sync_dir(dir: &Path) {
    #[cfg(unix)]
    if let Ok(d) = File::open(dir) {
        let _ = d.sync_all();
    }
    #[cfg(not(unix))]
    let _ = dir;
}

/// Move an existing file aside to `<name>.<stamp>.bak` in its directory before a command
/// replaces it with one of its own (only for commands whose job is to replace a file, such as
/// `demo --seed-only`). Returns the backup's path, or None when nothing was there.
pub fn back_up_existing(path: &Path, stamp: &str) -> Result<Option<PathBuf>> {
    match std::fs::symlink_metadata(path) {
        Err(e) if e.kind() == io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(io_err("inspect", path)(e)),
        Ok(_) => {
            let name = path
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default();
            let dest = path.with_file_name(format!("{name}.{stamp}.bak"));
            if std::fs::symlink_metadata(&dest).is_ok() {
                return Err(FileError::Exists { path: dest });
            }
            std::fs::rename(path, &dest).map_err(io_err("move aside", path))?;
            sync_dir(&parent_dir(path));
            Ok(Some(dest))
        }
    }
}

/// Refuse an input that is not a regular file (after symlinks) before anything opens it: a FIFO
/// blocks its reader until someone writes, a device may never end.
pub fn check_input(path: &Path) -> Result<()> {
    let meta = std::fs::metadata(path).map_err(io_err("read", path))?;
    if meta.is_file() {
        Ok(())
    } else {
        Err(FileError::NotRegular {
            path: path.to_path_buf(),
            kind: kind_of(&meta),
        })
    }
}

/// [`check_input`] and a size limit: `what` names the kind of file the limit is for.
pub fn check_size(path: &Path, limit: u64, what: &'static str) -> Result<u64> {
    check_input(path)?;
    let bytes = std::fs::metadata(path).map_err(io_err("read", path))?.len();
    if bytes > limit {
        return Err(FileError::TooLarge {
            path: path.to_path_buf(),
            bytes,
            limit,
            what,
        });
    }
    Ok(bytes)
}

/// Read a whole regular file of at most `limit` bytes as text.
pub fn read_text_limited(path: &Path, limit: u64, what: &'static str) -> Result<String> {
    check_size(path, limit, what)?;
    std::fs::read_to_string(path).map_err(io_err("read", path))
}

/// Read a whole regular file of at most `limit` bytes.
pub fn read_limited(path: &Path, limit: u64, what: &'static str) -> Result<Vec<u8>> {
    check_size(path, limit, what)?;
    std::fs::read(path).map_err(io_err("read", path))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn refuses_existing_unless_forced_and_replaces_atomically() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("out.json");
        write_output_bytes(&Output::new(&p, Overwrite::Refuse), b"one").unwrap();
        let e = write_output_bytes(&Output::new(&p, Overwrite::Refuse), b"two").unwrap_err();
        assert!(
            e.to_string().contains("already exists; pass --force"),
            "{e}"
        );
        assert_eq!(std::fs::read(&p).unwrap(), b"one");
        write_output_bytes(&Output::new(&p, Overwrite::Replace), b"two").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"two");
        // no temporary file left behind
        let names: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
        assert_eq!(names.len(), 1);
    }

    #[test]
    fn refuses_an_input_even_with_force() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("capture.toml");
        std::fs::write(&p, "x").unwrap();
        let inputs = [p.as_path()];
        let e = write_output_bytes(
            &Output::new(&p, Overwrite::Replace).with_inputs(&inputs),
            b"y",
        )
        .unwrap_err();
        assert!(matches!(e, FileError::IsInput { .. }), "{e}");
        assert_eq!(std::fs::read(&p).unwrap(), b"x");
    }

    #[test]
    fn a_failed_writer_leaves_the_old_file() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("plan.json");
        std::fs::write(&p, "old").unwrap();
        let e = write_output(&Output::new(&p, Overwrite::Replace), |f| {
            f.write_all(b"partial")?;
            Err(io::Error::other("disk full"))
        })
        .unwrap_err();
        assert!(e.to_string().contains("disk full"), "{e}");
        assert_eq!(std::fs::read(&p).unwrap(), b"old");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[cfg(unix)]
    #[test]
    fn a_fifo_input_is_refused_before_opening() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("frame.png");
        let st = std::process::Command::new("mkfifo")
            .arg(&p)
            .status()
            .unwrap();
        assert!(st.success());
        let e = check_input(&p).unwrap_err();
        assert!(e.to_string().contains("FIFO"), "{e}");
    }

    #[test]
    fn size_limit_names_the_limit() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("m.json");
        std::fs::write(&p, vec![b' '; 100]).unwrap();
        let e = check_size(&p, 10, "a Measurement JSON file").unwrap_err();
        assert_eq!(
            e.to_string(),
            format!(
                "{} is 100 bytes, over tintlab's limit of 10 bytes for a Measurement JSON file; check that this is the right file",
                p.display()
            )
        );
    }

    #[test]
    fn backup_moves_aside() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("lab.sqlite");
        assert_eq!(back_up_existing(&p, "s").unwrap(), None);
        std::fs::write(&p, "real lab").unwrap();
        let b = back_up_existing(&p, "s").unwrap().unwrap();
        assert_eq!(std::fs::read(&b).unwrap(), b"real lab");
        assert!(!p.exists());
    }
}
