//! The Stokeslet `S_ij(r) = delta_ij/r + r_i r_j/r^3` and its Hasimoto split (formulas.md section 1;
//! Hasimoto 1959; Lindbo and Tornberg 2010, J. Comput. Phys. 229, 8994).
//!
//! All functions take `r = x_target - x_source` (units of length) and the Ewald parameter `xi`
//! (1/length). The tensor forms return `[[f64; 3]; 3]` indexed `[i][j]`; the `*_apply` forms return
//! `sum_j S_ij f_j`.

use super::{TWO_OVER_SQRT_PI, hasimoto_factors, hasimoto_screen};

/// The free-space Stokeslet `S_ij(r) = delta_ij/r + r_i r_j/r^3` (units 1/length), for `r != 0`.
pub fn free_space(r: [f64; 3]) -> [[f64; 3]; 3] {
    let r2 = r[0] * r[0] + r[1] * r[1] + r[2] * r[2];
    let ir = 1.0 / r2.sqrt();
    let ir3 = ir / r2;
    tensor(ir, ir3, r)
}

/// `sum_j S_ij(r) f_j` for the free-space Stokeslet, for `r != 0`.
#[inline]
pub fn free_space_apply(r: [f64; 3], f: [f64; 3]) -> [f64; 3] {
    let r2 = r[0] * r[0] + r[1] * r[1] + r[2] * r[2];
    let ir = 1.0 / r2.sqrt();
    let ir3 = ir / r2;
    apply_ab(ir, ir3, r, f)
}

/// The Hasimoto real-space part
/// `S^R(r) = [erfc(xi r) - (2 xi r/sqrt(pi)) e^{-xi^2 r^2}] I/r + [erfc(xi r) + (2 xi r/sqrt(pi)) e^{-xi^2 r^2}] r r/r^3`
/// (formulas.md section 1), for `r != 0`.
pub fn real_space(r: [f64; 3], xi: f64) -> [[f64; 3]; 3] {
    let r2 = r[0] * r[0] + r[1] * r[1] + r[2] * r[2];
    let rn = r2.sqrt();
    let (a, b, _) = hasimoto_factors(rn, xi);
    tensor(a / rn, b / (rn * r2), r)
}

/// `sum_j S^R_ij(r) f_j` for the Hasimoto real-space part (see [`real_space`]), for `r != 0`.
#[inline]
pub fn real_space_apply(r: [f64; 3], xi: f64, f: [f64; 3]) -> [f64; 3] {
    let r2 = r[0] * r[0] + r[1] * r[1] + r[2] * r[2];
    let rn = r2.sqrt();
    let ir = 1.0 / rn;
    let (a, b, _) = hasimoto_factors(rn, xi);
    apply_ab(a * ir, b * ir * ir * ir, r, f)
}

/// The Fourier multiplier `S^F(k) = 8 pi (1 + k^2/(4 xi^2)) e^{-k^2/(4 xi^2)} (k^2 I - k k)/k^4` for
/// `k != 0` (units length^2), the transform of `S - S^R` (formulas.md section 1).
pub fn fourier(k: [f64; 3], xi: f64) -> [[f64; 3]; 3] {
    let k2 = k[0] * k[0] + k[1] * k[1] + k[2] * k[2];
    let c = 8.0 * std::f64::consts::PI * hasimoto_screen(k2, xi) / (k2 * k2);
    let mut s = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            let d = if i == j { k2 } else { 0.0 };
            s[i][j] = c * (d - k[i] * k[j]);
        }
    }
    s
}

/// `sum_j S^F_ij(k) f_j` for complex `f` given as `(re, im)` parts; the multiplier is real, so it acts on
/// both parts alike. For `k != 0`.
#[inline]
pub fn fourier_apply(k: [f64; 3], xi: f64, f: [f64; 3]) -> [f64; 3] {
    let k2 = k[0] * k[0] + k[1] * k[1] + k[2] * k[2];
    let c = 8.0 * std::f64::consts::PI * hasimoto_screen(k2, xi) / (k2 * k2);
    let kf = k[0] * f[0] + k[1] * f[1] + k[2] * f[2];
    [
        c * (k2 * f[0] - k[0] * kf),
        c * (k2 * f[1] - k[1] * kf),
        c * (k2 * f[2] - k[2] * kf),
    ]
}

/// The self term `lim_{r -> 0} (S^R(r) - S(r)) = -(4 xi/sqrt(pi)) I` (formulas.md section 1), added once for
/// a target that coincides with a source whose own singular term is skipped.
pub fn self_term(xi: f64) -> [[f64; 3]; 3] {
    let c = self_coefficient(xi);
    [[c, 0.0, 0.0], [0.0, c, 0.0], [0.0, 0.0, c]]
}

/// The scalar `-(4 xi/sqrt(pi))` of [`self_term`].
#[inline]
pub fn self_coefficient(xi: f64) -> f64 {
    -2.0 * TWO_OVER_SQRT_PI * xi
}

#[inline]
fn tensor(a: f64, b: f64, r: [f64; 3]) -> [[f64; 3]; 3] {
    let mut s = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            s[i][j] = b * r[i] * r[j] + if i == j { a } else { 0.0 };
        }
    }
    s
}

#[inline]
fn apply_ab(a: f64, b: f64, r: [f64; 3], f: [f64; 3]) -> [f64; 3] {
    let rf = b * (r[0] * f[0] + r[1] * f[1] + r[2] * f[2]);
    [
        a * f[0] + rf * r[0],
        a * f[1] + rf * r[1],
        a * f[2] + rf * r[2],
    ]
}
