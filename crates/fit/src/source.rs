//! The device's profile source as the forward models see it: a fibre of finite
//! diameter in contact with the sample, or (diameter `None`) the pencil beam at its centre.
//!
//! The profile a device records is the pencil-beam profile R_d (paper eq. 1) convolved with the
//! fibre's disk; the ring weights are the optics crate's [`FibreSource`], precomputed per set of
//! radii. A fit evaluates the model thousands of times at the *same* radii (those of one
//! measurement's fit range), so the weights are cached by radii here and every model (QD, the
//! Monte Carlo table) goes through the same source: a comparison with a capture is like with like.

use std::collections::HashMap;
use std::sync::{Arc, RwLock};

use tintlab_optics::fibre::FibreSource;

use crate::error::{FitError, Result};

/// The device's fibre diameter (paper section 5), mm.
pub const DEFAULT_FIBRE_DIAMETER_MM: f64 = tintlab_optics::fibre::DEFAULT_FIBRE_DIAMETER_MM;

/// Beyond this many cached radius sets the cache starts again (a fit uses a handful).
const MAX_CACHED: usize = 512;

/// The profile source of a forward model, with its cache of ring weights.
#[derive(Debug, Default)]
pub struct ProfileSource {
    diameter_mm: Option<f64>,
    cache: RwLock<HashMap<Vec<u64>, Arc<Prepared>>>,
}

impl Clone for ProfileSource {
    fn clone(&self) -> Self {
        ProfileSource {
            diameter_mm: self.diameter_mm,
            cache: RwLock::new(HashMap::new()),
        }
    }
}

impl ProfileSource {
    /// A pencil beam at the fibre's centre (an ideal source, without the fibre's disk).
    pub fn pencil() -> Self {
        ProfileSource::default()
    }

    /// A fibre disk of `diameter_mm` (> 0); `None` is the pencil beam.
    pub fn fibre(diameter_mm: Option<f64>) -> Result<Self> {
        if let Some(d) = diameter_mm {
            if !(d.is_finite() && d > 0.0) {
                return Err(FitError::Invalid(format!(
                    "fibre diameter {d} mm must be > 0 (the device's is {DEFAULT_FIBRE_DIAMETER_MM} mm; none for a pencil beam)"
                )));
            }
        }
        Ok(ProfileSource {
            diameter_mm,
            cache: RwLock::new(HashMap::new()),
        })
    }

    pub fn diameter_mm(&self) -> Option<f64> {
        self.diameter_mm
    }

    /// "pencil beam" or "fibre 1 mm", for model names.
    pub fn describe(&self) -> String {
        match self.diameter_mm {
            None => "pencil beam".into(),
            Some(d) => format!("fibre {d} mm"),
        }
    }

    fn prepared(&self, diameter_mm: f64, r_mm: &[f64]) -> Result<Arc<Prepared>> {
        let key: Vec<u64> = r_mm.iter().map(|r| r.to_bits()).collect();
        if let Some(f) = self.cache.read().ok().and_then(|c| c.get(&key).cloned()) {
            return Ok(f);
        }
        let f = Arc::new(Prepared::new(FibreSource::new(diameter_mm, r_mm)?));
        if let Ok(mut c) = self.cache.write() {
            if c.len() >= MAX_CACHED {
                c.clear();
            }
            c.insert(key, f.clone());
        }
        Ok(f)
    }

    /// The profile the device sees at `r_mm` for the pencil-beam profile `pencil_per_mm2`.
    pub fn profile(&self, r_mm: &[f64], pencil_per_mm2: impl Fn(f64) -> f64) -> Result<Vec<f64>> {
        match self.diameter_mm {
            None => Ok(r_mm.iter().map(|&r| pencil_per_mm2(r)).collect()),
            Some(d) => Ok(self.prepared(d, r_mm)?.convolve(&pencil_per_mm2)),
        }
    }

