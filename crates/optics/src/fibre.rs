//! The device's profile source: a fibre of diameter D in contact with the sample,
//! lighting a disk uniformly. Since the slab is laterally homogeneous, the profile the device sees
//! is the pencil-beam profile R (paper eq. 1's R_d) convolved with the disk:
//!
//! ```text
//! P(r) = 1/(pi a^2) int_disk R(|x - y|) dy                         (a = D/2, |x| = r)
//!      = 2/(pi a^2) int_0^inf R(rho) rho theta(r, rho) d rho,
//! theta(r, rho) = arccos((r^2 + rho^2 - a^2) / (2 r rho)), clipped to [0, pi]
//! ```
//!
//! theta is the half-angle of the arc of the circle of radius rho around x that lies inside the
//! disk (pi when the whole circle does, 0 when none of it does): a 1-D integral over the
//! pencil-to-point distance rho with the circular-overlap kernel. Per unit source power, so
//! int P 2 pi r dr = int R 2 pi rho d rho.
//!
//! [`FibreSource`] precomputes, for each evaluation radius, quadrature nodes rho (mm) and weights
//! (kernel included), so a convolution costs one profile evaluation per node and works for any
//! profile function and any sigma_t (the nodes are in mm, not in mean free paths). The quadrature
//! is composite Gauss-Legendre on the pieces between the kernel's breakpoints (|r - a| and r + a,
//! where theta has square-root ends), after a cosine substitution that makes those ends smooth,
//! graded geometrically towards the near end, where a dark slab's profile falls by orders of
//! magnitude within a fraction of a millimetre.

use crate::error::OpticsError;

/// The device's fibre (paper section 5): 1 mm.
pub const DEFAULT_FIBRE_DIAMETER_MM: f64 = 1.0;

/// Geometric grading (halving) towards the near end of each piece, and the segments of its
/// upper half (see `graded_gauss`).
const LEVELS: usize = 14;
const UPPER_SEGMENTS: usize = 3;

/// 4-point Gauss-Legendre on [-1, 1].
const GL_X: [f64; 4] = [
    -0.861_136_311_594_052_6,
    -0.339_981_043_584_856_3,
    0.339_981_043_584_856_3,
    0.861_136_311_594_052_6,
];
const GL_W: [f64; 4] = [
    0.347_854_845_137_453_9,
    0.652_145_154_862_546_1,
    0.652_145_154_862_546_1,
    0.347_854_845_137_453_9,
];

/// Precomputed ring weights of a fibre disk for a set of evaluation radii.
#[derive(Debug, Clone, PartialEq)]
pub struct FibreSource {
    diameter_mm: f64,
    radii_mm: Vec<f64>,
    /// Nodes of radius i are `nodes_mm[start[i]..start[i + 1]]`.
    start: Vec<usize>,
    nodes_mm: Vec<f64>,
    /// Quadrature weight times 2 rho theta / (pi a^2), mm^2.
    weights_mm2: Vec<f64>,
}

impl FibreSource {
    /// Ring weights for a disk of `diameter_mm` seen at `radii_mm` (distances from the disk's
    /// centre on the sample surface).
    pub fn new(diameter_mm: f64, radii_mm: &[f64]) -> Result<Self, OpticsError> {
        if !(diameter_mm.is_finite() && diameter_mm > 0.0) {
            return Err(OpticsError::InvalidParameter {
                name: "fibre_diameter_mm",
                value: diameter_mm,
                expected: "the fibre diameter must be a finite number > 0 mm (the device's: 1 mm)",
            });
        }
        if let Some(&r) = radii_mm.iter().find(|r| !(r.is_finite() && **r >= 0.0)) {
            return Err(OpticsError::InvalidParameter {
                name: "r_mm",
                value: r,
                expected: "every radius must be a finite number >= 0 mm",
            });
        }
        let a = 0.5 * diameter_mm;
        let norm = 2.0 / (std::f64::consts::PI * a * a);
        let mut start = vec![0];
        let mut nodes_mm = Vec::new();
        let mut weights_mm2 = Vec::new();
        for &r in radii_mm {
            let pieces: Vec<(f64, f64)> = if r < a {
                // theta = pi up to a - r (the ring lies in the disk), then the overlap arc.
                [(0.0, a - r), (a - r, a + r)]
                    .into_iter()
                    .filter(|(lo, hi)| hi > lo)
                    .collect()
            } else {
                vec![(r - a, r + a)]
            };
            for (lo, hi) in pieces {
                for (x, w) in graded_gauss(lo, hi) {
                    let k = norm * x * overlap_half_angle(r, x, a);
                    if k > 0.0 {
                        nodes_mm.push(x);
                        weights_mm2.push(w * k);
                    }
                }
            }
            start.push(nodes_mm.len());
        }
        Ok(FibreSource {
            diameter_mm,
            radii_mm: radii_mm.to_vec(),
            start,
            nodes_mm,
            weights_mm2,
        })
    }

    pub fn diameter_mm(&self) -> f64 {
        self.diameter_mm
    }

    pub fn radii_mm(&self) -> &[f64] {
        &self.radii_mm
    }

    /// Profile evaluations one convolution makes.
    pub fn node_count(&self) -> usize {
        self.nodes_mm.len()
    }

