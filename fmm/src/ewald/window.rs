//! The exponential-of-semicircle (ES) window `psi(z) = exp(beta (sqrt(1 - z^2) - 1))`, `|z| <= 1`
//! (Barnett, Magland and af Klinteberg 2019), used to spread point sources onto the grid and to gather
//! from it with a support of `P` grid points per dimension. Its Fourier transform, needed for the
//! deconvolution, is computed by Gauss-Legendre quadrature (the window has no closed-form transform).

/// An ES window with support `P` grid points and shape `beta`.
#[derive(Clone, Debug, PartialEq)]
pub struct EsWindow {
    /// Support in grid points per dimension.
    pub support: usize,
    /// Shape parameter `beta` (dimensionless).
    pub beta: f64,
    nodes: Vec<(f64, f64)>,
}

impl EsWindow {
    /// A window of support `support` and shape `beta`; quadrature with `4 P + 40` Gauss-Legendre nodes
    /// resolves the transform at wavenumbers up to `2 pi` per grid spacing to round-off.
    pub fn new(support: usize, beta: f64) -> Self {
        let nodes = gauss_legendre(4 * support + 40);
        EsWindow {
            support,
            beta,
            nodes,
        }
    }

    /// `psi(z)` for `|z| <= 1`, else 0.
    #[inline]
    pub fn psi(&self, z: f64) -> f64 {
        let s = 1.0 - z * z;
        if s <= 0.0 {
            0.0
        } else {
            (self.beta * (s.sqrt() - 1.0)).exp()
        }
    }

    /// The transform of the window in grid units, `F(theta) = int phi(s) e^{-i theta s} ds` with
    /// `phi(s) = psi(s/(P/2))` and `theta = k h` (radians per grid spacing).
    pub fn transform(&self, theta: f64) -> f64 {
        let half = 0.5 * self.support as f64;
        let mut acc = 0.0;
        for &(z, w) in &self.nodes {
            acc += w * self.psi(z) * (theta * half * z).cos();
        }
        half * acc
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
