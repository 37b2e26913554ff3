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
//! [`RadialTable`] holds a pair of such factors as piecewise polynomials of `r` on `[0, r_max]`, stored as
//! monomials of the local variable `u in [-1, 1]` of each interval, in one of two precisions:
//!
//! - full ([`RadialTable::new`]): degree 6 on intervals of width `1/32` in `x`, interpolated at Chebyshev
//!   nodes. The interpolation error
//!   of degree 6 on a half-width `h = 1/64` is `h^7 max|f^(7)|/7! ~ 2e-13 * 1e-3 ~ 1e-16` of the factors'
//!   scale (`|f^(7)|` of `erfc` and `x e^{-x^2}` is below 1e3 on `x >= 0`);
//! - for a tolerance ([`RadialTable::with_tolerance`]): degree 3 on intervals of width `w` in `x`, the
//!   cubic Hermite interpolants of the degree-6 ones' values and slopes at the interval ends, so that
//!   the table is continuous (to a few `1e-16`) and a distance that rounds differently (another image shift,
//!   another rank's coordinates in [`crate::dist`]) changes its value by rounding only. Their error is at
//!   most [`cubic_error`]`(w) = 9e-8 (32 w)^4` of each factor's scale (the `h^4/384` law of cubic
//!   Hermite interpolation; the largest errors measured on `x in [0, 6]` are `5.6e-8 (32 w)^4`), with
//!   `w` the widest of `1/16 .. 1/256` that keeps it below `tol/1000`; degree 6 where none does (below
//!   `tol = 2.2e-8`, so that plans at tolerance 1e-8 and below keep the full tables, whose real-space
//!   sums other tests hold to `1e-13`). The real-space sum's error from the table is then about
//!   `tol/1000` of the real-space part (the tabulation errors are fixed functions of `r` times random
//!   strengths, so they add like the terms themselves), far below the parts of the error budget
//!   (`0.29 tol` each, [`crate::ewald::params`]). A cubic interval's 8 coefficients fill one 64-byte
//!   line instead of two, which the vectorised evaluation loads and transposes in half the shuffles
//!   (measured at N = 1e6, tolerance 1e-6, 1 thread: real space 10-16 % faster for both kernels).
//!
//! The test `tables_match_formulas` holds the full tables to `1e-14` of each factor's largest value over
//! the range, i.e. to `1e-14` relative of the kernel at every distance, and the cubic ones to their bound.

use super::special;
use super::{TWO_OVER_SQRT_PI, hasimoto_factors};

/// Polynomial degree of the intervals of a full-precision table.
pub const DEGREE: usize = 6;
/// Polynomial degree of the intervals of a table for a tolerance.
pub const CUBIC: usize = 3;
/// Interval width in `x = xi r` of a full-precision table.
const WIDTH_X: f64 = 1.0 / 32.0;
/// Doubles per 64-byte line of the table.
const LINE: usize = 8;
/// Doubles stored per interval of a full-precision table: the `2 (DEGREE + 1)` coefficients padded with
/// zeros to two 64-byte lines, so that the vectorised evaluation loads an interval's coefficients as two
/// aligned 8-lane rows (a cubic table's interval is one line, `2 (CUBIC + 1) = 8`).
pub const STRIDE: usize = 16;
const _: () = assert!(2 * (DEGREE + 1) <= STRIDE && 2 * (CUBIC + 1) == LINE);

/// The largest error of a cubic table of interval width `w` in `x`, relative to each factor's scale
/// (module docs): `9e-8 (32 w)^4`.
pub fn cubic_error(w: f64) -> f64 {
    9e-8 * (32.0 * w).powi(4)
}

/// One 64-byte line of coefficients, aligned to a cache line.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(64))]
struct Line([f64; LINE]);
const _: () = assert!(std::mem::size_of::<Line>() == LINE * 8);

/// Two radial factors `(f0(r), f1(r))` tabulated as piecewise polynomials on `[0, r_max]` (module docs).
#[derive(Clone, Debug, PartialEq)]
pub struct RadialTable {
    /// `1/width` of an interval in `r`.
    inv_h: f64,
    /// Largest tabulated interval index.
    last: usize,
    /// Polynomial degree of the intervals, [`DEGREE`] or [`CUBIC`].
    degree: usize,
    /// Per interval, the coefficients interleaved `[f0_0, f1_0, f0_1, f1_1, ...]` of powers of `u`,
    /// padded with zeros to [`STRIDE`] doubles (two lines) for degree 6, one line for degree 3.
    coef: Vec<Line>,
}