    /// The profile seen at each radius (1/mm^2 per unit source power) for the pencil-beam
    /// profile `pencil_per_mm2(rho_mm)`.
    pub fn convolve(&self, pencil_per_mm2: impl Fn(f64) -> f64) -> Vec<f64> {
        let mut out = vec![0.0; self.radii_mm.len()];
        self.convolve_into(pencil_per_mm2, &mut out);
        out
    }

    /// [`Self::convolve`] into `out` (its length must be the number of radii; extra entries are
    /// left alone, missing ones skipped).
    pub fn convolve_into(&self, pencil_per_mm2: impl Fn(f64) -> f64, out: &mut [f64]) {
        for (i, o) in out.iter_mut().enumerate().take(self.radii_mm.len()) {
            let range = self.start[i]..self.start[i + 1];
            *o = self.nodes_mm[range.clone()]
                .iter()
                .zip(&self.weights_mm2[range])
                .map(|(&x, &w)| w * pencil_per_mm2(x))
                .sum();
        }
    }
}

/// theta(r, rho): half-angle of the part of the circle of radius `rho` about a point at distance
/// `r` from the centre of a disk of radius `a` that lies inside the disk.
pub fn overlap_half_angle(r: f64, rho: f64, a: f64) -> f64 {
    if rho <= 0.0 {
        return if r < a { std::f64::consts::PI } else { 0.0 };
    }
    if rho + r <= a {
        return std::f64::consts::PI;
    }
    if rho >= r + a || rho <= r - a {
        return 0.0;
    }
    // Law of cosines in half-angle form, theta = 2 atan2(sin(theta/2), cos(theta/2)) with
    // sin^2(theta/2) = (a - r + rho)(a + r - rho) / (4 r rho) and
    // cos^2(theta/2) = (r + rho - a)(r + rho + a) / (4 r rho): no cancellation when the disk is
    // tiny next to r (acos of (r^2 + rho^2 - a^2) / (2 r rho) loses all digits there).
    let s2 = ((a - r + rho) * (a + r - rho)).max(0.0);
    let c2 = ((r + rho - a) * (r + rho + a)).max(0.0);
    2.0 * s2.sqrt().atan2(c2.sqrt())
}

/// Nodes and weights of a composite 4-point Gauss-Legendre rule on [lo, hi] after the
/// substitution rho = lo + (hi - lo)(1 - cos phi)/2, phi in [0, pi], which turns square-root ends
/// into smooth ones (sqrt(rho - lo) ~ sin(phi/2)). The segments are geometric in rho - lo
/// (fractions 2^-k of the piece, k = 0 .. `LEVELS`), so any fall-off length near the low end is
/// resolved, and the upper half is cut into `UPPER_SEGMENTS` equal segments in phi.
fn graded_gauss(lo: f64, hi: f64) -> Vec<(f64, f64)> {
    let half_len = 0.5 * (hi - lo);
    let pi = std::f64::consts::PI;
    let mut cuts = vec![0.0];
    for k in (1..=LEVELS).rev() {
        cuts.push((1.0 - 2.0 * 0.5f64.powi(k as i32)).acos());
    }
    for k in 1..=UPPER_SEGMENTS {
        cuts.push(0.5 * pi + 0.5 * pi * k as f64 / UPPER_SEGMENTS as f64);
    }
    let mut out = Vec::with_capacity(4 * (cuts.len() - 1));
    for w in cuts.windows(2) {
        let (a, b) = (w[0], w[1]);
        let (c, h) = (0.5 * (a + b), 0.5 * (b - a));
        for q in 0..4 {
            let phi = c + h * GL_X[q];
            let rho = lo + half_len * (1.0 - phi.cos());
            out.push((rho, h * GL_W[q] * half_len * phi.sin()));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kernel_limits() {
        let pi = std::f64::consts::PI;
        assert_eq!(overlap_half_angle(0.0, 0.3, 0.5), pi);
        assert_eq!(overlap_half_angle(0.0, 0.6, 0.5), 0.0);
        assert_eq!(overlap_half_angle(2.0, 1.0, 0.5), 0.0);
        // Point on the rim, circle through the centre: the arc inside spans +-60 degrees.
        let t = overlap_half_angle(0.5, 0.5, 0.5);
        assert!((t - pi / 3.0).abs() < 1e-12);
    }

    #[test]
    fn constant_profile_is_kept_inside_the_disk() {
        // R = 1 everywhere: P(r) = area of the disk / (pi a^2) = 1 at every r.
        let f = FibreSource::new(1.0, &[0.0, 0.2, 0.5, 0.9, 3.0]).unwrap();
        for v in f.convolve(|_| 1.0) {
            assert!((v - 1.0).abs() < 1e-9, "{v}");
        }
    }

    #[test]
    fn bad_input_is_refused() {
        assert!(FibreSource::new(0.0, &[1.0]).is_err());
        assert!(FibreSource::new(f64::NAN, &[1.0]).is_err());
        assert!(FibreSource::new(1.0, &[-1.0]).is_err());
        assert!(FibreSource::new(1.0, &[f64::INFINITY]).is_err());
    }
}
