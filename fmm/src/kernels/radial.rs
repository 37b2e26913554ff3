//! Tabulated radial factors of the Ewald real-space kernels, for the inner loop of the real-space sum.
//!
//! Both real-space kernels are `G^R(r) = alpha(r) A(r) + beta(r) B(r)` with tensor parts `A, B` built from
//! `r` and radial factors that are smooth functions of `x = xi r` once the singular powers of `r` are
//! taken out:
//!
//! - Stokeslet (formulas.md section 1): `S^R f = (a/r) f + (b/r^3) (r.f) r` with
//!   `a(x) = erfc(x) - (2x/sqrt(pi)) e^{-x^2}` and `b(x) = erfc(x) + (2x/sqrt(pi)) e^{-x^2}`;
//! - stresslet (af Klinteberg and Tornberg 2014): `T^R = (c~/r^5) r r r + d (delta r + ...)` with
//!   `c~(x) = -2 [3 erfc(x) + (2x/sqrt(pi)) (3 + 2x^2) e^{-x^2}]` and `d(x) = (4 xi^3/sqrt(pi)) e^{-x^2}`.
//!
//! [`RadialTable`] holds a pair of such factors as piecewise polynomials of `r` on `[0, r_max]`: degree
//! [`DEGREE`] on intervals of width `1/32` in `x`, interpolated at Chebyshev nodes and stored as monomials
//! of the local variable `u in [-1, 1]`. The interpolation error of degree 6 on a half-width `h = 1/64` is
//! `h^7 max|f^(7)|/7! ~ 2e-13 * 1e-3 ~ 1e-16` of the factors' scale (`|f^(7)|` of `erfc` and `x e^{-x^2}` is
//! below 1e3 on `x >= 0`); the test `tables_match_formulas` holds the tables to `1e-14` of each factor's
//! largest value over the range, i.e. to `1e-14` relative of the kernel at every distance.

use super::special;
use super::{TWO_OVER_SQRT_PI, hasimoto_factors};

/// Polynomial degree of each interval.
pub const DEGREE: usize = 6;
/// Interval width in `x = xi r`.
const WIDTH_X: f64 = 1.0 / 32.0;
const NC: usize = DEGREE + 1;
/// Doubles stored per interval: the `2 (DEGREE + 1)` coefficients padded with zeros to two 64-byte rows,
/// so that the vectorised evaluation loads an interval's coefficients as two aligned 8-lane rows.
pub const STRIDE: usize = 16;
const _: () = assert!(2 * NC <= STRIDE);

/// The coefficients of one interval (module docs), aligned to a cache line.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(64))]
struct Interval([f64; STRIDE]);
const _: () = assert!(std::mem::size_of::<Interval>() == STRIDE * 8);

/// Two radial factors `(f0(r), f1(r))` tabulated as piecewise polynomials on `[0, r_max]` (module docs).
#[derive(Clone, Debug, PartialEq)]
pub struct RadialTable {
    /// `1/width` of an interval in `r`.
    inv_h: f64,
    /// Largest tabulated interval index.
    last: usize,
    /// Per interval, the coefficients interleaved `[f0_0, f1_0, f0_1, f1_1, ...]` of powers of `u`,
    /// padded with zeros to [`STRIDE`].
    coef: Vec<Interval>,
}

impl RadialTable {
    /// Tabulates `f` (returning both factors at `r`) on `[0, r_max]` for a kernel of splitting `xi`.
    pub fn new(xi: f64, r_max: f64, f: impl Fn(f64) -> [f64; 2]) -> Self {
        let h = WIDTH_X / xi;
        let n = ((r_max / h).ceil() as usize).max(1);
        // Chebyshev nodes of the first kind and the matrix of T_k(u_j)
        let nodes: [f64; NC] =
            std::array::from_fn(|j| (std::f64::consts::PI * (j as f64 + 0.5) / NC as f64).cos());
        // monomial coefficients of T_k(u), k <= DEGREE
        let mut tmon = [[0.0f64; NC]; NC];
        tmon[0][0] = 1.0;
        tmon[1][1] = 1.0;
        for k in 2..NC {
            for p in 0..NC {
                let up = if p > 0 { 2.0 * tmon[k - 1][p - 1] } else { 0.0 };
                tmon[k][p] = up - tmon[k - 2][p];
            }
        }
        let coef = (0..n)
            .map(|i| {
                let centre = (i as f64 + 0.5) * h;
                let vals: [[f64; 2]; NC] =
                    std::array::from_fn(|j| f((centre + 0.5 * h * nodes[j]).max(0.0)));
                let mut out = [0.0; STRIDE];
                for c in 0..2 {
                    // Chebyshev coefficients by the discrete orthogonality at the nodes
                    let mut cheb = [0.0; NC];
                    for (k, ck) in cheb.iter_mut().enumerate() {
                        let mut s = 0.0;
                        for (j, v) in vals.iter().enumerate() {
                            s += v[c]
                                * (std::f64::consts::PI * k as f64 * (j as f64 + 0.5) / NC as f64)
                                    .cos();
                        }
                        *ck = s * 2.0 / NC as f64;
                    }
                    cheb[0] *= 0.5;
                    for (k, ck) in cheb.iter().enumerate() {
                        for p in 0..NC {
                            out[2 * p + c] += ck * tmon[k][p];
                        }
                    }
                }
                Interval(out)
            })
            .collect();
        RadialTable {
            inv_h: 1.0 / h,
            last: n - 1,
            coef,
        }
    }

