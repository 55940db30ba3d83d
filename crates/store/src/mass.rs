//! Exact mass arithmetic. The database keeps masses as integer nanograms so that sums over a
//! container's history are exact; the API speaks grams (`f64`). A balance resolves 0.1 mg at best,
//! so converting its grams to nanograms loses nothing, and a nanogram is far below the smallest
//! pigment amount the planner keeps (3 micrograms).

use crate::error::{Result, StoreError};

pub const NG_PER_G: f64 = 1e9;
/// Refuse masses above 1000 kg: no lab container holds that, so it is a typing error.
pub const MAX_MASS_G: f64 = 1e6;

/// Grams to nanograms for a mass that must be > 0 (an addition, a take).
pub fn positive_g_to_ng(what: &'static str, g: f64) -> Result<i64> {
    if !g.is_finite() || g <= 0.0 || g > MAX_MASS_G {
        return Err(StoreError::InvalidMass {
            what,
            value: g,
            rule: "> 0 and at most 1000 kg",
        });
    }
    let ng = (g * NG_PER_G).round() as i64;
    if ng < 1 {
        return Err(StoreError::InvalidMass {
            what,
            value: g,
            rule: "of at least 1 ng",
        });
    }
    Ok(ng)
}

/// Grams to nanograms for a mass that may be zero (a target, a corrected total).
pub fn nonneg_g_to_ng(what: &'static str, g: f64) -> Result<i64> {
    if !g.is_finite() || !(0.0..=MAX_MASS_G).contains(&g) {
        return Err(StoreError::InvalidMass {
            what,
            value: g,
            rule: ">= 0 and at most 1000 kg",
        });
    }
    Ok((g * NG_PER_G).round() as i64)
}

pub fn ng_to_g(ng: i64) -> f64 {
    ng as f64 / NG_PER_G
}

/// Split `take` among parts in proportion to their masses, exactly: the shares sum to `take`,
/// no share exceeds its part, and each is within 1 of the exact proportion (largest remainder,
/// ties to the earlier part). This is how a take from a mixture carries its composition along.
///
/// Requires `0 <= take <= sum(parts)` and every part `>= 0`.
pub fn split_proportional(parts: &[i64], take: i64) -> Vec<i64> {
    let total: i128 = parts.iter().map(|&p| p as i128).sum();
    assert!(
        take >= 0 && (take as i128) <= total,
        "split_proportional: take {take} outside 0..={total}"
    );
    if total == 0 {
        return vec![0; parts.len()];
    }
    let mut shares = Vec::with_capacity(parts.len());
    let mut rems = Vec::with_capacity(parts.len());
    let mut assigned: i128 = 0;
    for (i, &p) in parts.iter().enumerate() {
        let num = take as i128 * p as i128;
        let share = num / total;
        assigned += share;
        shares.push(share as i64);
        rems.push((num % total, i));
    }
    let mut leftover = take as i128 - assigned;
    // Largest remainder first; a remainder > 0 means the share is below its exact value, so
    // adding one cannot exceed the part.
    rems.sort_by(|a, b| b.0.cmp(&a.0).then(a.1.cmp(&b.1)));
    for &(rem, i) in &rems {
        if leftover == 0 {
            break;
        }
        if rem > 0 {
            shares[i] += 1;
            leftover -= 1;
        }
    }
    debug_assert_eq!(leftover, 0);
    shares
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn conversions() {
        assert_eq!(positive_g_to_ng("m", 10.25).unwrap(), 10_250_000_000);
        assert_eq!(ng_to_g(1_500_000_000), 1.5);
        assert!(positive_g_to_ng("m", -1.0).is_err());
        assert!(positive_g_to_ng("m", f64::NAN).is_err());
        assert!(positive_g_to_ng("m", 0.0).is_err());
        assert!(positive_g_to_ng("m", 1e-12).is_err());
        assert!(positive_g_to_ng("m", f64::INFINITY).is_err());
        assert_eq!(nonneg_g_to_ng("m", 0.0).unwrap(), 0);
    }

    #[test]
    fn split_worked_example() {
        // 1 g taken from 3 g of a 1:2 mixture: 1/3 g and 2/3 g, the odd nanogram to the larger remainder.
        let s = split_proportional(&[1_000_000_000, 2_000_000_000], 1_000_000_000);
        assert_eq!(s, vec![333_333_333, 666_666_667]);
        assert_eq!(split_proportional(&[5, 7], 12), vec![5, 7]);
        assert_eq!(split_proportional(&[5, 0, 7], 0), vec![0, 0, 0]);
    }

    proptest! {
        #[test]
        fn split_is_exact_bounded_and_proportional(parts in prop::collection::vec(0i64..1_000_000_000_000, 1..8), frac in 0.0f64..=1.0) {
            let total: i64 = parts.iter().sum();
            let take = (total as f64 * frac).floor() as i64;
            let take = take.clamp(0, total);
            let s = split_proportional(&parts, take);
            prop_assert_eq!(s.iter().sum::<i64>(), take);
            for (share, part) in s.iter().zip(&parts) {
                prop_assert!(*share >= 0 && share <= part);
                if total > 0 {
                    let exact = take as f64 * *part as f64 / total as f64;
                    prop_assert!((*share as f64 - exact).abs() <= 1.0 + exact * 1e-12);
                }
            }
        }
    }
}
