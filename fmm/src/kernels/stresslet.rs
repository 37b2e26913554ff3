//! The stresslet `T_ijk(r) = -6 r_i r_j r_k/r^5` and its Ewald split with the Hasimoto screening
//! (formulas.md section 1; af Klinteberg and Tornberg 2014, Int. J. Numer. Meth. Fluids 76, 669).
//!
//! All functions take `r = x_target - x_source` (length) and `xi` (1/length). `T` is odd in `r`, so the
//! direction matters: the fast layer's stresslet sum is `u_i = sum_s T_ijk(x_t - x_s) f_j n_k`, and the
//! boundary-integral double layer is minus this sum (DESIGN.md section 3). The tensor forms return
//! `[[[f64; 3]; 3]; 3]` indexed `[i][j][k]`; `T` and its parts are fully symmetric in `i, j, k`, so only
//! the symmetric part of `f n^T` contributes.

use super::{TWO_OVER_SQRT_PI, hasimoto_screen};

/// The free-space stresslet `T_ijk(r) = -6 r_i r_j r_k/r^5` (units 1/length^2), for `r != 0`.
pub fn free_space(r: [f64; 3]) -> [[[f64; 3]; 3]; 3] {
    let r2 = r[0] * r[0] + r[1] * r[1] + r[2] * r[2];
    let c = -6.0 / (r2 * r2 * r2.sqrt());
    tensor(c, 0.0, r)
}

/// `sum_jk T_ijk(r) f_j n_k` for the free-space stresslet, for `r != 0`.
#[inline]
pub fn free_space_apply(r: [f64; 3], f: [f64; 3], n: [f64; 3]) -> [f64; 3] {
    let r2 = r[0] * r[0] + r[1] * r[1] + r[2] * r[2];
    let c = -6.0 / (r2 * r2 * r2.sqrt());
    apply_ab(c, 0.0, r, f, n)
}

/// The real-space part (af Klinteberg and Tornberg 2014, formulas.md section 1)
/// `T^R_ijk(r) = -(2/r^4) [3 erfc(xi r)/r + (2 xi/sqrt(pi))(3 + 2 xi^2 r^2) e^{-xi^2 r^2}] r_i r_j r_k
///  + (4 xi^3/sqrt(pi)) e^{-xi^2 r^2} (delta_ij r_k + delta_jk r_i + delta_ki r_j)`, for `r != 0`.
pub fn real_space(r: [f64; 3], xi: f64) -> [[[f64; 3]; 3]; 3] {
    let (c, d) = real_coefficients(r, xi);
    tensor(c, d, r)
}

/// `sum_jk T^R_ijk(r) f_j n_k` for the real-space part (see [`real_space`]), for `r != 0`.
#[inline]
pub fn real_space_apply(r: [f64; 3], xi: f64, f: [f64; 3], n: [f64; 3]) -> [f64; 3] {
    let (c, d) = real_coefficients(r, xi);
    apply_ab(c, d, r, f, n)
}

/// The Fourier multiplier `T^F_ijk(k) = i B_ijk(k)` (units length), returned as the real tensor
/// `B_ijk = (8 pi/k^4) [k^2 (delta_ij k_k + delta_jk k_i + delta_ki k_j) - 2 k_i k_j k_k]
/// (1 + k^2/(4 xi^2)) e^{-k^2/(4 xi^2)}` with `T^F` purely imaginary, for `k != 0`. The sign goes with the
/// transform `int T(r) e^{-i k.r} d^3r` of the crate docs (af Klinteberg and Tornberg 2014 write
/// `i` for the same convention; the test that the total does not depend on `xi` pins it).
pub fn fourier(k: [f64; 3], xi: f64) -> [[[f64; 3]; 3]; 3] {
    let k2 = k[0] * k[0] + k[1] * k[1] + k[2] * k[2];
    let c = fourier_coefficient(k2, xi);
    let mut t = [[[0.0; 3]; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            for l in 0..3 {
                let mut s = -2.0 * k[i] * k[j] * k[l];
                if i == j {
                    s += k2 * k[l];
                }
                if j == l {
                    s += k2 * k[i];
                }
                if l == i {
                    s += k2 * k[j];
                }
                t[i][j][l] = c * s;
            }
        }
    }
    t
}

/// `sum_jk B_ijk(k) q_jk` for the real tensor `B` of [`fourier`] and a symmetric `q` given as
/// `[q_xx, q_yy, q_zz, q_xy, q_xz, q_yz]`: `c(k) [k^2 (2 q k + tr(q) k) - 2 k (k.q.k)]`.
#[inline]
pub fn fourier_apply_sym(k: [f64; 3], xi: f64, q: [f64; 6]) -> [f64; 3] {
    let k2 = k[0] * k[0] + k[1] * k[1] + k[2] * k[2];
    let c = fourier_coefficient(k2, xi);
    fourier_sym_unscaled(k, k2, q).map(|v| c * v)
}

