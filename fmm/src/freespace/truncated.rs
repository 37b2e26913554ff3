//! The Fourier transform of the truncated biharmonic Green's function (Vico, Greengard and Ferrando 2016),
//! from which the truncated Stokeslet's transform follows.
//!
//! The Stokeslet is `S_ij = (delta_ij lap - d_i d_j) B` with the biharmonic `B(r) = r` (`lap^2 r = -8 pi
//! delta`). Truncated at a radius `R`, `B_R(r) = r` for `r < R` and `0` beyond, whose transform is
//!
//! `B_R^(k) = (4 pi/k) int_0^R r^2 sin(k r) dr = 4 pi R^4 g(k R)`,
//! `g(x) = (2 x sin x - x^2 cos x + 2 (cos x - 1))/x^4 = sum_n (-1)^n x^(2n)/((2n + 1)! (2n + 4))`,
//!
//! finite at `k = 0` (`B_R^(0) = pi R^4`). Then `S_R^(k) = (k_i k_j - k^2 delta_ij) B_R^(k)`; with the
//! untruncated `B^(k) = -8 pi/k^4` it is the familiar `8 pi (k^2 delta - k k)/k^4`. `S_R = S` for `r < R`
//! (the truncation adds single and double layers on the sphere `r = R` only), and `S_R^(0) = 0`.

use std::f64::consts::PI;

/// Below this `x = k R` the series of `g` is used (the closed form loses `~ -log10(x^4/4)` digits to
/// cancellation; at `x = 1.5` that is under one digit, and the series' 14 terms are exact to round-off
/// up to `x = 2`).
const SERIES_BELOW: f64 = 1.5;

/// `g(x)` of the module docs (dimensionless), so that `B_R^(k) = 4 pi R^4 g(k R)`.
pub fn g_truncated(x: f64) -> f64 {
    let x = x.abs();
    if x < SERIES_BELOW {
        // term_n = (-1)^n x^(2n)/(2n + 1)!, divided by (2n + 4)
        let x2 = x * x;
        let mut term = 1.0;
        let mut sum = 0.0;
        for n in 0..14 {
            sum += term / (2 * n + 4) as f64;
            term *= -x2 / (((2 * n + 2) * (2 * n + 3)) as f64);
        }
        sum
    } else {
        let (s, c) = x.sin_cos();
        let x2 = x * x;
        (2.0 * x * s - x2 * c + 2.0 * (c - 1.0)) / (x2 * x2)
    }
}

/// The transform `B_R^(k)` (length^4 for a length-unit `r`) of the biharmonic `r` truncated at radius
/// `r_trunc`, at wavenumber `k = |k|` (module docs).
pub fn biharmonic_truncated(k: f64, r_trunc: f64) -> f64 {
    let r2 = r_trunc * r_trunc;
    4.0 * PI * r2 * r2 * g_truncated(k * r_trunc)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Series and closed form agree where both are accurate (`x` in `[1, 2]`: the closed form loses at
    /// most `log10(4/x^4) < 0.7` digits, the series' truncation is below `2^28/29!/32 ~ 1e-24`), and the
    /// transform matches a Gauss-Legendre quadrature of `(4 pi/k) int_0^R r^2 sin(kr) dr` to `1e-13`.
    #[test]
    fn series_matches_closed_form_and_quadrature() {
        for i in 0..=20 {
            let x = 1.0 + i as f64 * 0.05;
            let (s, c) = x.sin_cos();
            let closed = (2.0 * x * s - x * x * c + 2.0 * (c - 1.0)) / x.powi(4);
            let mut term = 1.0;
            let mut series = 0.0;
            for n in 0..14 {
                series += term / (2 * n + 4) as f64;
                term *= -x * x / (((2 * n + 2) * (2 * n + 3)) as f64);
            }
            assert!(
                (closed - series).abs() < 1e-14,
                "x = {x}: {closed} {series}"
            );
        }
        assert_eq!(g_truncated(0.0), 0.25);
        let nodes = crate::ewald::window::gauss_legendre(200);
        let r = 1.7;
        for k in [1e-6, 0.3, 1.0, 4.0, 17.0, 60.0] {
            // int_0^R r^2 sin(kr) dr by 200-point Gauss-Legendre (exact to round-off for kR <= 100)
            let q: f64 = nodes
                .iter()
                .map(|&(z, w)| {
                    let s = 0.5 * r * (z + 1.0);
                    0.5 * r * w * s * s * (k * s).sin()
                })
                .sum();
            let want = 4.0 * PI / k * q;
            let got = biharmonic_truncated(k, r);
            assert!(
                (got - want).abs() <= 1e-13 * PI * r.powi(4),
                "k = {k}: {got} {want}"
            );
        }
    }
}
