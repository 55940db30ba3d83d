//! Pigment sets: per-band reduced scattering and absorption coefficients per unit mass fraction
//! (1/mm), for each pigment and the base silicone. A mixture's coefficients are the
//! concentration-weighted sums over the pigments and the base (base fraction = 1 - sum of pigment
//! fractions), band by band (docs/architecture.md, "Optical conventions").

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::{Band, ModelError, BANDS};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PigmentCoefficients {
    /// Reduced scattering sigma_s' per band, 1/mm per unit mass fraction.
    pub sigma_s: Vec<f64>,
    /// Absorption sigma_a per band, 1/mm per unit mass fraction.
    pub sigma_a: Vec<f64>,
}

/// The pigment set file (docs/architecture.md, "Pigment set JSON"). `pigments` must contain `base`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PigmentSet {
    pub name: String,
    #[serde(default = "default_eta")]
    pub eta: f64,
    pub bands: Vec<Band>,
    #[serde(default = "default_units")]
    pub units: String,
    #[serde(default = "default_max_total")]
    pub max_total_fraction: f64,
    pub pigments: BTreeMap<String, PigmentCoefficients>,
    /// Where the numbers come from (a citation, or the fit that produced them).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub source: Option<String>,
}

fn default_eta() -> f64 {
    1.41
}
fn default_units() -> String {
    "1/mm per unit mass fraction".into()
}
fn default_max_total() -> f64 {
    0.05
}

/// Per-band optical coefficients of one mixture (reduced, 1/mm).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MixCoefficients {
    pub sigma_s: Vec<f64>,
    pub sigma_a: Vec<f64>,
}

impl MixCoefficients {
    pub fn sigma_t(&self, band: usize) -> f64 {
        self.sigma_s[band] + self.sigma_a[band]
    }
    /// Reduced albedo; 0 for a medium that neither scatters nor absorbs.
    pub fn albedo(&self, band: usize) -> f64 {
        let t = self.sigma_t(band);
        if t > 0.0 {
            self.sigma_s[band] / t
        } else {
            0.0
        }
    }
}

impl PigmentSet {
    pub const BASE: &'static str = "base";

    pub fn read(path: &std::path::Path) -> Result<PigmentSet, ModelError> {
        let set: PigmentSet = crate::read_json(path, "pigment set")?;
        set.validate()
            .map_err(|e| ModelError::Invalid(format!("{}: {e}", path.display())))?;
        Ok(set)
    }

    /// Parse and validate a pigment set's JSON that came from `origin` (named in errors).
    pub fn from_json_str(text: &str, origin: &str) -> Result<PigmentSet, ModelError> {
        let set: PigmentSet = crate::parse_json(text, origin, "pigment set")?;
        set.validate()
            .map_err(|e| ModelError::Invalid(format!("{origin}: {e}")))?;
        Ok(set)
    }

    /// Names of the pigments (everything except the base), sorted.
    pub fn pigment_names(&self) -> Vec<&str> {
        self.pigments
            .keys()
            .map(String::as_str)
            .filter(|n| *n != Self::BASE)
            .collect()
    }

    pub fn validate(&self) -> Result<(), ModelError> {
        if self.bands.is_empty() {
            return Err(ModelError::Invalid("pigment set has no bands".into()));
        }
        if !(self.eta.is_finite() && self.eta >= 1.0 && self.eta < 3.0) {
            return Err(ModelError::Invalid(format!(
                "eta = {} is not a plausible refractive index (1 to 3)",
                self.eta
            )));
        }
        if !(self.max_total_fraction > 0.0 && self.max_total_fraction <= 1.0) {
            return Err(ModelError::Invalid(format!(
                "max_total_fraction = {} must be in (0, 1] (mass fraction, 0.05 = 5 %)",
                self.max_total_fraction
            )));
        }
        if !self.pigments.contains_key(Self::BASE) {
            return Err(ModelError::Invalid(
                "pigment set has no 'base' entry (the clear silicone)".into(),
            ));
        }
        for (name, c) in &self.pigments {
            for (what, v) in [("sigma_s", &c.sigma_s), ("sigma_a", &c.sigma_a)] {
                if v.len() != self.bands.len() {
                    return Err(ModelError::Invalid(format!(
                        "pigment '{name}': {what} has {} values but the set has {} bands",
                        v.len(),
                        self.bands.len()
                    )));
                }
                if let Some(x) = v.iter().find(|x| !x.is_finite() || **x < 0.0) {
                    return Err(ModelError::Invalid(format!("pigment '{name}': {what} contains {x}; coefficients must be finite and >= 0")));
                }
            }
        }
        Ok(())
    }

    /// True when the set uses the device's five bands in order.
    pub fn has_standard_bands(&self) -> bool {
        self.bands == BANDS
    }

    /// Coefficients of a mixture with the given pigment mass fractions (base fills the rest).
    /// Unknown pigment names are an error, so a typo never silently drops a pigment.
    pub fn mix(&self, fractions: &BTreeMap<String, f64>) -> Result<MixCoefficients, ModelError> {
        let n = self.bands.len();
        let mut sigma_s = vec![0.0; n];
        let mut sigma_a = vec![0.0; n];
        let mut total = 0.0;
        for (name, &f) in fractions {
            if name == Self::BASE {
                return Err(ModelError::Invalid(
                    "a recipe must not list 'base': it is the remainder".into(),
                ));
            }
            let c = self.pigments.get(name).ok_or_else(|| {
                ModelError::Invalid(format!(
                    "unknown pigment '{name}'; this pigment set has: {}",
                    self.pigment_names().join(", ")
                ))
            })?;
            total += f;
            for b in 0..n {
                sigma_s[b] += f * c.sigma_s[b];
                sigma_a[b] += f * c.sigma_a[b];
            }
        }
        let base = &self.pigments[Self::BASE];
        let fb = 1.0 - total;
        for b in 0..n {
            sigma_s[b] += fb * base.sigma_s[b];
            sigma_a[b] += fb * base.sigma_a[b];
        }
        Ok(MixCoefficients { sigma_s, sigma_a })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn shipped() -> PigmentSet {
        let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../data/pigments/papas2013-table1.json");
        PigmentSet::read(&p).unwrap()
    }

    #[test]
    fn shipped_table1_parses_and_mixes_like_the_notes_say() {
        let set = shipped();
        assert!(set.has_standard_bands());
        // docs/architecture.md ("Optical conventions"): 0.2 % white gives sigma_s' = 0.002 * 848.9 = 1.70 /mm in blue, plus base.
        let mix = set.mix(&[("white".to_string(), 0.002)].into()).unwrap();
        let expected = 0.002 * 848.9 + 0.998 * 0.078;
        assert!(
            (mix.sigma_s[0] - expected).abs() < 1e-12,
            "{}",
            mix.sigma_s[0]
        );
        assert!((mix.sigma_a[0] - 0.998 * 0.002).abs() < 1e-12);
    }

    #[test]
    fn unknown_pigment_is_an_error() {
        let set = shipped();
        let err = set
            .mix(&[("whte".to_string(), 0.002)].into())
            .unwrap_err()
            .to_string();
        assert!(err.contains("unknown pigment 'whte'"), "{err}");
    }
}
