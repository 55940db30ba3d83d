//! CIE XYZ -> sRGB (IEC 61966-2-1): Bradford chromatic adaptation from the illuminant's white to
//! sRGB's D65 white, the primaries' matrix, gamma encoding, an in-gamut flag and clipping for
//! display.

use crate::colorimetry::Xyz;
use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

/// Linear components may leave [0, 1] by this much and still count as in gamut (table rounding).
pub const GAMUT_TOLERANCE: f64 = 1e-6;

/// sRGB chromaticities of the primaries and the white (IEC 61966-2-1).
const PRIMARIES_XY: [[f64; 2]; 3] = [[0.64, 0.33], [0.30, 0.60], [0.15, 0.06]];
const WHITE_XY: [f64; 2] = [0.3127, 0.3290];

/// Bradford cone-response matrix (Lam 1985; CIE 160:2004 / ICC).
#[rustfmt::skip]
const BRADFORD: [f64; 9] = [
     0.8951,  0.2664, -0.1614,
    -0.7502,  1.7135,  0.0367,
     0.0389, -0.0685,  1.0296,
];

/// An sRGB colour. `r, g, b` are gamma-encoded but NOT clipped, so out-of-gamut colours keep
/// their direction; use [`Srgb::clipped`] or [`Srgb::to_u8`] to display.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Srgb {
    pub r: f64,
    pub g: f64,
    pub b: f64,
    /// True when all three linear components lie in [0, 1] (within [`GAMUT_TOLERANCE`]).
    pub in_gamut: bool,
}

impl Srgb {
    /// Encoded components clipped to [0, 1] (clipping happens on the linear values).
    pub fn clipped(&self) -> [f64; 3] {
        [self.r, self.g, self.b].map(|v| encode(decode(v).clamp(0.0, 1.0)))
    }
    /// 8-bit display values after clipping.
    pub fn to_u8(&self) -> [u8; 3] {
        self.clipped().map(|v| (v * 255.0).round() as u8)
    }
    /// `#rrggbb` after clipping.
    pub fn hex(&self) -> String {
        let [r, g, b] = self.to_u8();
        format!("#{r:02x}{g:02x}{b:02x}")
    }
}

/// IEC 61966-2-1 encoding (the linear segment also serves negative values).
pub fn encode(linear: f64) -> f64 {
    if linear <= 0.0031308 {
        12.92 * linear
    } else {
        1.055 * linear.powf(1.0 / 2.4) - 0.055
    }
}

/// IEC 61966-2-1 decoding, the inverse of [`encode`].
pub fn decode(encoded: f64) -> f64 {
    if encoded <= 0.04045 {
        encoded / 12.92
    } else {
        ((encoded + 0.055) / 1.055).powf(2.4)
    }
}

fn xy_to_xyz(xy: [f64; 2]) -> Vector3<f64> {
    Vector3::new(xy[0] / xy[1], 1.0, (1.0 - xy[0] - xy[1]) / xy[1])
}

/// Linear sRGB -> XYZ (Y = 1 scale) from the primaries and white (SMPTE RP 177 construction).
fn rgb_to_xyz_matrix() -> Matrix3<f64> {
    let p = Matrix3::from_columns(&PRIMARIES_XY.map(xy_to_xyz));
    let s = p.try_inverse().expect("sRGB primaries are independent") * xy_to_xyz(WHITE_XY);
    p * Matrix3::from_diagonal(&s)
}

/// Bradford (von Kries in the Bradford cone space) adaptation from `src` white to `dst` white.
pub fn bradford(src: Vector3<f64>, dst: Vector3<f64>) -> Matrix3<f64> {
    let m = Matrix3::from_row_slice(&BRADFORD);
    let (s, d) = (m * src, m * dst);
    let gain = Matrix3::from_diagonal(&Vector3::new(d.x / s.x, d.y / s.y, d.z / s.z));
    m.try_inverse().expect("Bradford matrix is invertible") * gain * m
}

/// Converts XYZ (Y = 100 scale, relative to `white`) to sRGB. The adaptation always runs from
/// the illuminant's computed white to sRGB's white; for D65 it is a near-identity that makes a
/// perfect white land exactly on (1, 1, 1).
#[derive(Debug, Clone)]
pub struct SrgbEncoder {
    xyz100_to_linear: Matrix3<f64>,
}

impl SrgbEncoder {
    pub fn new(white: Xyz) -> SrgbEncoder {
        let src = Vector3::new(white.x, white.y, white.z) / white.y;
        let dst = xy_to_xyz(WHITE_XY);
        let to_rgb = rgb_to_xyz_matrix()
            .try_inverse()
            .expect("sRGB matrix is invertible");
        SrgbEncoder {
            xyz100_to_linear: to_rgb * bradford(src, dst) / 100.0,
        }
    }

    /// Linear sRGB components (not clipped).
    pub fn linear(&self, xyz: Xyz) -> [f64; 3] {
        let v = self.xyz100_to_linear * Vector3::new(xyz.x, xyz.y, xyz.z);
        [v.x, v.y, v.z]
    }

    pub fn srgb(&self, xyz: Xyz) -> Srgb {
        let lin = self.linear(xyz);
        let in_gamut = lin
            .iter()
            .all(|v| (-GAMUT_TOLERANCE..=1.0 + GAMUT_TOLERANCE).contains(v));
        let [r, g, b] = lin.map(encode);
        Srgb { r, g, b, in_gamut }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matrix_matches_iec_61966_2_1() {
        // The standard prints RGB -> XYZ to 4 decimals: the derived matrix must round to it.
        #[rustfmt::skip]
        let forward = [0.4124, 0.3576, 0.1805, 0.2126, 0.7152, 0.0722, 0.0193, 0.1192, 0.9505];
        let m = rgb_to_xyz_matrix();
        for (i, p) in forward.iter().enumerate() {
            assert!(
                (m[(i / 3, i % 3)] - p).abs() <= 5e-5,
                "entry {i}: {} vs {p}",
                m[(i / 3, i % 3)]
            );
        }
        // Its printed inverse was computed from the rounded forward matrix, hence 5e-4.
        #[rustfmt::skip]
        let inverse = [3.2406, -1.5372, -0.4986, -0.9689, 1.8758, 0.0415, 0.0557, -0.2040, 1.0570];
        let mi = m.try_inverse().unwrap();
        for (i, p) in inverse.iter().enumerate() {
            assert!(
                (mi[(i / 3, i % 3)] - p).abs() <= 5e-4,
                "entry {i}: {} vs {p}",
                mi[(i / 3, i % 3)]
            );
        }
    }

    #[test]
    fn encode_decode_round_trip_and_clip() {
        for v in [-0.1, 0.0, 0.002, 0.2, 0.9, 1.0, 1.3] {
            assert!((decode(encode(v)) - v).abs() < 1e-12);
        }
        let s = Srgb {
            r: 1.2,
            g: -0.1,
            b: 0.5,
            in_gamut: false,
        };
        let c = s.clipped();
        assert!((c[0] - 1.0).abs() < 1e-12 && c[1] == 0.0 && (c[2] - 0.5).abs() < 1e-12);
        assert_eq!(s.hex(), "#ff0080");
    }
}
