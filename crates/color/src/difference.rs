//! Colour differences: CIEDE2000 (CIE 142:2001; Sharma, Wu & Dalal 2005) via palette.

use crate::colorimetry::Lab;
use palette::color_difference::Ciede2000;

/// CIEDE2000 difference with kL = kC = kH = 1. The white point does not enter the formula, so the
/// palette type's D65 tag is only a placeholder: both colours must share whatever white they were
/// computed against.
pub fn delta_e2000(lab1: Lab, lab2: Lab) -> f64 {
    let p = |c: Lab| palette::Lab::<palette::white_point::D65, f64>::new(c.l, c.a, c.b);
    p(lab1).difference(p(lab2))
}

/// CIE 1976 Delta E*ab: the Euclidean distance in CIELab (what the editor's colour steps are
/// sized in, paper section 8.2).
pub fn delta_e76(lab1: Lab, lab2: Lab) -> f64 {
    ((lab1.l - lab2.l).powi(2) + (lab1.a - lab2.a).powi(2) + (lab1.b - lab2.b).powi(2)).sqrt()
}