impl RadialTable {
    /// Tabulates `f` (returning both factors at `r`) on `[0, r_max]` for a kernel of splitting `xi`, to
    /// full precision (degree 6, width 1/32 in `x`).
    pub fn new(xi: f64, r_max: f64, f: impl Fn(f64) -> [f64; 2]) -> Self {
        Self::tabulate::<DEGREE>(xi, r_max, WIDTH_X, f)
    }

    /// Tabulates `f` as [`Self::new`], as cubics when they reach `tol/1000` of each factor's scale
    /// (module docs), for a sum of requested relative tolerance `tol`.
    pub fn with_tolerance(xi: f64, r_max: f64, tol: f64, f: impl Fn(f64) -> [f64; 2]) -> Self {
        let mut w = 1.0 / 16.0;
        while cubic_error(w) > 1e-3 * tol && w > 1.0 / 256.0 {
            w *= 0.5;
        }
        if cubic_error(w) <= 1e-3 * tol {
            Self::tabulate::<CUBIC>(xi, r_max, w, f)
        } else {
            Self::new(xi, r_max, f)
        }
    }

    /// Degree-`D` interpolants on intervals of width `width_x` in `x` (module docs): for degree 6 at
    /// Chebyshev nodes; for degree 3 the cubic Hermite interpolant of the degree-6 one's values and
    /// derivatives at the interval's ends, so that neighbouring intervals meet in value and slope (to
    /// the degree-6 fits' `1e-16`) and a distance rounded differently (another image shift, another
    /// rank's coordinates) changes the tabulated factors by rounding only, not by a jump between two
    /// interpolants.
    fn tabulate<const D: usize>(
        xi: f64,
        r_max: f64,
        width_x: f64,
        f: impl Fn(f64) -> [f64; 2],
    ) -> Self {
        let lines = (2 * (D + 1)).div_ceil(LINE);
        let h = width_x / xi;
        let n = ((r_max / h).ceil() as usize).max(1);
        let mut coef = Vec::with_capacity(n * lines);
        for i in 0..n {
            let mono = chebyshev_monomials(DEGREE, (i as f64 + 0.5) * h, h, &f);
            let mut out = [0.0; STRIDE];
            for (c, m) in mono.iter().enumerate() {
                if D == DEGREE {
                    for (p, v) in m.iter().enumerate() {
                        out[2 * p + c] = *v;
                    }
                } else {
                    // values and u-derivatives at u = -1, 1, then p(u) = a0 + a1 u + a2 u^2 + a3 u^3
                    let at = |u: f64| m.iter().rev().fold(0.0, |acc, v| acc * u + v);
                    let dat = |u: f64| {
                        (1..m.len())
                            .rev()
                            .fold(0.0, |acc, k| acc * u + k as f64 * m[k])
                    };
                    let (f0, f1, d0, d1) = (at(-1.0), at(1.0), dat(-1.0), dat(1.0));
                    let (sum, dif, pd) = (0.5 * (f1 + f0), 0.5 * (f1 - f0), 0.5 * (d1 + d0));
                    let a2 = 0.25 * (d1 - d0);
                    let a3 = 0.5 * (pd - dif);
                    for (p, v) in [sum - a2, dif - a3, a2, a3].into_iter().enumerate() {
                        out[2 * p + c] = v;
                    }
                }
            }
            for l in 0..lines {
                coef.push(Line(out[l * LINE..(l + 1) * LINE].try_into().unwrap()));
            }
        }
        RadialTable {
            inv_h: 1.0 / h,
            last: n - 1,
            degree: D,
            coef,
        }
    }

    /// The Stokeslet's factors `(a, b)` of `S^R` at splitting `xi` on `[0, r_max]` (module docs), to full
    /// precision.
    pub fn stokeslet(xi: f64, r_max: f64) -> Self {
        RadialTable::new(xi, r_max, |r| stokeslet_factors(r, xi))
    }

    /// The stresslet's factors `(c~, d)` of `T^R` at splitting `xi` on `[0, r_max]` (module docs), to
    /// full precision.
    pub fn stresslet(xi: f64, r_max: f64) -> Self {
        RadialTable::new(xi, r_max, |r| stresslet_factors(r, xi))
    }

