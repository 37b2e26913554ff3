//! The spreading window: the exponential of semicircle (ES) `psi(z) = exp(beta (sqrt(1 - z^2) - 1))`
//! (Barnett, Magland and af Klinteberg 2019; the default), or the truncated Gaussian
//! `psi(z) = exp(-beta z^2)` of the original spectral Ewald method (Lindbo and Tornberg 2010, who take
//! `beta = m^2/2` with `m = 0.95 sqrt(pi P)`, i.e. `beta ~ 1.42 P`), both on `|z| <= 1` and zero outside,
//! with a support of `P` grid points per dimension (`z = s/(P/2)`, `s` in grid spacings). The Fourier
//! transform of the truncated window, needed for the deconvolution, is computed by Gauss-Legendre
//! quadrature (neither truncated window has a closed-form transform), so the deconvolution is exact for
//! the window as used and its truncation shows only as aliasing, which the error model of
//! [`super::params`] counts.

/// The shape of the spreading window.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum WindowKind {
    /// Exponential of semicircle `exp(beta (sqrt(1 - z^2) - 1))` (default: the smaller support for an error).
    #[default]
    ExpSemicircle,
    /// Truncated Gaussian `exp(-beta z^2)` (Lindbo and Tornberg 2010), with deconvolution.
    Gaussian,
}

impl std::fmt::Display for WindowKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            WindowKind::ExpSemicircle => write!(f, "es"),
            WindowKind::Gaussian => write!(f, "gaussian"),
        }
    }
}

/// A spreading window of a shape, support `P` grid points and shape parameter `beta` (module docs).
#[derive(Clone, Debug, PartialEq)]
pub struct Window {
    /// The shape.
    pub kind: WindowKind,
    /// Support in grid points per dimension.
    pub support: usize,
    /// Shape parameter `beta` (dimensionless).
    pub beta: f64,
    nodes: Vec<(f64, f64)>,
}

/// The name of the window type before the Gaussian option: [`EsWindow::new`] makes an ES window.
pub type EsWindow = Window;

impl Window {
    /// An ES window of support `support` and shape `beta`. The transform's quadrature has `6 P + 48`
    /// Gauss-Legendre nodes, exact for polynomials of degree `12 P + 95`, which resolves
    /// `cos(theta P z/2)` to round-off up to `theta = 5 pi` (the second aliases the error model reads).
    pub fn new(support: usize, beta: f64) -> Self {
        Window::with_kind(WindowKind::ExpSemicircle, support, beta)
    }

    /// A window of the given shape, support and `beta`.
    pub fn with_kind(kind: WindowKind, support: usize, beta: f64) -> Self {
        let nodes = gauss_legendre(6 * support + 48);
        Window {
            kind,
            support,
            beta,
            nodes,
        }
    }

    /// `psi(z)` for `|z| <= 1`, else 0.
    #[inline]
    pub fn psi(&self, z: f64) -> f64 {
        let s = 1.0 - z * z;
        let e = match self.kind {
            WindowKind::ExpSemicircle => self.beta * (s.max(0.0).sqrt() - 1.0),
            WindowKind::Gaussian => -self.beta * z * z,
        };
        if s < 0.0 { 0.0 } else { exp_nonpositive(e) }
    }

    /// The `P` weights `out[j] = psi((i0 + j - t)/(P/2))` of one dimension of a point at `t` grid
    /// spacings whose first support point is `i0` (an integer, given as `f64`): bit for bit
    /// [`Self::psi`] at each `j`, written branch-free so that the loop over `j` vectorises.
    #[inline(always)]
    pub(crate) fn weights_row<const P: usize>(&self, i0: f64, t: f64, out: &mut [f64; P]) {
        let half = 0.5 * P as f64;
        let beta = self.beta;
        match self.kind {
            WindowKind::ExpSemicircle => {
                for (j, o) in out.iter_mut().enumerate() {
                    let z = ((i0 + j as f64) - t) / half;
                    let s = 1.0 - z * z;
                    let v = exp_nonpositive(beta * (s.max(0.0).sqrt() - 1.0));
                    *o = if s < 0.0 { 0.0 } else { v };
                }
            }
            WindowKind::Gaussian => {
                for (j, o) in out.iter_mut().enumerate() {
                    let z = ((i0 + j as f64) - t) / half;
                    let s = 1.0 - z * z;
                    let v = exp_nonpositive(-beta * z * z);
                    *o = if s < 0.0 { 0.0 } else { v };
                }
            }
        }
    }

    /// The transform of the window in grid units, `F(theta) = int phi(s) e^{-i theta s} ds` with
    /// `phi(s) = psi(s/(P/2))` and `theta = k h` (radians per grid spacing).
    pub fn transform(&self, theta: f64) -> f64 {
        self.transforms(&[theta])[0]
    }

    /// [`Self::transform`] at several `theta`, evaluating the window at the quadrature nodes once.
    pub fn transforms(&self, thetas: &[f64]) -> Vec<f64> {
        let half = 0.5 * self.support as f64;
        let wp: Vec<(f64, f64)> = self
            .nodes
            .iter()
            .map(|&(z, w)| (z, w * self.psi(z)))
            .collect();
        thetas
            .iter()
            .map(|&theta| {
                let mut acc = 0.0;
                for &(z, w) in &wp {
                    acc += w * (theta * half * z).cos();
                }
                half * acc
            })
            .collect()
    }
}