/// `[k^2 (2 q k + tr(q) k) - 2 k (k.q.k)]` for symmetric `q` (layout of [`fourier_apply_sym`]).
#[inline]
pub(crate) fn fourier_sym_unscaled(k: [f64; 3], k2: f64, q: [f64; 6]) -> [f64; 3] {
    let qk = [
        q[0] * k[0] + q[3] * k[1] + q[4] * k[2],
        q[3] * k[0] + q[1] * k[1] + q[5] * k[2],
        q[4] * k[0] + q[5] * k[1] + q[2] * k[2],
    ];
    let tr = q[0] + q[1] + q[2];
    let kqk = k[0] * qk[0] + k[1] * qk[1] + k[2] * qk[2];
    [
        k2 * (2.0 * qk[0] + tr * k[0]) - 2.0 * k[0] * kqk,
        k2 * (2.0 * qk[1] + tr * k[1]) - 2.0 * k[1] * kqk,
        k2 * (2.0 * qk[2] + tr * k[2]) - 2.0 * k[2] * kqk,
    ]
}

/// The symmetric part of `f n^T` as `[q_xx, q_yy, q_zz, q_xy, q_xz, q_yz]`.
#[inline]
pub fn symmetric_dipole(f: [f64; 3], n: [f64; 3]) -> [f64; 6] {
    [
        f[0] * n[0],
        f[1] * n[1],
        f[2] * n[2],
        0.5 * (f[0] * n[1] + f[1] * n[0]),
        0.5 * (f[0] * n[2] + f[2] * n[0]),
        0.5 * (f[1] * n[2] + f[2] * n[1]),
    ]
}

/// The scalar `8 pi (1 + k^2/(4 xi^2)) e^{-k^2/(4 xi^2)}/k^4` of [`fourier`].
#[inline]
pub(crate) fn fourier_coefficient(k2: f64, xi: f64) -> f64 {
    8.0 * std::f64::consts::PI * hasimoto_screen(k2, xi) / (k2 * k2)
}

/// The self term `lim_{r -> 0} (T^R(r) - T(r))`: zero, since both parts are odd in `r` and their difference
/// is smooth (it vanishes like `r`). A coincident source-target pair contributes nothing.
pub fn self_term(_xi: f64) -> [[[f64; 3]; 3]; 3] {
    [[[0.0; 3]; 3]; 3]
}

/// The coefficients `(c, d)` of `T^R = c r r r + d (delta r + ...)`.
#[inline]
fn real_coefficients(r: [f64; 3], xi: f64) -> (f64, f64) {
    let r2 = r[0] * r[0] + r[1] * r[1] + r[2] * r[2];
    let rn = r2.sqrt();
    let x = xi * rn;
    let (e, g) = super::special::erfc_and_gaussian(x);
    let ir = 1.0 / rn;
    let ir2 = ir * ir;
    let c = -2.0 * ir2 * ir2 * (3.0 * e * ir + TWO_OVER_SQRT_PI * xi * (3.0 + 2.0 * x * x) * g);
    let d = 2.0 * TWO_OVER_SQRT_PI * xi * xi * xi * g;
    (c, d)
}

#[inline]
fn tensor(c: f64, d: f64, r: [f64; 3]) -> [[[f64; 3]; 3]; 3] {
    let mut t = [[[0.0; 3]; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            for l in 0..3 {
                let mut s = c * r[i] * r[j] * r[l];
                if i == j {
                    s += d * r[l];
                }
                if j == l {
                    s += d * r[i];
                }
                if l == i {
                    s += d * r[j];
                }
                t[i][j][l] = s;
            }
        }
    }
    t
}

/// `sum_jk (c r_i r_j r_k + d (delta_ij r_k + delta_jk r_i + delta_ki r_j)) f_j n_k`
/// `= c r_i (r.f)(r.n) + d (f_i (r.n) + r_i (f.n) + n_i (r.f))`.
#[inline]
fn apply_ab(c: f64, d: f64, r: [f64; 3], f: [f64; 3], n: [f64; 3]) -> [f64; 3] {
    let rf = r[0] * f[0] + r[1] * f[1] + r[2] * f[2];
    let rn = r[0] * n[0] + r[1] * n[1] + r[2] * n[2];
    let fn_ = f[0] * n[0] + f[1] * n[1] + f[2] * n[2];
    let a = c * rf * rn + d * fn_;
    [
        a * r[0] + d * (f[0] * rn + n[0] * rf),
        a * r[1] + d * (f[1] * rn + n[1] * rf),
        a * r[2] + d * (f[2] * rn + n[2] * rf),
    ]
}
