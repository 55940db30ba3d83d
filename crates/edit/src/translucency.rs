//! Translucency variations (paper section 8.3): directions in the colour-neutral space V_t of
//! the colour Jacobian. T is the direction of V_t closest to scaling the fractions (which scales
//! the mean extinction <sigma_t'>, and with it the profile); S and R are orthonormal directions
//! of V_t that change neither the colour nor <sigma_t'> (they reshape the per-band profiles).
//! V_t is colour-neutral only to first order, so every step is pulled back onto the current
//! colour with V_Lab and kept only if it ends within the Delta E00 limit.

use std::collections::BTreeMap;

use nalgebra::{DMatrix, DVector};
use serde::Serialize;
use tintlab_color::{delta_e2000, Lab};

use crate::appearance::Appearance;
use crate::color_steps::solve_lab;
use crate::gamut::{self, GamutLimit};
use crate::jacobian::ColorJacobian;
use crate::Result;

/// One translucency variation.
#[derive(Debug, Clone, Serialize)]
pub struct TranslucencyVariation {
    /// "T", "S" or "R".
    pub axis: &'static str,
    pub sign: &'static str,
    pub fractions: BTreeMap<String, f64>,
    /// Predicted CIELab; null when unreachable.
    pub lab: Option<Lab>,
    /// CIEDE2000 from the current colour; null when unreachable.
    pub delta_e: Option<f64>,
    /// Per-band transport mean free path 1/sigma_t' (mm), bands in the set's order.
    pub mean_free_path_mm: Option<Vec<f64>>,
    /// Largest relative change of a band's mean free path against the current recipe.
    pub mean_free_path_change: Option<f64>,
    /// Relative change of the band-averaged extinction <sigma_t'>.
    pub mean_sigma_t_change: Option<f64>,
    pub reachable: bool,
    pub limit: Option<GamutLimit>,
}

