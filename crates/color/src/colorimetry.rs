//! Reflectance spectrum -> CIE XYZ (CIE 015:2018 section 7, summation on the 5 nm grid,
//! normalised so that a perfect reflecting diffuser has Y = 100) and XYZ -> CIELab
//! (CIE 015:2018 section 8.2.1, relative to the illuminant's own white).

use crate::grid::{Spectrum, N_SAMPLES};
use crate::tables::{cmfs, Illuminant, Observer};
use serde::{Deserialize, Serialize};

/// CIE tristimulus values on the Y = 100 scale.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Xyz {
    #[serde(rename = "X")]
    pub x: f64,
    #[serde(rename = "Y")]
    pub y: f64,
    #[serde(rename = "Z")]
    pub z: f64,
}

impl Xyz {
    pub fn to_array(self) -> [f64; 3] {
        [self.x, self.y, self.z]
    }
    /// Chromaticity coordinates (x, y).
    pub fn chromaticity(self) -> [f64; 2] {
        let s = self.x + self.y + self.z;
        [self.x / s, self.y / s]
    }
}

/// CIELab (CIE 1976 L*a*b*) relative to a stated white.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Lab {
    #[serde(rename = "L")]
    pub l: f64,
    pub a: f64,
    pub b: f64,
}

impl Lab {
    pub fn new(l: f64, a: f64, b: f64) -> Lab {
        Lab { l, a, b }
    }
    pub fn to_array(self) -> [f64; 3] {
        [self.l, self.a, self.b]
    }
    /// Chroma C*ab.
    pub fn chroma(self) -> f64 {
        self.a.hypot(self.b)
    }
}

/// Integrates spectra against one illuminant and observer. The weights k S(λ) x̄(λ) Δλ are
/// precomputed, so one XYZ costs 3 x 81 multiply-adds.
#[derive(Debug, Clone)]
pub struct Colorimeter {
    illuminant: Illuminant,
    observer: Observer,
    wx: [f64; N_SAMPLES],
    wy: [f64; N_SAMPLES],
    wz: [f64; N_SAMPLES],
    white: Xyz,
}

impl Colorimeter {
    /// CIE 015:2018 eq. 7.1-7.3 with k = 100 / Σ S(λ) ȳ(λ) Δλ (Δλ cancels in the ratio).
    pub fn new(illuminant: Illuminant, observer: Observer) -> Colorimeter {
        let s = illuminant.spd();
        let c = cmfs(observer);
        let k = 100.0 / s.0.iter().zip(&c.y).map(|(s, y)| s * y).sum::<f64>();
        let w = |cmf: &[f64; N_SAMPLES]| -> [f64; N_SAMPLES] {
            std::array::from_fn(|i| k * s.0[i] * cmf[i])
        };
        let (wx, wy, wz) = (w(&c.x), w(&c.y), w(&c.z));
        let white = Xyz {
            x: wx.iter().sum(),
            y: wy.iter().sum(),
            z: wz.iter().sum(),
        };
        Colorimeter {
            illuminant,
            observer,
            wx,
            wy,
            wz,
            white,
        }
    }

    pub fn illuminant(&self) -> Illuminant {
        self.illuminant
    }
    pub fn observer(&self) -> Observer {
        self.observer
    }

    /// XYZ of the perfect reflecting diffuser (Y = 100): the reference white of CIELab.
    pub fn white(&self) -> Xyz {
        self.white
    }

    /// Tristimulus values of a reflectance spectrum (reflectance factor 0-1).
    pub fn xyz(&self, reflectance: &Spectrum) -> Xyz {
        let r = &reflectance.0;
        let dot = |w: &[f64; N_SAMPLES]| r.iter().zip(w).map(|(a, b)| a * b).sum::<f64>();
        Xyz {
            x: dot(&self.wx),
            y: dot(&self.wy),
            z: dot(&self.wz),
        }
    }

    pub fn lab(&self, reflectance: &Spectrum) -> Lab {
        xyz_to_lab(self.xyz(reflectance), self.white)
    }
}

/// CIE 015:2018 eq. 8.1-8.3: L* = 116 f(Y/Yn) - 16, a* = 500 [f(X/Xn) - f(Y/Yn)],
/// b* = 200 [f(Y/Yn) - f(Z/Zn)], f(t) = t^(1/3) above (6/29)^3, else t (29/6)^2 / 3 + 4/29.
pub fn xyz_to_lab(xyz: Xyz, white: Xyz) -> Lab {
    fn f(t: f64) -> f64 {
        const D: f64 = 6.0 / 29.0;
        if t > D * D * D {
            t.cbrt()
        } else {
            t / (3.0 * D * D) + 4.0 / 29.0
        }
    }
    let (fx, fy, fz) = (f(xyz.x / white.x), f(xyz.y / white.y), f(xyz.z / white.z));
    Lab {
        l: 116.0 * fy - 16.0,
        a: 500.0 * (fx - fy),
        b: 200.0 * (fy - fz),
    }
}

/// Inverse of [`xyz_to_lab`] (CIE 015:2018 eq. 8.7-8.9).
pub fn lab_to_xyz(lab: Lab, white: Xyz) -> Xyz {
    fn finv(f: f64) -> f64 {
        const D: f64 = 6.0 / 29.0;
        if f > D {
            f * f * f
        } else {
            3.0 * D * D * (f - 4.0 / 29.0)
        }
    }
    let fy = (lab.l + 16.0) / 116.0;
    let fx = fy + lab.a / 500.0;
    let fz = fy - lab.b / 200.0;
    Xyz {
        x: white.x * finv(fx),
        y: white.y * finv(fy),
        z: white.z * finv(fz),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lab_round_trips_through_xyz_in_both_branches() {
        let white = Colorimeter::new(Illuminant::D50, Observer::Cie1931TwoDegree).white();
        for lab in [
            Lab::new(50.0, 20.0, -30.0),
            Lab::new(3.0, 1.0, -2.0),
            Lab::new(95.0, -5.0, 80.0),
        ] {
            let back = xyz_to_lab(lab_to_xyz(lab, white), white);
            for (p, q) in lab.to_array().iter().zip(back.to_array()) {
                assert!((p - q).abs() < 1e-10, "{lab:?} -> {back:?}");
            }
        }
    }

    #[test]
    fn perfect_white_is_l100_and_neutral() {
        let c = Colorimeter::new(Illuminant::A, Observer::Cie1964TenDegree);
        let lab = c.lab(&Spectrum::constant(1.0));
        assert!((lab.l - 100.0).abs() < 1e-9 && lab.a.abs() < 1e-9 && lab.b.abs() < 1e-9);
        assert!((c.white().y - 100.0).abs() < 1e-9);
    }
}
