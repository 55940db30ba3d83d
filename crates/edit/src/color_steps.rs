//! Colour variations (paper section 8.2): from the current recipe, steps of a chosen Delta E
//! along +-L, +-a, +-b. The paper's linear step Delta c = V_Lab Delta Lab is the first iterate;
//! a few chord-Newton corrections with the same V_Lab then land on the requested Lab, because
//! the reflectance (and Lab) is far from linear in the fractions over a Delta E of 2-5.
//! A pigment the step would drive negative is held fixed and the step re-solved with the
//! others (an active set); only when fewer than three pigments remain free is it unreachable.

use std::collections::BTreeMap;

use serde::Serialize;
use tintlab_color::{delta_e2000, delta_e76, Lab};

use crate::appearance::Appearance;
use crate::gamut::{self, GamutLimit};
use crate::jacobian::ColorJacobian;
use crate::Result;

const MAX_ITERATIONS: usize = 8;
/// Stop when the remaining Lab error is this fraction of the step.
const TOLERANCE: f64 = 0.01;
/// A step that ends further than this fraction of the step from its target is not reached.
const ACCEPT: f64 = 0.05;

/// One colour variation as the editor shows it.
#[derive(Debug, Clone, Serialize)]
pub struct ColorVariation {
    /// "L", "a" or "b".
    pub axis: &'static str,
    /// "+" or "-".
    pub sign: &'static str,
    /// Pigment mass fractions of the variation (for an unreachable one: the first that broke a
    /// limit).
    pub fractions: BTreeMap<String, f64>,
    /// Predicted CIELab; null when unreachable.
    pub lab: Option<Lab>,
    /// CIE76 Delta E from the current colour; null when unreachable.
    pub delta_e: Option<f64>,
    /// CIEDE2000 from the current colour; null when unreachable.
    pub delta_e2000: Option<f64>,
    pub reachable: bool,
    /// Why it is unreachable (null when reachable).
    pub limit: Option<GamutLimit>,
}

pub const AXES: [&str; 3] = ["L", "a", "b"];

/// The six colour variations of `c0` at `step` (CIELab units).
pub fn color_variations(
    app: &Appearance,
    c0: &[f64],
    lab0: Lab,
    jac: &ColorJacobian,
    step: f64,
) -> Result<Vec<ColorVariation>> {
    let mut out = Vec::with_capacity(6);
    for (k, axis) in AXES.iter().enumerate() {
        for (sign, s) in [("+", 1.0), ("-", -1.0)] {
            let mut delta = [0.0; 3];
            delta[k] = s * step;
            out.push(one_step(app, c0, lab0, jac, axis, sign, delta)?);
        }
    }
    Ok(out)
}

/// Solve P_Lab(c) = target from `c_start` by chord-Newton with V_Lab; see the module docs.
/// `scale` is the size of the move in Lab units: the tolerances are fractions of it.
pub fn solve_lab(
    app: &Appearance,
    c_start: Vec<f64>,
    target: [f64; 3],
    jac: &ColorJacobian,
    scale: f64,
) -> Result<(Vec<f64>, Option<Lab>, Option<GamutLimit>)> {
    let mut c = c_start;
    for _ in 0..MAX_ITERATIONS {
        if let Some(limit) = gamut::check(&app.names, &c, app.set.max_total_fraction) {
            return Ok((c, None, Some(limit)));
        }
        let l = app.lab(&c)?;
        let la = l.to_array();
        let r = [target[0] - la[0], target[1] - la[1], target[2] - la[2]];
        let rn = (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]).sqrt();
        if rn <= TOLERANCE * scale {
            return Ok((c, Some(l), None));
        }
        let dc = jac.delta_c(r);
        for (ci, d) in c.iter_mut().zip(dc.iter()) {
            *ci += d;
        }
    }
    if let Some(limit) = gamut::check(&app.names, &c, app.set.max_total_fraction) {
        return Ok((c, None, Some(limit)));
    }
    let l = app.lab(&c)?;
    let t = Lab::new(target[0], target[1], target[2]);
    if delta_e76(l, t) > ACCEPT * scale {
        return Ok((
            c,
            None,
            Some(GamutLimit::NotConverged {
                delta_e2000: delta_e2000(l, t),
            }),
        ));
    }
    Ok((c, Some(l), None))
}

fn one_step(
    app: &Appearance,
    c0: &[f64],
    lab0: Lab,
    jac: &ColorJacobian,
    axis: &'static str,
    sign: &'static str,
    delta: [f64; 3],
) -> Result<ColorVariation> {
    let l0 = lab0.to_array();
    let target = [l0[0] + delta[0], l0[1] + delta[1], l0[2] + delta[2]];
    let step = (delta[0].abs() + delta[1].abs() + delta[2].abs()).max(1e-9);
    // Active set: a pigment the step would drive negative is held at its current fraction and
    // the step re-solved with the others, until it lands or fewer than three pigments remain.
    let mut jac_k = jac.clone();
    let (c, lab, limit) = loop {
        let dc = jac_k.delta_c(delta);
        let c_start = c0.iter().zip(dc.iter()).map(|(a, b)| a + b).collect();
        let (c, lab, limit) = solve_lab(app, c_start, target, &jac_k, step)?;
        let Some(GamutLimit::NegativeFraction { pigment, .. }) = &limit else {
            break (c, lab, limit);
        };
        let i = app.names.iter().position(|n| n == pigment).unwrap_or(0);
        if jac_k.weights[i] == 0.0 {
            break (c, lab, limit);
        }
        match jac_k.frozen(i) {
            Ok(j) => jac_k = j,
            Err(_) => break (c, lab, limit),
        }
    };
    Ok(ColorVariation {
        axis,
        sign,
        fractions: app.fraction_map(&c),
        delta_e: lab.map(|l| delta_e76(l, lab0)),
        delta_e2000: lab.map(|l| delta_e2000(l, lab0)),
        lab,
        reachable: limit.is_none(),
        limit,
    })
}