    /// The same, evaluating the pencil profile at every quadrature node of the ring weights (no
    /// interpolation): the reference [`Self::profile`] is tested against.
    pub fn profile_direct(
        &self,
        r_mm: &[f64],
        pencil_per_mm2: impl Fn(f64) -> f64,
    ) -> Result<Vec<f64>> {
        match self.diameter_mm {
            None => Ok(r_mm.iter().map(|&r| pencil_per_mm2(r)).collect()),
            Some(d) => Ok(self.prepared(d, r_mm)?.fibre.convolve(pencil_per_mm2)),
        }
    }
}

/// Smallest relative and largest absolute spacing of the interpolation grid, mm.
const GRID_RATIO: f64 = 1.05;
const GRID_MAX_STEP_MM: f64 = 0.25;
const GRID_MIN_MM: f64 = 0.02;
/// Marks a node evaluated exactly.
const DIRECT: u32 = u32::MAX;

/// Ring weights with a cheaper way to feed them: the ring-weight quadrature needs the pencil
/// profile at ~70 nodes per radius (thousands per prediction, each a full QD or table evaluation),
/// but ln R is smooth in rho (nearly linear on the exponential tail, -p ln rho near the source), so
/// the profile is evaluated on a shared grid (5 % relative spacing near the source, at most
/// 0.25 mm) and ln R interpolated to the nodes by 4-point Lagrange, with coefficients precomputed
/// per node in the order the quadrature asks for them. Accuracy against the direct quadrature:
/// see the tests (< 2e-4 relative on QD and exponential profiles).
#[derive(Debug)]
struct Prepared {
    fibre: FibreSource,
    grid_mm: Vec<f64>,
    /// Per quadrature node, in call order: the node, its first grid index and 4 coefficients.
    nodes_mm: Vec<f64>,
    first: Vec<u32>,
    coef: Vec<[f64; 4]>,
}

