//! The data files the binary carries (pigment set, recipes, demo lab, reflectance tables) and
//! the rule that finds them: a lab's own copy under [`crate::paths::lab_data_dir`] (same
//! relative path) when it exists, else the copy embedded at compile time. Nothing is read from
//! the source tree the binary was built from. Fonts, colour tables, band definitions and sheet
//! templates are embedded by the crates that use them.

use std::borrow::Cow;
use std::path::{Path, PathBuf};

use anyhow::{Context as _, Result};
use serde::Serialize;
use tintlab_model::{PigmentSet, Recipe};

/// One shipped file: its path relative to a data directory and its embedded bytes.
#[derive(Debug, Clone, Copy)]
pub struct ShippedFile {
    /// Relative to the data directory, e.g. `pigments/papas2013-table1.json`.
    pub name: &'static str,
    /// What it is, for `tintlab info` and errors.
    pub what: &'static str,
    embedded: &'static [u8],
}

/// Where a shipped file came from.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case", tag = "kind", content = "path")]
pub enum Source {
    /// The lab's own copy in its data directory.
    Lab(PathBuf),
    /// The copy embedded in the binary.
    Embedded,
}

impl std::fmt::Display for Source {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Source::Lab(p) => write!(f, "{}", p.display()),
            Source::Embedded => f.write_str("embedded"),
        }
    }
}

/// The paper's Table 1 pigment set: the demo's truth and `bench validate`'s default truth.
pub const PIGMENT_SET: ShippedFile = ShippedFile {
    name: "pigments/papas2013-table1.json",
    what: "pigment set (paper Table 1)",
    embedded: include_bytes!("../data/pigments/papas2013-table1.json"),
};

/// The paper's Table 2 recipes (the demo lab's recipes).
pub const RECIPES: ShippedFile = ShippedFile {
    name: "recipes/papas2013-table2.json",
    what: "recipes (paper Table 2)",
    embedded: include_bytes!("../data/recipes/papas2013-table2.json"),
};

/// The demo lab's dilution database (see [`crate::demo::dilution`]).
pub const DEMO_DATABASE: ShippedFile = ShippedFile {
    name: crate::demo::dilution::DATABASE_FILE,
    what: "demo dilution database",
    embedded: include_bytes!("../data/demo/dilution-database.json.gz"),
};

/// The demo lab's simulated targets (see [`crate::demo`]).
pub const DEMO_TARGETS: ShippedFile = ShippedFile {
    name: crate::demo::TARGETS_FILE,
    what: "demo targets",
    embedded: include_bytes!("../data/demo/targets.json"),
};

/// The Monte Carlo reflectance tables; the fit library finds them by the same rule
/// ([`tintlab_fit::forward::tables_in`]) and the optics crate embeds them.
pub const REFLECTANCE_TABLES: ShippedFile = ShippedFile {
    name: tintlab_fit::forward::SHIPPED_TABLE,
    what: "reflectance tables",
    embedded: tintlab_optics::reflectance_table::SHIPPED_JSON.as_bytes(),
};

/// Every shipped file, for `tintlab info`.
pub const ALL: [ShippedFile; 5] = [
    REFLECTANCE_TABLES,
    PIGMENT_SET,
    RECIPES,
    DEMO_DATABASE,
    DEMO_TARGETS,
];

impl ShippedFile {
    /// The lab's copy in `data_dir` when it exists, else the embedded one.
    pub fn source(&self, data_dir: &Path) -> Source {
        let path = data_dir.join(self.name);
        if path.is_file() {
            Source::Lab(path)
        } else {
            Source::Embedded
        }
    }

    /// The file's bytes and where they came from.
    pub fn read(&self, data_dir: &Path) -> Result<(Cow<'static, [u8]>, Source)> {
        match self.source(data_dir) {
            Source::Lab(path) => {
                let bytes = std::fs::read(&path)
                    .with_context(|| format!("cannot read the {} {}", self.what, path.display()))?;
                Ok((Cow::Owned(bytes), Source::Lab(path)))
            }
            Source::Embedded => Ok((Cow::Borrowed(self.embedded), Source::Embedded)),
        }
    }

    /// The file as UTF-8 text.
    pub fn read_text(&self, data_dir: &Path) -> Result<(String, Source)> {
        let (bytes, source) = self.read(data_dir)?;
        let text = String::from_utf8(bytes.into_owned())
            .with_context(|| format!("the {} {source} is not UTF-8 text", self.what))?;
        Ok((text, source))
    }
}

/// The shipped pigment set ([`PIGMENT_SET`]), validated.
pub fn pigment_set(data_dir: &Path) -> Result<(PigmentSet, Source)> {
    let (text, source) = PIGMENT_SET.read_text(data_dir)?;
    let set = PigmentSet::from_json_str(&text, &source.to_string())?;
    Ok((set, source))
}

/// The shipped recipes ([`RECIPES`]).
pub fn recipes(data_dir: &Path) -> Result<(Vec<Recipe>, Source)> {
    let (text, source) = RECIPES.read_text(data_dir)?;
    let recipes = Recipe::many_from_json_str(&text, &source.to_string())?;
    Ok((recipes, source))
}
