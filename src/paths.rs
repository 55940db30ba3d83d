//! Where tintlab keeps its files: the lab database, logs and the lab's data directory.

use std::path::PathBuf;

/// The per-user data directory (XDG: `$XDG_DATA_HOME/tintlab`, usually `~/.local/share/tintlab`).
pub fn data_dir() -> PathBuf {
    if let Some(dir) = std::env::var_os("TINTLAB_DATA_HOME") {
        return PathBuf::from(dir);
    }
    directories::ProjectDirs::from("org", "tintlab", "tintlab")
        .map(|p| p.data_dir().to_path_buf())
        .unwrap_or_else(|| std::env::temp_dir().join("tintlab"))
}

/// The default lab database, used when neither `--db` nor `TINTLAB_DB` is given.
pub fn default_db() -> PathBuf {
    data_dir().join("lab.sqlite")
}

/// The log file; the TUI owns the terminal, so logs never go to stderr.
pub fn log_file() -> PathBuf {
    data_dir().join("logs").join("tintlab.log")
}

/// The lab's data directory, whose files override the copies embedded in the binary (see
/// [`crate::shipped`]): `--data-dir` or `TINTLAB_DATA` when given, else `data/` under the
/// per-user data directory. It need not exist: then every file is the embedded one.
pub fn lab_data_dir() -> PathBuf {
    LAB_DATA_DIR
        .get()
        .cloned()
        .flatten()
        .unwrap_or_else(|| data_dir().join("data"))
}

/// `--data-dir` / `TINTLAB_DATA`, set once by the command line before any command runs.
static LAB_DATA_DIR: std::sync::OnceLock<Option<PathBuf>> = std::sync::OnceLock::new();

/// Record the data directory the command line was given (`None`: the default). Only the first
/// call counts: the process has one data directory.
pub fn set_lab_data_dir(dir: Option<PathBuf>) {
    let _ = LAB_DATA_DIR.set(dir);
}
