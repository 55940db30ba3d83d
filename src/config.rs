//! The lab's defaults file: `config.toml` in the platform's configuration directory (XDG:
//! `~/.config/tintlab/config.toml`; `TINTLAB_CONFIG` names another file). It holds defaults a
//! bench PC keeps between runs: the operator (`stock` commands), the paper size (`sheet`) and
//! the pigment set (`recipe` with `--db`). A command line flag wins over the environment variable, which wins over this
//! file, which wins over the built-in default. An unknown key or a value of the wrong type is
//! an error naming the file, never silently ignored.

use std::path::{Path, PathBuf};

use anyhow::{Context as _, Result};
use serde::{Deserialize, Serialize};

/// The file's keys (all optional).
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Config {
    /// Who weighs and records (`--operator`, `TINTLAB_OPERATOR`).
    pub operator: Option<String>,
    /// Paper size of printed sheets, `a4` or `letter` (`--paper`).
    pub paper: Option<String>,
    /// The lab's pigment set by name (`--pigment-set`).
    pub pigment_set: Option<String>,
}

/// Where the file is looked for: `TINTLAB_CONFIG`, else the platform's config directory.
pub fn path() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("TINTLAB_CONFIG") {
        return Some(PathBuf::from(p));
    }
    directories::ProjectDirs::from("org", "tintlab", "tintlab")
        .map(|d| d.config_dir().join("config.toml"))
}

impl Config {
    /// The file at [`path`]; none there is the empty configuration.
    pub fn load() -> Result<Config> {
        match path() {
            Some(p) if p.exists() => Config::read(&p),
            _ => Ok(Config::default()),
        }
    }

    /// Parse the file at `path`.
    pub fn read(path: &Path) -> Result<Config> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("cannot read the configuration {}", path.display()))?;
        toml::from_str(&text).with_context(|| {
            format!(
                "the configuration {} is not valid (keys: operator, paper, pigment_set)",
                path.display()
            )
        })
    }
}

/// `flag_or_env` (clap has already put the flag over the environment), else the file's
/// `file`, else `None` for the built-in default.
pub fn pick(flag_or_env: Option<&str>, file: Option<&str>) -> Option<String> {
    flag_or_env.or(file).map(str::to_string)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flag_or_environment_beats_the_file_which_beats_nothing() {
        assert_eq!(pick(Some("flag"), Some("file")).as_deref(), Some("flag"));
        assert_eq!(pick(None, Some("file")).as_deref(), Some("file"));
        assert_eq!(pick(None, None), None);
    }

    #[test]
    fn the_file_parses_and_refuses_unknown_keys() {
        let c: Config = toml::from_str("operator = \"ana\"\npaper = \"letter\"\n").unwrap();
        assert_eq!(c.operator.as_deref(), Some("ana"));
        assert_eq!(c.paper.as_deref(), Some("letter"));
        assert!(toml::from_str::<Config>("operater = \"ana\"\n").is_err());
    }
}
