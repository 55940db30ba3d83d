//! Where tintlab keeps its files: the lab database, logs and the shipped data directory.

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

/// The shipped `data/` directory (tables, pigment sets, band definitions). `TINTLAB_DATA`
/// overrides it; otherwise the copy beside the sources this binary was built from.
pub fn shipped_data_dir() -> PathBuf {
    if let Some(dir) = std::env::var_os("TINTLAB_DATA") {
        return PathBuf::from(dir);
    }
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("data")
}
