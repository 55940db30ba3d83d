//! Where a lab lives. This build stores labs in SQLite files only; a `--db` value that is a URL
//! (`postgresql://host/lab`, or any `scheme://`) names a database server, which is recognised
//! here, in one place, so that a server backend can plug in later, and refused with a clear
//! error instead of being taken for a file name.

use std::path::Path;

use crate::error::{Result, StoreError};

/// What a `--db` value names.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Location<'a> {
    /// A SQLite file on this machine.
    SqliteFile(&'a Path),
    /// A database server URL; `scheme` is what comes before `://`.
    Url { scheme: String },
}

/// Classify a `--db` value: `scheme://...` (a scheme of letters, digits, `+`, `-`, `.`, starting
/// with a letter) is a URL, anything else a file path.
pub fn classify(db: &Path) -> Location<'_> {
    if let Some(text) = db.to_str() {
        if let Some((scheme, _)) = text.split_once("://") {
            let valid = scheme
                .chars()
                .next()
                .is_some_and(|c| c.is_ascii_alphabetic())
                && scheme
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || matches!(c, '+' | '-' | '.'));
            if valid {
                return Location::Url {
                    scheme: scheme.to_ascii_lowercase(),
                };
            }
        }
    }
    Location::SqliteFile(db)
}

/// The SQLite file `db` names, or the error for a URL.
pub fn sqlite_file(db: &Path) -> Result<&Path> {
    match classify(db) {
        Location::SqliteFile(p) => Ok(p),
        Location::Url { scheme } => Err(StoreError::UnsupportedLocation {
            location: db.display().to_string(),
            scheme,
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn urls_are_not_files() {
        for (s, scheme) in [
            ("postgresql://host/lab", "postgresql"),
            ("postgres://u@h:5432/lab", "postgres"),
            ("MySQL://x", "mysql"),
            ("sqlite+file://a", "sqlite+file"),
        ] {
            assert_eq!(
                classify(Path::new(s)),
                Location::Url {
                    scheme: scheme.into()
                }
            );
        }
        for s in ["lab.sqlite", "/tmp/a://b", "./x://y", "1abc://z", "dir/lab"] {
            assert_eq!(
                classify(Path::new(s)),
                Location::SqliteFile(Path::new(s)),
                "{s}"
            );
        }
        let e = sqlite_file(Path::new("postgresql://host/lab")).unwrap_err();
        assert!(
            e.to_string().contains("PostgreSQL is not available yet"),
            "{e}"
        );
    }
}
