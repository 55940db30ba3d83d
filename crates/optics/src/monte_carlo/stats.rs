//! Batch statistics: the mean per launched photon and its standard error from the spread of
//! equal-ish batch means (batches are fixed photon-index ranges, so the error estimate is as
//! reproducible as the mean).

/// The sums one batch of photons leaves behind. Every field is a sum over the batch's photons of
/// the weight (per unit incident power) that ended in that tally.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct BatchTally {
    /// Photons launched in this batch.
    pub photons: u64,
    /// Weight escaping through the top face (specular excluded).
    pub diffuse: f64,
    /// Weight escaping through the bottom face (unscattered included).
    pub transmitted: f64,
    /// Weight deposited by absorption.
    pub absorbed: f64,
    /// Next-event estimate of the radiant intensity leaving at 0 degrees, per sr (device source).
    pub nee_intensity_per_sr: f64,
    /// Weight escaping through the top face into the camera cone (device source, if asked).
    pub cone: f64,
    /// Weight escaping through the top face per radial bin.
    pub profile: Vec<f64>,
}

impl BatchTally {
    pub(crate) fn with_bins(bins: usize) -> Self {
        Self {
            profile: vec![0.0; bins],
            ..Self::default()
        }
    }
}

/// Mean per photon and standard error of that mean, from per-batch `(photons, sum)` pairs.
///
/// With batch means m_b of n_b photons and overall mean m = sum / N, the variance of m is
/// estimated by sum_b n_b (m_b - m)^2 / ((B - 1) N); for equal batches this is the textbook
/// s^2 / B of the batch means.
pub(crate) fn mean_and_se(batches: impl Iterator<Item = (u64, f64)> + Clone) -> (f64, f64) {
    let (n_total, sum_total, count) = batches
        .clone()
        .fold((0u64, 0.0f64, 0usize), |(n, s, c), (nb, sb)| {
            (n + nb, s + sb, c + 1)
        });
    if n_total == 0 {
        return (0.0, 0.0);
    }
    let mean = sum_total / n_total as f64;
    if count < 2 {
        return (mean, f64::NAN);
    }
    let ss: f64 = batches
        .filter(|(nb, _)| *nb > 0)
        .map(|(nb, sb)| {
            let mb = sb / nb as f64;
            nb as f64 * (mb - mean) * (mb - mean)
        })
        .sum();
    let var = ss / ((count - 1) as f64 * n_total as f64);
    (mean, var.sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn equal_batches_give_textbook_error() {
        let batches = [(10u64, 10.0), (10, 20.0), (10, 30.0)];
        let (m, se) = mean_and_se(batches.iter().copied());
        assert!((m - 2.0).abs() < 1e-12);
        // batch means 1, 2, 3: s^2 = 1, se = sqrt(1/3).
        assert!((se - (1.0f64 / 3.0).sqrt()).abs() < 1e-12);
    }
}
