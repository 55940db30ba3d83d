//! The device's five LED bands. Band names are the keys of every per-band map in our files.

use serde::{Deserialize, Serialize};

/// One of the measurement device's LED bands (paper section 5).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Band {
    Blue,
    Cyan,
    Green,
    Orange,
    Red,
}

/// The bands in wavelength order, as the arrays of a pigment set list them.
pub const BANDS: [Band; 5] = [Band::Blue, Band::Cyan, Band::Green, Band::Orange, Band::Red];

impl Band {
    pub fn name(self) -> &'static str {
        match self {
            Band::Blue => "blue",
            Band::Cyan => "cyan",
            Band::Green => "green",
            Band::Orange => "orange",
            Band::Red => "red",
        }
    }

    pub fn index(self) -> usize {
        self as usize
    }

    pub fn parse(name: &str) -> Option<Band> {
        BANDS.iter().copied().find(|b| b.name() == name)
    }
}

impl std::fmt::Display for Band {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}