    /// The Stokeslet's factors `(a, b)` of `S^R` at splitting `xi` on `[0, r_max]` (module docs).
    pub fn stokeslet(xi: f64, r_max: f64) -> Self {
        RadialTable::new(xi, r_max, |r| {
            let (a, b, _) = hasimoto_factors(r, xi);
            [a, b]
        })
    }

    /// The stresslet's factors `(c~, d)` of `T^R` at splitting `xi` on `[0, r_max]` (module docs).
    pub fn stresslet(xi: f64, r_max: f64) -> Self {
        RadialTable::new(xi, r_max, |r| {
            let x = xi * r;
            let (e, g) = special::erfc_and_gaussian(x);
            let c = -2.0 * (3.0 * e + TWO_OVER_SQRT_PI * x * (3.0 + 2.0 * x * x) * g);
            let d = 2.0 * TWO_OVER_SQRT_PI * xi * xi * xi * g;
            [c, d]
        })
    }

    /// The table as stored, for vectorised evaluation: the coefficients of all intervals flattened
    /// ([`STRIDE`] per interval, interleaved as in [`Self::eval`] and padded with zeros, length
    /// `(last + 1) STRIDE`, the start of each interval aligned to 64 bytes), `1/width` of an interval in
    /// `r`, and the largest interval index `last`.
    pub fn raw(&self) -> (&[f64], f64, usize) {
        // SAFETY: `Interval` is `repr(C)` around `[f64; STRIDE]` with alignment 64 and size
        // `STRIDE * 8 = 128`, a multiple of its alignment, so the intervals of the vector are laid out
        // back to back without padding: `len * STRIDE` initialised, properly aligned `f64`s starting
        // at the vector's pointer, borrowed for the lifetime of `&self`.
        let flat = unsafe {
            std::slice::from_raw_parts(self.coef.as_ptr() as *const f64, self.coef.len() * STRIDE)
        };
        (flat, self.inv_h, self.last)
    }

    /// Both factors at `r` in `[0, r_max]` (beyond, the last interval is extrapolated).
    #[inline(always)]
    pub fn eval(&self, r: f64) -> (f64, f64) {
        let t = r * self.inv_h;
        let i = (t as usize).min(self.last);
        let u = 2.0 * t - (2 * i + 1) as f64;
        let c = &self.coef[i].0;
        let (mut p0, mut p1) = (c[2 * DEGREE], c[2 * DEGREE + 1]);
        for k in (0..DEGREE).rev() {
            p0 = p0 * u + c[2 * k];
            p1 = p1 * u + c[2 * k + 1];
        }
        (p0, p1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tables_match_formulas() {
        for xi in [0.7, 13.0, 115.0] {
            // x = xi r up to 6 covers r_c at tolerance 1e-14
            let rmax = 6.0 / xi;
            let ts = RadialTable::stokeslet(xi, rmax);
            let tt = RadialTable::stresslet(xi, rmax);
            let dmax = 2.0 * TWO_OVER_SQRT_PI * xi * xi * xi;
            let mut worst = [0.0f64; 4];
            for i in 0..=20_000 {
                let r = rmax * i as f64 / 20_000.0;
                let (a, b) = ts.eval(r);
                let x = xi * r;
                let (e, g) = special::erfc_and_gaussian(x);
                let t = TWO_OVER_SQRT_PI * x * g;
                worst[0] = worst[0].max((a - (e - t)).abs());
                worst[1] = worst[1].max((b - (e + t)).abs());
                let (c, d) = tt.eval(r);
                let cr = -2.0 * (3.0 * e + TWO_OVER_SQRT_PI * x * (3.0 + 2.0 * x * x) * g);
                worst[2] = worst[2].max((c - cr).abs() / 6.0);
                worst[3] = worst[3].max((d - dmax * g).abs() / dmax);
            }
            // scales: a(0) = b(0) = 1, |c~(0)| = 6, d(0) = dmax
            assert!(worst.iter().all(|&w| w < 1e-14), "xi {xi}: {worst:?}");
        }
    }
}
