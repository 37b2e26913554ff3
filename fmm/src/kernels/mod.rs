//! Point-pair kernels of periodic Stokes flow: the Stokeslet and the stresslet, each in its free-space form,
//! its Hasimoto (Ewald) real-space part, its Fourier multiplier and its self term.
//!
//! Conventions (DESIGN.md section 3): `S_ij(r) = delta_ij/r + r_i r_j/r^3`, `T_ijk(r) = -6 r_i r_j r_k/r^5`,
//! with `r = x_target - x_source` and no `1/(8 pi mu)` prefactor. The Ewald split with parameter `xi`
//! (units 1/length) is `S = S^R + S^F` (Hasimoto 1959, as in Lindbo and Tornberg 2010), and
//! `T = T^R + T^F` (af Klinteberg and Tornberg 2014). The Fourier multipliers are the transforms
//! `G^F(k) = int G^F(r) e^{-i k.r} d^3r`, so a periodic sum reads
//! `u(x) = sum_images G^R(x - x_n - p) q_n + (1/V) sum_{k != 0} G^F(k) q^(k) e^{i k.x}`, with
//! `q^(k) = sum_n q_n e^{-i k.x_n}`.

pub mod radial;
pub mod special;
pub mod stokeslet;
pub mod stresslet;

use std::fmt;

/// Which kernel a sum evaluates.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum KernelKind {
    /// The Stokeslet `S_ij(r) f_j` (strength: a force `f`, 3 components).
    Stokeslet,
    /// The stresslet `T_ijk(r) f_j n_k` (strength: a force `f` and a normal `n`, 3 + 3 components).
    Stresslet,
}

impl fmt::Display for KernelKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            KernelKind::Stokeslet => write!(f, "stokeslet"),
            KernelKind::Stresslet => write!(f, "stresslet"),
        }
    }
}

/// `2/sqrt(pi)`.
pub(crate) const TWO_OVER_SQRT_PI: f64 = std::f64::consts::FRAC_2_SQRT_PI;

/// The Hasimoto radial factors at distance `r > 0`: `(a, b)` with
/// `a = erfc(xi r) - (2 xi r/sqrt(pi)) e^{-xi^2 r^2}` and `b = erfc(xi r) + (2 xi r/sqrt(pi)) e^{-xi^2 r^2}`
/// (the brackets of `S^R`, formulas.md section 1), and the Gaussian `e^{-xi^2 r^2}`.
#[inline]
pub(crate) fn hasimoto_factors(r: f64, xi: f64) -> (f64, f64, f64) {
    let x = xi * r;
    let (e, g) = special::erfc_and_gaussian(x);
    let t = TWO_OVER_SQRT_PI * x * g;
    (e - t, e + t, g)
}

/// The Hasimoto k-space screening factor `(1 + k^2/(4 xi^2)) e^{-k^2/(4 xi^2)}` at `k2 = |k|^2`.
#[inline]
pub fn hasimoto_screen(k2: f64, xi: f64) -> f64 {
    let s = k2 / (4.0 * xi * xi);
    (1.0 + s) * (-s).exp()
}