impl Prepared {
    fn new(fibre: FibreSource) -> Prepared {
        let nodes = std::cell::RefCell::new(Vec::new());
        fibre.convolve(|x| {
            nodes.borrow_mut().push(x);
            0.0
        });
        let nodes_mm = nodes.into_inner();
        // Nodes closer to the source point than GRID_MIN_MM (radii inside the fibre, where the
        // quadrature grades towards rho = 0 and R ~ 1/rho) are evaluated exactly.
        let lo = nodes_mm
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min)
            .max(GRID_MIN_MM);
        let hi = nodes_mm.iter().copied().fold(0.0, f64::max).max(lo);
        // Grid from just below lo to just above hi, at least 4 points.
        let mut grid_mm = vec![lo / GRID_RATIO];
        while *grid_mm.last().unwrap() < hi || grid_mm.len() < 4 {
            let g = *grid_mm.last().unwrap();
            grid_mm.push(g + (g * (GRID_RATIO - 1.0)).min(GRID_MAX_STEP_MM));
        }
        let n = grid_mm.len();
        let mut first = Vec::with_capacity(nodes_mm.len());
        let mut coef = Vec::with_capacity(nodes_mm.len());
        for &x in &nodes_mm {
            if x < grid_mm[0] {
                first.push(DIRECT);
                coef.push([0.0; 4]);
                continue;
            }
            // Interval containing x, then the 4 points around it (shifted inside at the ends).
            let k = grid_mm.partition_point(|g| *g <= x).saturating_sub(1);
            let j0 = k.saturating_sub(1).min(n - 4);
            let g = &grid_mm[j0..j0 + 4];
            let mut c = [0.0; 4];
            for a in 0..4 {
                let mut l = 1.0;
                for b in 0..4 {
                    if a != b {
                        l *= (x - g[b]) / (g[a] - g[b]);
                    }
                }
                c[a] = l;
            }
            first.push(j0 as u32);
            coef.push(c);
        }
        Prepared {
            fibre,
            grid_mm,
            nodes_mm,
            first,
            coef,
        }
    }

    fn convolve(&self, pencil_per_mm2: &dyn Fn(f64) -> f64) -> Vec<f64> {
        let ln: Vec<f64> = self
            .grid_mm
            .iter()
            .map(|&g| pencil_per_mm2(g).max(1e-300).ln())
            .collect();
        let call = std::cell::Cell::new(0usize);
        self.fibre.convolve(|x| {
            let k = call.get();
            call.set(k + 1);
            // The quadrature asks for its nodes in a fixed order; should that ever change, fall
            // back to the exact evaluation rather than interpolate at the wrong point.
            if k >= self.nodes_mm.len() || self.nodes_mm[k] != x {
                return pencil_per_mm2(x);
            }
            if self.first[k] == DIRECT {
                return pencil_per_mm2(x);
            }
            let j = self.first[k] as usize;
            let c = &self.coef[k];
            (c[0] * ln[j] + c[1] * ln[j + 1] + c[2] * ln[j + 2] + c[3] * ln[j + 3]).exp()
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_flat_profile_is_unchanged_and_the_pencil_is_the_identity() {
        let r = [0.8, 1.0, 2.5, 7.0];
        let pencil = ProfileSource::pencil().profile(&r, |x| x * x).unwrap();
        assert_eq!(pencil, r.iter().map(|x| x * x).collect::<Vec<_>>());
        let fibre = ProfileSource::fibre(Some(1.0)).unwrap();
        for v in fibre.profile(&r, |_| 3.0).unwrap() {
            assert!((v - 3.0).abs() < 1e-8, "{v}");
        }
        // Cached weights give the same answer.
        let a = fibre.profile(&r, |x| (-x).exp()).unwrap();
        let b = fibre.profile(&r, |x| (-x).exp()).unwrap();
        assert_eq!(a, b);
    }

    #[test]
    fn the_disk_average_of_a_quadratic_has_a_closed_form() {
        // Mean of |x - y|^2 over a disk of radius a centred at distance r: r^2 + a^2 / 2.
        let a: f64 = 0.5;
        let r = [0.75, 1.5, 4.0];
        let p = ProfileSource::fibre(Some(2.0 * a))
            .unwrap()
            .profile(&r, |x| x * x)
            .unwrap();
        for (pi, ri) in p.iter().zip(r) {
            let exact = ri * ri + a * a / 2.0;
            // 1e-6 is the optics quadrature's accuracy, the log interpolation adds ~1e-6 more.
            assert!((pi - exact).abs() < 1e-5 * exact, "r {ri}: {pi} vs {exact}");
        }
    }

    #[test]
    fn interpolated_feeding_matches_the_direct_quadrature() {
        // Profiles like the models': exponential tails of dark and bright media with the
        // 1/rho^p near field, and a QD profile of a dark thin slab.
        let qd =
            tintlab_optics::QuantizedDiffusion::new(tintlab_optics::QdParams::slab(0.75, 2.0, 2.0))
                .unwrap();
        type Case = (&'static str, Box<dyn Fn(f64) -> f64>);
        let cases: Vec<Case> = vec![
            (
                "exp(-3 rho)/rho^1.5",
                Box::new(|x: f64| (-3.0 * x).exp() / x.powf(1.5)),
            ),
            ("exp(-0.3 rho)/rho", Box::new(|x: f64| (-0.3 * x).exp() / x)),
            (
                "exp(-10 rho)/rho^2",
                Box::new(|x: f64| (-10.0 * x).exp() / (x * x)),
            ),
            ("qd a'=0.75 d=2 mm", Box::new(move |x: f64| qd.profile(x))),
        ];
        let r: Vec<f64> = (0..60).map(|i| 0.3 + 0.25 * i as f64).collect();
        let src = ProfileSource::fibre(Some(1.0)).unwrap();
        for (name, f) in &cases {
            let fast = src.profile(&r, f).unwrap();
            let direct = src.profile_direct(&r, f).unwrap();
            for i in 0..r.len() {
                if direct[i] < 1e-250 {
                    continue;
                }
                let rel = (fast[i] / direct[i] - 1.0).abs();
                assert!(
                    rel < 2e-4,
                    "{name}, r {}: {} vs {} ({rel:e})",
                    r[i],
                    fast[i],
                    direct[i]
                );
            }
        }
    }

    #[test]
    fn bad_diameters_are_refused() {
        for d in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            let e = ProfileSource::fibre(Some(d)).unwrap_err().to_string();
            assert!(e.contains("fibre diameter"), "{e}");
        }
    }
}
