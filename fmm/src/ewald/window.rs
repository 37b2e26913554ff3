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
        if s < 0.0 {
            return 0.0;
        }
        match self.kind {
            WindowKind::ExpSemicircle => (self.beta * (s.sqrt() - 1.0)).exp(),
            WindowKind::Gaussian => (-self.beta * z * z).exp(),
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
