//! `tintlab completions SHELL` (a completion script for the shell) and `tintlab man` (the man
//! page, roff), both made from the command line's own definition so they never drift from it.

use anyhow::{Context as _, Result};
use clap::{Args, CommandFactory};

use super::Cli;

#[derive(Debug, Args)]
pub struct CompletionsArgs {
    /// The shell: bash, zsh, fish, elvish or powershell. Load it with e.g.
    /// `source <(tintlab completions bash)`.
    #[arg(value_enum)]
    pub shell: clap_complete::Shell,
}

#[derive(Debug, Args)]
pub struct ManArgs {}

pub fn completions(a: &CompletionsArgs) -> Result<()> {
    let mut cmd = Cli::command();
    let mut out = Vec::new();
    clap_complete::generate(a.shell, &mut cmd, "tintlab", &mut out);
    super::print_stdout(
        String::from_utf8(out)
            .context("the completion script is not UTF-8")?
            .trim_end(),
    )
}

pub fn man(_a: &ManArgs) -> Result<()> {
    let mut out = Vec::new();
    clap_mangen::Man::new(Cli::command())
        .render(&mut out)
        .context("rendering the man page")?;
    super::print_stdout(
        String::from_utf8(out)
            .context("the man page is not UTF-8")?
            .trim_end(),
    )
}