    /// [`Self::stokeslet`] for a sum of relative tolerance `tol` ([`Self::with_tolerance`]).
    pub fn stokeslet_for(xi: f64, r_max: f64, tol: f64) -> Self {
        RadialTable::with_tolerance(xi, r_max, tol, |r| stokeslet_factors(r, xi))
    }

    /// [`Self::stresslet`] for a sum of relative tolerance `tol` ([`Self::with_tolerance`]).
    pub fn stresslet_for(xi: f64, r_max: f64, tol: f64) -> Self {
        RadialTable::with_tolerance(xi, r_max, tol, |r| stresslet_factors(r, xi))
    }

    /// Polynomial degree of the intervals: [`DEGREE`] (two lines per interval) or [`CUBIC`] (one).
    pub fn degree(&self) -> usize {
        self.degree
    }

    /// The table as stored, for vectorised evaluation: the coefficients of all intervals flattened
    /// (per interval [`STRIDE`] doubles for degree [`DEGREE`], 8 for degree [`CUBIC`], interleaved as in
    /// [`Self::eval`] and padded with zeros, length `(last + 1)` times that, the start of each interval
    /// aligned to 64 bytes), `1/width` of an interval in `r`, and the largest interval index `last`.
    pub fn raw(&self) -> (&[f64], f64, usize) {
        // SAFETY: `Line` is `repr(C)` around `[f64; LINE]` with alignment 64 and size `LINE * 8 = 64`,
        // a multiple of its alignment, so the lines of the vector are laid out back to back without
        // padding: `len * LINE` initialised, properly aligned `f64`s starting at the vector's pointer,
        // borrowed for the lifetime of `&self`.
        let flat = unsafe {
            std::slice::from_raw_parts(self.coef.as_ptr() as *const f64, self.coef.len() * LINE)
        };
        (flat, self.inv_h, self.last)
    }

    /// Both factors at `r` in `[0, r_max]` (beyond, the last interval is extrapolated).
    #[inline(always)]
    pub fn eval(&self, r: f64) -> (f64, f64) {
        if self.degree == CUBIC {
            self.eval_degree::<CUBIC>(r)
        } else {
            self.eval_degree::<DEGREE>(r)
        }
    }

    /// [`Self::eval`] of a table of degree `D`.
    #[inline(always)]
    fn eval_degree<const D: usize>(&self, r: f64) -> (f64, f64) {
        let lines = (2 * D + 2).div_ceil(LINE);
        let t = r * self.inv_h;
        let i = (t as usize).min(self.last);
        let u = 2.0 * t - (2 * i + 1) as f64;
        let c = |k: usize| self.coef[i * lines + k / LINE].0[k % LINE];
        let (mut p0, mut p1) = (c(2 * D), c(2 * D + 1));
        for k in (0..D).rev() {
            p0 = p0 * u + c(2 * k);
            p1 = p1 * u + c(2 * k + 1);
        }
        (p0, p1)
    }
}

/// The monomial coefficients (powers of `u in [-1, 1]`) of the degree-`deg` interpolants of both factors
/// of `f` at the Chebyshev nodes of the first kind on `[centre - h/2, centre + h/2]` (`r` clamped at 0).
fn chebyshev_monomials(
    deg: usize,
    centre: f64,
    h: f64,
    f: &impl Fn(f64) -> [f64; 2],
) -> [Vec<f64>; 2] {
    let nc = deg + 1;
    let nodes: Vec<f64> = (0..nc)
        .map(|j| (std::f64::consts::PI * (j as f64 + 0.5) / nc as f64).cos())
        .collect();
    // monomial coefficients of T_k(u), k <= deg
    let mut tmon = vec![vec![0.0f64; nc]; nc];
    tmon[0][0] = 1.0;
    tmon[1][1] = 1.0;
    for k in 2..nc {
        for p in 0..nc {
            let up = if p > 0 { 2.0 * tmon[k - 1][p - 1] } else { 0.0 };
            tmon[k][p] = up - tmon[k - 2][p];
        }
    }
    let vals: Vec<[f64; 2]> = nodes
        .iter()
        .map(|u| f((centre + 0.5 * h * u).max(0.0)))
        .collect();
    std::array::from_fn(|c| {
        // Chebyshev coefficients by the discrete orthogonality at the nodes
        let mut cheb = vec![0.0; nc];
        for (k, ck) in cheb.iter_mut().enumerate() {
            let mut s = 0.0;
            for (j, v) in vals.iter().enumerate() {
                s += v[c] * (std::f64::consts::PI * k as f64 * (j as f64 + 0.5) / nc as f64).cos();
            }
            *ck = s * 2.0 / nc as f64;
        }
        cheb[0] *= 0.5;
        let mut mono = vec![0.0; nc];
        for (k, ck) in cheb.iter().enumerate() {
            for p in 0..nc {
                mono[p] += ck * tmon[k][p];
            }
        }
        mono
    })
}

