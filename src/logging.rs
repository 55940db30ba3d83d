//! Logging to a file with `tracing`: stderr is for the user's errors, the terminal for the TUI.

use std::path::Path;

/// Install a file subscriber. Returns the guard that flushes the log on drop; failure to open the
/// log is not fatal (the command still runs, without a log), but it is reported once on stderr.
pub fn init(path: &Path) -> Option<tracing_appender::non_blocking::WorkerGuard> {
    let dir = path.parent()?;
    if let Err(e) = std::fs::create_dir_all(dir) {
        eprintln!(
            "warning: cannot create log directory {}: {e}",
            dir.display()
        );
        return None;
    }
    let file = match std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(path)
    {
        Ok(f) => f,
        Err(e) => {
            eprintln!("warning: cannot open log file {}: {e}", path.display());
            return None;
        }
    };
    let (writer, guard) = tracing_appender::non_blocking(file);
    let filter = tracing_subscriber::EnvFilter::try_from_env("TINTLAB_LOG")
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info"));
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(writer)
        .with_ansi(false)
        .try_init();
    Some(guard)
}