/// The unit directions T, S, R in scaled fractions y (Delta c = W Delta y, see
/// [`crate::jacobian`]), T oriented to increase <sigma_t'>.
pub fn directions(
    app: &Appearance,
    c0: &[f64],
    jac: &ColorJacobian,
) -> [(&'static str, DVector<f64>); 3] {
    let vt: &DMatrix<f64> = &jac.v_t;
    let w = &jac.weights;
    // A frozen pigment (weight 0, see `ColorJacobian::frozen`) takes no part in any direction.
    let c = DVector::from_iterator(
        c0.len(),
        c0.iter()
            .zip(w)
            .map(|(c, w)| if *w > 0.0 { c / w } else { 0.0 }),
    );
    let g = DVector::from_iterator(
        c0.len(),
        app.mean_sigma_t_gradient()
            .iter()
            .zip(w)
            .map(|(g, w)| g * w),
    );
    // V_t T = C in the least-squares sense: T = V_t V_t^T C (V_t has orthonormal columns).
    let mut t = vt * (vt.transpose() * &c);
    if t.norm() == 0.0 {
        t = vt.column(0).into_owned();
    }
    t /= t.norm();
    if t.dot(&g) < 0.0 {
        t = -t;
    }
    // S, R: the part of V_t orthogonal to <sigma_t'>'s gradient, S closest to T's shape.
    let gn = vt * (vt.transpose() * &g);
    let mut basis: Vec<DVector<f64>> = Vec::new();
    let gram_schmidt = |v: DVector<f64>, basis: &mut Vec<DVector<f64>>| {
        let mut w = v;
        for (x, wi) in w.iter_mut().zip(&jac.weights) {
            if *wi == 0.0 {
                *x = 0.0;
            }
        }
        if gn.norm() > 0.0 {
            let u = &gn / gn.norm();
            w -= &u * u.dot(&w);
        }
        for b in basis.iter() {
            w -= b * b.dot(&w);
        }
        if w.norm() > 1e-9 {
            basis.push(&w / w.norm());
        }
    };
    for k in 0..vt.ncols() {
        gram_schmidt(vt.column(k).into_owned(), &mut basis);
        if basis.len() == 2 {
            break;
        }
    }
    let zero = DVector::zeros(c0.len());
    let s = basis.first().cloned().unwrap_or_else(|| zero.clone());
    let r = basis.get(1).cloned().unwrap_or(zero);
    [("T", t), ("S", s), ("R", r)]
}

/// The six translucency variations of `c0`. `rel_step` sizes the steps: T changes <sigma_t'> by
/// that fraction; S and R move the scaled fractions by that fraction of |y0|. A step that keeps
/// the colour but changes no band's mean free path by `min_change` (relative) or more is not a
/// variation: it is reported unreachable with [`GamutLimit::NoRoom`].
pub fn translucency_variations(
    app: &Appearance,
    c0: &[f64],
    lab0: Lab,
    jac: &ColorJacobian,
    rel_step: f64,
    max_delta_e2000: f64,
    min_change: f64,
) -> Result<Vec<TranslucencyVariation>> {
    let g = app.mean_sigma_t_gradient();
    let st0 = app.sigma_t_per_mm(c0)?;
    let mean_st0 = st0.iter().sum::<f64>() / st0.len() as f64;
    let mfp0 = app.mean_free_path_mm(c0)?;
    let y0_norm = c0
        .iter()
        .zip(&jac.weights)
        .map(|(c, w)| (c / w).powi(2))
        .sum::<f64>()
        .sqrt();
    let mut out = Vec::with_capacity(6);
    for (k, axis) in ["T", "S", "R"].into_iter().enumerate() {
        for (sign, s) in [("+", 1.0), ("-", -1.0)] {
            // The step from c0 along this direction of `j`'s colour-neutral space.
            let attempt = |j: &ColorJacobian| {
                let dir_y = directions(app, c0, j)[k].1.clone();
                let dir: Vec<f64> = dir_y.iter().zip(&j.weights).map(|(d, w)| d * w).collect();
                let g_dot: f64 = dir.iter().zip(&g).map(|(d, g)| d * g).sum();
                // T: the length that changes <sigma_t'> by rel_step (exact: the mix is linear).
                let length = if axis == "T" && g_dot.abs() > 0.0 {
                    rel_step * mean_st0 / g_dot.abs()
                } else {
                    rel_step * y0_norm
                };
                let start: Vec<f64> = c0
                    .iter()
                    .zip(&dir)
                    .map(|(c, d)| c + s * length * d)
                    .collect();
                (dir, start)
            };
            let (mut dir, mut start) = attempt(jac);
            // T only: a pigment the step would drive negative is held at its fraction and T is
            // taken among the others (S and R have no orientation that survives a re-solve).
            let mut jac_k = jac.clone();
            let mut first_limit = None;
            if axis == "T" {
                loop {
                    let hit = gamut::check(&app.names, &start, app.set.max_total_fraction);
                    let Some(GamutLimit::NegativeFraction { pigment, .. }) = hit.clone() else {
                        break;
                    };
                    if first_limit.is_none() {
                        first_limit = hit;
                    }
                    let i = app.names.iter().position(|n| *n == pigment).unwrap_or(0);
                    match jac_k.frozen(i) {
                        Ok(j) if jac_k.weights[i] > 0.0 => jac_k = j,
                        _ => break,
                    }
                    (dir, start) = attempt(&jac_k);
                }
            }
            let dir_zero = dir.iter().all(|d| *d == 0.0);
            let l0 = lab0.to_array();
            let (c, lab, mut limit) = solve_lab(app, start, l0, &jac_k, max_delta_e2000)?;
            if dir_zero {
                limit = Some(GamutLimit::NotConverged { delta_e2000: 0.0 });
            }
            let mut v = TranslucencyVariation {
                axis,
                sign,
                fractions: app.fraction_map(&c),
                lab: None,
                delta_e: None,
                mean_free_path_mm: None,
                mean_free_path_change: None,
                mean_sigma_t_change: None,
                reachable: false,
                limit: None,
            };
            match (lab, limit) {
                (Some(l), None) => {
                    let de = delta_e2000(l, lab0);
                    if de > max_delta_e2000 {
                        v.limit = Some(GamutLimit::NotConverged { delta_e2000: de });
                    } else {
                        let mfp = app.mean_free_path_mm(&c)?;
                        let st = app.sigma_t_per_mm(&c)?;
                        let mean_st = st.iter().sum::<f64>() / st.len() as f64;
                        v.mean_free_path_change = Some(
                            mfp.iter()
                                .zip(&mfp0)
                                .map(|(a, b)| ((a - b) / b).abs())
                                .fold(0.0, f64::max),
                        );
                        let st_change = mean_st / mean_st0 - 1.0;
                        v.mean_sigma_t_change = Some(st_change);
                        v.mean_free_path_mm = Some(mfp);
                        v.lab = Some(l);
                        v.delta_e = Some(de);
                        v.reachable = true;
                        // A T step among the remaining pigments that cannot move the mean
                        // extinction by half the request is the gamut edge, not a variation.
                        let mfp_change = v.mean_free_path_change.unwrap_or(0.0);
                        let no_room = mfp_change < min_change;
                        if (axis == "T" && st_change.abs() < 0.5 * rel_step) || no_room {
                            v.reachable = false;
                            v.limit = if no_room {
                                Some(GamutLimit::NoRoom {
                                    mean_free_path_change: mfp_change,
                                    min_change,
                                })
                            } else {
                                first_limit
                                    .clone()
                                    .or(Some(GamutLimit::NotConverged { delta_e2000: de }))
                            };
                            v.lab = None;
                            v.delta_e = None;
                            v.mean_free_path_mm = None;
                            v.mean_free_path_change = None;
                            v.mean_sigma_t_change = None;
                        }
                    }
                }
                (_, limit) => v.limit = limit,
            }
            out.push(v);
        }
    }
    Ok(out)
}