/// The Stokeslet's radial factors `(a, b)` at `r` (module docs).
fn stokeslet_factors(r: f64, xi: f64) -> [f64; 2] {
    let (a, b, _) = hasimoto_factors(r, xi);
    [a, b]
}

/// The stresslet's radial factors `(c~, d)` at `r` (module docs).
fn stresslet_factors(r: f64, xi: f64) -> [f64; 2] {
    let x = xi * r;
    let (e, g) = special::erfc_and_gaussian(x);
    let c = -2.0 * (3.0 * e + TWO_OVER_SQRT_PI * x * (3.0 + 2.0 * x * x) * g);
    let d = 2.0 * TWO_OVER_SQRT_PI * xi * xi * xi * g;
    [c, d]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The largest errors of the four factors (each relative to its scale: `a(0) = b(0) = 1`,
    /// `|c~(0)| = 6`, `d(0) = 4 xi^3/sqrt(pi)`) of the tables `ts`, `tt` on `[0, rmax]` against the formulas
    /// (`erfc` and `exp`).
    fn worst(ts: &RadialTable, tt: &RadialTable, xi: f64, rmax: f64) -> [f64; 4] {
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
        worst
    }

    /// Full tables within `1e-14` of each factor's scale (module docs: about `1e-16` by the
    /// interpolation error, plus rounding); tables for a tolerance within `tol/1000` (their design
    /// bound, [`cubic_error`] of the chosen width), cubic from `tol = 1e-3` down to `1e-7` and full below.
    /// Cubic tables are continuous across their interval ends (to `4e-15`: the values of neighbouring
    /// intervals there, each within about `1e-16` of the formula, plus the rounding of the
    /// coefficients and of the Horner steps, a few units of `1.1e-16`).
    #[test]
    fn tables_match_formulas() {
        for xi in [0.7, 13.0, 115.0] {
            // x = xi r up to 6 covers r_c at tolerance 1e-14
            let rmax = 6.0 / xi;
            let ts = RadialTable::stokeslet(xi, rmax);
            let tt = RadialTable::stresslet(xi, rmax);
            let w = worst(&ts, &tt, xi, rmax);
            assert!(w.iter().all(|&w| w < 1e-14), "xi {xi}: {w:?}");
            for tol in [1e-3, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-12] {
                let ts = RadialTable::stokeslet_for(xi, rmax, tol);
                let tt = RadialTable::stresslet_for(xi, rmax, tol);
                let cubic = tol >= 1e-7;
                assert_eq!(ts.degree() == CUBIC, cubic, "tol {tol}");
                assert_eq!(tt.degree() == CUBIC, cubic, "tol {tol}");
                let w = worst(&ts, &tt, xi, rmax);
                let bound = if cubic { 1e-3 * tol } else { 1e-14 };
                assert!(w.iter().all(|&w| w <= bound), "xi {xi}, tol {tol}: {w:?}");
                if cubic {
                    // both sides of every interval end, each factor relative to its scale
                    let dmax = 2.0 * TWO_OVER_SQRT_PI * xi * xi * xi;
                    let side = |t: &RadialTable, i: usize, u: f64| {
                        let c = &t.coef[i].0;
                        let p =
                            |f: usize| (0..=CUBIC).rev().fold(0.0, |acc, k| acc * u + c[2 * k + f]);
                        [p(0), p(1)]
                    };
                    for i in 1..=ts.last {
                        let (s0, s1) = (side(&ts, i - 1, 1.0), side(&ts, i, -1.0));
                        let (t0, t1) = (side(&tt, i - 1, 1.0), side(&tt, i, -1.0));
                        let jumps = [
                            (s1[0] - s0[0]).abs(),
                            (s1[1] - s0[1]).abs(),
                            (t1[0] - t0[0]).abs() / 6.0,
                            (t1[1] - t0[1]).abs() / dmax,
                        ];
                        assert!(
                            jumps.iter().all(|&j| j < 4e-15),
                            "xi {xi} tol {tol} end {i}: {jumps:?}"
                        );
                    }
                }
            }
        }
    }
}