/// `1/k!` for `k = 0..=13`.
const INV_FACTORIAL: [f64; 14] = [
    1.0,
    1.0,
    1.0 / 2.0,
    1.0 / 6.0,
    1.0 / 24.0,
    1.0 / 120.0,
    1.0 / 720.0,
    1.0 / 5040.0,
    1.0 / 40320.0,
    1.0 / 362880.0,
    1.0 / 3628800.0,
    1.0 / 39916800.0,
    1.0 / 479001600.0,
    1.0 / 6227020800.0,
];

/// `e^x` for `x <= 0` (0 below `-708`, where `e^x` is below the smallest normal number), to about
/// 2 ulp, branch-free so that loops over it vectorise: `x = n ln 2 + r` with `n` rounded to nearest by
/// the `1.5 * 2^52` shift and Cody and Waite's two-part `ln 2` (so `|r| <= ln 2/2` is exact to
/// rounding), `e^r` by its Taylor polynomial of degree 13 (remainder `(ln 2/2)^14/14! < 5e-18`) in
/// Horner form, and `2^n` built in the exponent bits. Plain multiplies and adds (no `mul_add`), so
/// scalar and vector builds agree bit for bit. Used by the window weights, the spreading hot loop.
#[inline(always)]
pub(crate) fn exp_nonpositive(x: f64) -> f64 {
    const SHIFT: f64 = 6755399441055744.0; // 1.5 * 2^52
    // fdlibm's ln2_hi (32 trailing zero bits, so n ln2_hi is exact) and ln2_lo = ln 2 - ln2_hi
    const LN2_HI: f64 = f64::from_bits(0x3fe6_2e42_fee0_0000);
    const LN2_LO: f64 = f64::from_bits(0x3dea_39ef_3579_3c76);
    let xc = x.max(-708.0);
    let t = xc * std::f64::consts::LOG2_E + SHIFT;
    let n = t - SHIFT;
    let r = (xc - n * LN2_HI) - n * LN2_LO;
    let mut p = INV_FACTORIAL[13];
    for k in (0..13).rev() {
        p = p * r + INV_FACTORIAL[k];
    }
    // the low mantissa bits of `t` hold `n` (two's complement relative to the shift)
    let bits = (t.to_bits().wrapping_sub(SHIFT.to_bits()).wrapping_add(1023)) << 52;
    let v = p * f64::from_bits(bits);
    if x < -708.0 { 0.0 } else { v }
}

/// Gauss-Legendre nodes and weights on `[-1, 1]` (Newton iteration on `P_n`).
pub(crate) fn gauss_legendre(n: usize) -> Vec<(f64, f64)> {
    let mut out = Vec::with_capacity(n);
    for i in 0..n {
        let mut x = (std::f64::consts::PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
        let mut dp = 1.0;
        for _ in 0..100 {
            let (mut p0, mut p1) = (1.0, x);
            for k in 2..=n {
                let p2 = ((2 * k - 1) as f64 * x * p1 - (k - 1) as f64 * p0) / k as f64;
                p0 = p1;
                p1 = p2;
            }
            dp = n as f64 * (x * p1 - p0) / (x * x - 1.0);
            let dx = p1 / dp;
            x -= dx;
            if dx.abs() < 1e-16 {
                break;
            }
        }
        out.push((x, 2.0 / ((1.0 - x * x) * dp * dp)));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gauss_legendre_integrates_polynomials() {
        let q = gauss_legendre(20);
        let s: f64 = q.iter().map(|(x, w)| w * x.powi(38)).sum();
        assert!((s - 2.0 / 39.0).abs() < 1e-15);
    }

    #[test]
    fn exp_nonpositive_matches_libm() {
        // 2 ulp is the bound of the docs: Horner rounding of the degree-13 polynomial on |r| <= 0.35
        // (about 1 ulp) plus the rounding of r and of the final product.
        let mut worst = 0.0f64;
        for i in 0..=200_000 {
            let x = -708.0 * (i as f64 / 200_000.0).powi(2);
            let e = x.exp();
            worst = worst.max((exp_nonpositive(x) - e).abs() / e);
        }
        assert!(
            worst <= 2.0 * f64::EPSILON,
            "worst relative error {worst:e}"
        );
        assert_eq!(exp_nonpositive(0.0), 1.0);
        assert_eq!(exp_nonpositive(-709.0), 0.0);
        assert_eq!(exp_nonpositive(f64::NEG_INFINITY), 0.0);
    }

    #[test]
    fn weights_row_is_psi() {
        for kind in [WindowKind::ExpSemicircle, WindowKind::Gaussian] {
            let w = Window::with_kind(kind, 8, 18.0);
            for t in [3.0, 3.25, 3.999_999, 17.5] {
                let i0 = (t - 4.0f64).ceil();
                let mut row = [0.0; 8];
                w.weights_row::<8>(i0, t, &mut row);
                for (j, &v) in row.iter().enumerate() {
                    assert_eq!(v.to_bits(), w.psi(((i0 + j as f64) - t) / 4.0).to_bits());
                }
            }
        }
    }

    #[test]
    fn transform_matches_fine_trapezoid() {
        // A trapezoid rule with 2e5 points on the compact support is accurate to ~1e-10 here.
        let w = EsWindow::new(8, 18.0);
        for theta in [0.0, 1.0, 3.0, 5.5] {
            let n = 200_000;
            let h = 8.0 / n as f64;
            let s: f64 = (0..=n)
                .map(|i| {
                    let s = -4.0 + i as f64 * h;
                    let c = if i == 0 || i == n { 0.5 } else { 1.0 };
                    c * w.psi(s / 4.0) * (theta * s).cos()
                })
                .sum::<f64>()
                * h;
            assert!((s - w.transform(theta)).abs() < 1e-9 * w.transform(0.0));
        }
    }
}
