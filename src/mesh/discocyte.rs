//! The Evans-Fung biconcave discocyte (Evans and Fung 1972), the resting shape of a red blood cell:
//!
//! `z(rho) = +-(R/2) sqrt(1 - rho^2/R^2) (c0 + c1 rho^2/R^2 + c2 rho^4/R^4)`,
//! `c0 = 0.207161`, `c1 = 2.002558`, `c2 = -1.122762` (../shared/reference/formulas.md), symmetry axis z.
//!
//! With `rho = R sin t` the profile is the smooth curve `(rho, z) = (R sin t, (R/2) cos t P(sin^2 t))`,
//! `P(s) = c0 + c1 s + c2 s^2`, `t` in `[0, pi/2]` from the pole to the rim: the square-root singularity at the
//! rim disappears. The mesh maps the icosphere's polar angle `u` to the profile parameter `t(u)`; see
//! [`super::generators::discocyte()`] for the choice of `t(u)`.

use std::f64::consts::FRAC_PI_2;

/// Evans-Fung coefficient c0 (formulas.md).
pub const C0: f64 = 0.207161;
/// Evans-Fung coefficient c1 (formulas.md).
pub const C1: f64 = 2.002558;
/// Evans-Fung coefficient c2 (formulas.md).
pub const C2: f64 = -1.122762;

/// The profile point `(rho, z)` (upper half, `z >= 0`) at parameter `t` in `[0, pi/2]` for radius `r`:
/// `(R sin t, (R/2) cos t P(sin^2 t))`.
pub fn profile(t: f64, r: f64) -> (f64, f64) {
    let (s, c) = t.sin_cos();
    let s2 = s * s;
    (r * s, 0.5 * r * c * (C0 + C1 * s2 + C2 * s2 * s2))
}

/// The derivative `(d rho/dt, dz/dt)` of [`profile`].
pub fn profile_derivative(t: f64, r: f64) -> (f64, f64) {
    let (s, c) = t.sin_cos();
    let s2 = s * s;
    let p = C0 + C1 * s2 + C2 * s2 * s2;
    let dp = (C1 + 2.0 * C2 * s2) * 2.0 * s * c; // dP/dt
    (r * c, 0.5 * r * (-s * p + c * dp))
}

/// Meridional stretch relative to the azimuthal one in units of the radius: `|d(rho, z)/dt| / R`.
fn meridional_speed(t: f64) -> f64 {
    let (dr, dz) = profile_derivative(t, 1.0);
    (dr * dr + dz * dz).sqrt()
}

/// A monotone map from the sphere's polar angle `u` in `[0, pi/2]` to the profile parameter `t`, blending the
/// identity (weight `1 - beta`) with the conformal map (weight `beta`).
///
/// The conformal map makes the meridional and azimuthal stretches equal, `speed(t) t'(u)/sin t = 1/sin u`,
/// i.e. `Phi(t) = ln tan(u/2)` with `Phi(t) = int_{pi/2}^t speed(s)/sin s ds`: triangles keep their icosphere
/// angles, but the rim (where the profile turns sharply) gets fewer vertices. The identity keeps more vertices
/// on the rim but squashes triangles there by `speed(pi/2) = P(1)/2 ~ 0.54`.
pub(crate) struct PolarMap {
    /// `F(t) = Phi(t) - ln tan(t/2) = int_{pi/2}^t (speed(s) - 1)/sin s ds` tabulated on a uniform grid.
    table: Vec<f64>,
    dt: f64,
    beta: f64,
}

impl PolarMap {
    pub(crate) fn new(beta: f64) -> Self {
        let n = 4096;
        let dt = FRAC_PI_2 / n as f64;
        let g = |s: f64| {
            if s < 1e-6 {
                // speed = 1 + O(s^2): the integrand tends to 0.
                0.0
            } else {
                (meridional_speed(s) - 1.0) / s.sin()
            }
        };
        // Cumulative Simpson from pi/2 downwards on each cell [t_k, t_{k+1}] (with its midpoint).
        let mut table = vec![0.0; n + 1];
        for k in (0..n).rev() {
            let a = k as f64 * dt;
            let b = a + dt;
            let cell = dt / 6.0 * (g(a) + 4.0 * g(0.5 * (a + b)) + g(b));
            table[k] = table[k + 1] - cell;
        }
        Self { table, dt, beta }
    }

    fn f(&self, t: f64) -> f64 {
        let x = (t / self.dt).clamp(0.0, (self.table.len() - 1) as f64);
        let k = (x.floor() as usize).min(self.table.len() - 2);
        let w = x - k as f64;
        (1.0 - w) * self.table[k] + w * self.table[k + 1]
    }

    /// The conformal `t(u)`, by bisection on the monotone `Phi`.
    fn conformal(&self, u: f64) -> f64 {
        if u <= 0.0 {
            return 0.0;
        }
        if u >= FRAC_PI_2 {
            return FRAC_PI_2;
        }
        let target = (0.5 * u).tan().ln();
        let phi = |t: f64| (0.5 * t).tan().ln() + self.f(t);
        let (mut lo, mut hi) = (0.0_f64, FRAC_PI_2);
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if mid <= 0.0 || phi(mid) < target {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        0.5 * (lo + hi)
    }

    pub(crate) fn map(&self, u: f64) -> f64 {
        if self.beta == 0.0 {
            u
        } else {
            (1.0 - self.beta) * u + self.beta * self.conformal(u)
        }
    }
}
