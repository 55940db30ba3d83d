//! The pigments' gamut (paper section 8.3, last paragraph): a variation that needs a negative
//! fraction or more pigment than the silicone cures with is unreachable, and says which limit.

use serde::Serialize;

/// The limit a variation hit.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum GamutLimit {
    /// Pigment `pigment` would need fraction `fraction` < 0.
    NegativeFraction { pigment: String, fraction: f64 },
    /// The total pigment mass fraction `total` exceeds the cure limit `max_total_fraction`.
    CureLimit { total: f64, max_total_fraction: f64 },
    /// The step could not be reached within the colour tolerance (the model is too non-linear
    /// there); `delta_e2000` is the closest it came.
    NotConverged { delta_e2000: f64 },
    /// A translucency step that keeps the colour leaves every band's mean free path within
    /// `mean_free_path_change` (relative) of the recipe's, below the `min_change` a variation must
    /// reach: the colour-neutral space has no room to change the translucency this way.
    NoRoom {
        mean_free_path_change: f64,
        min_change: f64,
    },
}

impl std::fmt::Display for GamutLimit {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            GamutLimit::NegativeFraction { pigment, fraction } => {
                write!(f, "needs a negative {pigment} fraction ({fraction:.3e})")
            }
            GamutLimit::CureLimit {
                total,
                max_total_fraction,
            } => write!(
                f,
                "total pigment fraction {total:.4} exceeds the cure limit {max_total_fraction:.4}"
            ),
            GamutLimit::NotConverged { delta_e2000 } => {
                write!(f, "not reached (closest: Delta E00 {delta_e2000:.2})")
            }
            GamutLimit::NoRoom {
                mean_free_path_change,
                min_change,
            } => write!(
                f,
                "no room: at constant colour the mean free path changes by {:.2} % at most (less than {:.2} %)",
                100.0 * mean_free_path_change,
                100.0 * min_change
            ),
        }
    }
}

/// Fractions above -1e-12 are zero up to round-off of the linear algebra, not a negative demand.
pub const NEGATIVE_TOLERANCE: f64 = 1e-12;

/// The first limit `c` violates, if any.
pub fn check(names: &[String], c: &[f64], max_total_fraction: f64) -> Option<GamutLimit> {
    if let Some((i, &f)) = c
        .iter()
        .enumerate()
        .filter(|(_, f)| **f < -NEGATIVE_TOLERANCE)
        .min_by(|a, b| a.1.total_cmp(b.1))
    {
        return Some(GamutLimit::NegativeFraction {
            pigment: names[i].clone(),
            fraction: f,
        });
    }
    let total: f64 = c.iter().sum();
    if total > max_total_fraction {
        return Some(GamutLimit::CureLimit {
            total,
            max_total_fraction,
        });
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_the_limit() {
        let names = vec!["white".to_string(), "red".to_string()];
        assert_eq!(check(&names, &[0.01, 0.001], 0.05), None);
        assert!(matches!(
            check(&names, &[0.01, -1e-5], 0.05),
            Some(GamutLimit::NegativeFraction { ref pigment, .. }) if pigment == "red"
        ));
        assert!(matches!(
            check(&names, &[0.04, 0.02], 0.05),
            Some(GamutLimit::CureLimit { .. })
        ));
    }
}
