//! Typed errors of the measurement crate. Every error about a file names the file and says what
//! to do about it; nothing in this crate panics on bad input.

use std::path::{Path, PathBuf};

use thiserror::Error;

#[derive(Debug, Error)]
pub enum MeasureError {
    /// The file could not be opened, read or written at all.
    #[error("cannot access {path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    /// The file was read but its content is wrong; `message` says what and what to do.
    #[error("{path}: {message}")]
    File { path: PathBuf, message: String },
    /// A bad argument or value that does not come from one file.
    #[error("{0}")]
    Invalid(String),
    #[error(transparent)]
    Optics(#[from] tintlab_optics::OpticsError),
    /// A file refused before it was read (not a regular file, over a size limit).
    #[error(transparent)]
    Files(#[from] tintlab_files::FileError),
}

pub type Result<T, E = MeasureError> = std::result::Result<T, E>;

impl MeasureError {
    pub fn file(path: impl AsRef<Path>, message: impl Into<String>) -> Self {
        MeasureError::File {
            path: path.as_ref().to_path_buf(),
            message: message.into(),
        }
    }
    pub fn io(path: impl AsRef<Path>, source: std::io::Error) -> Self {
        MeasureError::Io {
            path: path.as_ref().to_path_buf(),
            source,
        }
    }
    /// Re-attach an error that was raised without a file to the file it came from.
    pub fn in_file(self, path: impl AsRef<Path>) -> Self {
        match self {
            MeasureError::Invalid(message) => MeasureError::file(path, message),
            other => other,
        }
    }
}

/// Read a whole text file, naming it in the error; a FIFO, device or a file over
/// [`crate::limits::MAX_TEXT_FILE_BYTES`] is refused before it is opened.
pub fn read_to_string(path: &Path) -> Result<String> {
    crate::limits::read_text(path)
}
