//! Progress on stderr for the long commands: a bar when the amount of work is known, a spinner
//! with the elapsed time when it is not. indicatif draws nothing when stderr is not a terminal,
//! so piped and scripted runs (and the tests) see no progress output.

use std::time::Duration;

/// A bar over `total` units of work, labelled `what`.
pub fn bar(total: usize, what: &str) -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::new(total as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{msg} [{elapsed_precise}] {wide_bar} {pos}/{len} (eta {eta})",
        )
        .expect("valid template"),
    );
    bar.set_message(what.to_string());
    bar
}

/// A spinner for work of unknown length; `set_message` names each phase, `finish_and_clear`
/// removes it.
pub fn spinner(what: &str) -> indicatif::ProgressBar {
    let s = indicatif::ProgressBar::new_spinner();
    s.set_style(
        indicatif::ProgressStyle::with_template("{spinner} {msg} [{elapsed_precise}]")
            .expect("valid template"),
    );
    s.set_message(what.to_string());
    s.enable_steady_tick(Duration::from_millis(200));
    s
}
