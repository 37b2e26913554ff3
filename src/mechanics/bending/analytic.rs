//! Analytic curvatures and Helfrich force densities of axisymmetric closed surfaces: spheres, spheroids and
//! the Evans-Fung discocyte (reference/formulas.md section 3; Evans and Fung 1972, Microvasc. Res. 4, 335).
//! They are the independent truth for the bending tests and the bending study.
//!
//! A surface of revolution about `z` is given by its meridian `(rho(theta), z(theta))`, `theta` in
//! `[0, pi]` from the upper pole to the lower one. With primes for `d/dtheta` and `s' = sqrt(rho'^2 + z'^2)`,
//! the principal curvatures (positive on a sphere) are
//!
//! `kappa_m = (z' rho'' - rho' z'') / s'^3` (meridional) and `kappa_p = -z' / (rho s')` (parallel),
//!
//! which for the graph `z(rho)` reduce to formulas.md's `kappa_m = -z''/w^3`, `kappa_p = -z'/(rho w)`. Then
//! `H = (kappa_m + kappa_p)/2`, `K = kappa_m kappa_p`, the outward normal is `(-z' e_rho + rho' e_z)/s'` and
//! `Lap_S phi = (1/(rho s')) d/dtheta (rho phi' / s')` (formulas.md's `(1/(rho w)) d/drho (rho phi_rho / w)`
//! in the parameter `theta`). All derivatives up to the fourth are exact: the meridians are trigonometric
//! polynomials, and the quotients and roots are expanded by truncated Taylor arithmetic ([`Jet`]).
//!
//! The parametrisations: a spheroid of equatorial radius `a` and polar half-axis `c` is
//! `(a sin theta, c cos theta)`; the Evans-Fung discocyte
//! `z(rho) = (R/2) sqrt(1 - rho^2/R^2)(c0 + c1 rho^2/R^2 + c2 rho^4/R^4)` becomes, with `rho = R sin theta`,
//! `z = (R/2) cos theta (c0 + c1 sin^2 theta + c2 sin^4 theta)`, a combination of `cos theta`,
//! `cos 3 theta` and `cos 5 theta`. Mapping the unit sphere's polar angle to `theta` (and keeping the
//! azimuth) maps an icosphere onto the exact surface.

use std::f64::consts::PI;

use crate::mechanics::{MechanicsError, Result};
use crate::mesh::TriMesh;

/// Evans-Fung coefficient `c0` (formulas.md section 3).
pub const EVANS_FUNG_C0: f64 = 0.207161;
/// Evans-Fung coefficient `c1`.
pub const EVANS_FUNG_C1: f64 = 2.002558;
/// Evans-Fung coefficient `c2`.
pub const EVANS_FUNG_C2: f64 = -1.122762;

/// Number of Taylor coefficients of a [`Jet`] (derivatives up to the fourth).
const NJ: usize = 5;

/// A truncated Taylor series `sum_k c[k] e^k` of a function of `theta` about a point (`c[k] = f^(k)/k!`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Jet(pub [f64; NJ]);

impl Jet {
    /// `amp sin(m (theta0 + e))`.
    fn sin_m(amp: f64, m: f64, theta0: f64) -> Self {
        let mut a = [0.0; NJ];
        let mut fact = 1.0;
        for (k, ak) in a.iter_mut().enumerate() {
            if k > 0 {
                fact *= k as f64;
            }
            *ak = amp * m.powi(k as i32) * (m * theta0 + k as f64 * PI / 2.0).sin() / fact;
        }
        Jet(a)
    }

    /// `amp cos(m (theta0 + e))`.
    fn cos_m(amp: f64, m: f64, theta0: f64) -> Self {
        let mut a = [0.0; NJ];
        let mut fact = 1.0;
        for (k, ak) in a.iter_mut().enumerate() {
            if k > 0 {
                fact *= k as f64;
            }
            *ak = amp * m.powi(k as i32) * (m * theta0 + k as f64 * PI / 2.0).cos() / fact;
        }
        Jet(a)
    }

    fn add(self, o: Self) -> Self {
        let mut a = self.0;
        for (x, y) in a.iter_mut().zip(o.0) {
            *x += y;
        }
        Jet(a)
    }

    fn scale(self, s: f64) -> Self {
        Jet(self.0.map(|c| c * s))
    }

    fn mul(self, o: Self) -> Self {
        let mut a = [0.0; NJ];
        for (k, ak) in a.iter_mut().enumerate() {
            *ak = (0..=k).map(|i| self.0[i] * o.0[k - i]).sum();
        }
        Jet(a)
    }

    fn div(self, o: Self) -> Self {
        let mut q = [0.0; NJ];
        for k in 0..NJ {
            let mut s = self.0[k];
            for i in 1..=k {
                s -= o.0[i] * q[k - i];
            }
            q[k] = s / o.0[0];
        }
        Jet(q)
    }

    fn sqrt(self) -> Self {
        let mut r = [0.0; NJ];
        r[0] = self.0[0].sqrt();
        for k in 1..NJ {
            let mut s = self.0[k];
            for i in 1..k {
                s -= r[i] * r[k - i];
            }
            r[k] = s / (2.0 * r[0]);
        }
        Jet(r)
    }

    /// The derivative series (its last coefficient is lost and set to zero).
    fn deriv(self) -> Self {
        let mut a = [0.0; NJ];
        for (k, ak) in a.iter_mut().take(NJ - 1).enumerate() {
            *ak = (k + 1) as f64 * self.0[k + 1];
        }
        Jet(a)
    }
}

/// An axisymmetric closed surface about the `z` axis, centred at the origin.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum AxisymmetricShape {
    /// Spheroid `(rho/a)^2 + (z/c)^2 = 1`; a sphere when `a = c`.
    Spheroid {
        /// Equatorial radius `a` (length).
        equatorial: f64,
        /// Polar half-axis `c` (length).
        polar: f64,
    },
    /// The Evans-Fung discocyte of radius `R` (length).
    EvansFung {
        /// Large radius `R` (length).
        radius: f64,
    },
}

/// The exact local geometry and Helfrich quantities at a point of an [`AxisymmetricShape`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ExactFields {
    /// Unit outward normal.
    pub normal: [f64; 3],
    /// Mean curvature `H` (1/length, `1/R` on a sphere).
    pub mean_curvature: f64,
    /// Gaussian curvature `K` (1/length^2).
    pub gaussian_curvature: f64,
    /// `Lap_S H` (1/length^3).
    pub laplacian_mean_curvature: f64,
}

impl ExactFields {
    /// The exact normal force density on the fluid `2 kappa_B [Lap_S H + 2 (H - H0)(H^2 - K + H H0)]`
    /// (energy/length^3) for the Helfrich parameters `params`.
    pub fn normal_force_density(&self, params: &super::HelfrichParams) -> f64 {
        params.normal_force_density(
            self.mean_curvature,
            self.gaussian_curvature,
            self.laplacian_mean_curvature,
        )
    }
}

fn positive(name: &'static str, v: f64) -> Result<f64> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(MechanicsError::InvalidParameter {
            name,
            value: v,
            allowed: "must be finite and > 0",
        })
    }
}

impl AxisymmetricShape {
    /// A sphere of radius `radius` (> 0).
    pub fn sphere(radius: f64) -> Result<Self> {
        let r = positive("radius", radius)?;
        Ok(Self::Spheroid {
            equatorial: r,
            polar: r,
        })
    }

    /// A spheroid with equatorial radius `equatorial` and polar half-axis `polar` (both > 0).
    pub fn spheroid(equatorial: f64, polar: f64) -> Result<Self> {
        Ok(Self::Spheroid {
            equatorial: positive("equatorial", equatorial)?,
            polar: positive("polar", polar)?,
        })
    }

    /// The Evans-Fung discocyte of radius `radius` (> 0).
    pub fn evans_fung(radius: f64) -> Result<Self> {
        Ok(Self::EvansFung {
            radius: positive("radius", radius)?,
        })
    }

    /// The meridian `(rho, z)` as jets about `theta0`.
    fn meridian(&self, theta0: f64) -> (Jet, Jet) {
        match *self {
            Self::Spheroid { equatorial, polar } => (
                Jet::sin_m(equatorial, 1.0, theta0),
                Jet::cos_m(polar, 1.0, theta0),
            ),
            Self::EvansFung { radius } => {
                let (c0, c1, c2) = (EVANS_FUNG_C0, EVANS_FUNG_C1, EVANS_FUNG_C2);
                let alpha = c0 + c1 / 2.0 + 3.0 * c2 / 8.0;
                let beta = -(c1 + c2) / 2.0;
                let gamma = c2 / 8.0;
                let half = radius / 2.0;
                let z = Jet::cos_m(half * (alpha + beta / 2.0), 1.0, theta0)
                    .add(Jet::cos_m(half * (beta + gamma) / 2.0, 3.0, theta0))
                    .add(Jet::cos_m(half * gamma / 2.0, 5.0, theta0));
                (Jet::sin_m(radius, 1.0, theta0), z)
            }
        }
    }

    /// The point at meridian parameter `theta` and azimuth `phi`.
    pub fn point(&self, theta: f64, phi: f64) -> [f64; 3] {
        let (rho, z) = self.meridian(theta);
        [rho.0[0] * phi.cos(), rho.0[0] * phi.sin(), z.0[0]]
    }

    /// The image on this surface of a point `p` of the unit sphere: its polar angle becomes the meridian
    /// parameter, its azimuth is kept. (For a spheroid this is `(a p_x, a p_y, c p_z)`.)
    pub fn map_unit_sphere(&self, p: [f64; 3]) -> [f64; 3] {
        let r = (p[0] * p[0] + p[1] * p[1]).sqrt();
        let theta = r.atan2(p[2]);
        let phi = p[1].atan2(p[0]);
        self.point(theta, phi)
    }

    /// A mesh of this surface from a mesh of the unit sphere (same connectivity, vertices mapped by
    /// [`AxisymmetricShape::map_unit_sphere`]).
    pub fn map_mesh(&self, unit: &TriMesh) -> TriMesh {
        TriMesh::new(
            unit.vertices
                .iter()
                .map(|&p| self.map_unit_sphere(p))
                .collect(),
            unit.faces.clone(),
        )
    }

    /// The meridian parameter `theta` of a point `x` on the surface.
    pub fn theta_of(&self, x: [f64; 3]) -> f64 {
        let rho = (x[0] * x[0] + x[1] * x[1]).sqrt();
        match *self {
            Self::Spheroid { equatorial, polar } => (rho / equatorial).atan2(x[2] / polar),
            Self::EvansFung { radius } => {
                let s = (rho / radius).min(1.0);
                let s2 = s * s;
                let p = EVANS_FUNG_C0 + EVANS_FUNG_C1 * s2 + EVANS_FUNG_C2 * s2 * s2;
                s.atan2(x[2] / (0.5 * radius * p))
            }
        }
    }

    /// The closest point of the surface to a point `x` near it: Newton's method on the meridian parameter
    /// for `(rho(theta) - rho_x) rho'(theta) + (z(theta) - z_x) z'(theta) = 0`, from [`Self::theta_of`].
    pub fn project(&self, x: [f64; 3]) -> [f64; 3] {
        let rho_x = (x[0] * x[0] + x[1] * x[1]).sqrt();
        let phi = x[1].atan2(x[0]);
        let mut t = self.theta_of(x);
        for _ in 0..30 {
            let (rho, z) = self.meridian(t);
            let (r1, z1) = (rho.deriv(), z.deriv());
            let (r2, z2) = (r1.deriv(), z1.deriv());
            let g = (rho.0[0] - rho_x) * r1.0[0] + (z.0[0] - x[2]) * z1.0[0];
            let dg = r1.0[0] * r1.0[0]
                + z1.0[0] * z1.0[0]
                + (rho.0[0] - rho_x) * r2.0[0]
                + (z.0[0] - x[2]) * z2.0[0];
            let step = g / dg;
            t = (t - step).clamp(0.0, PI);
            if step.abs() < 1e-15 {
                break;
            }
        }
        self.point(t, phi)
    }

    /// Distance-like residual of `x` from the surface: `|point(theta_of(x), phi) - x|` (length).
    pub fn residual(&self, x: [f64; 3]) -> f64 {
        let q = self.point(self.theta_of(x), x[1].atan2(x[0]));
        ((q[0] - x[0]).powi(2) + (q[1] - x[1]).powi(2) + (q[2] - x[2]).powi(2)).sqrt()
    }

    /// `(normal in the (rho, z) plane, H, K, Lap_S H)` at meridian parameter `theta` strictly inside
    /// `(0, pi)`.
    fn meridian_fields(&self, theta: f64) -> ([f64; 2], f64, f64, f64) {
        let (rho, z) = self.meridian(theta);
        let (r1, z1) = (rho.deriv(), z.deriv());
        let (r2, z2) = (r1.deriv(), z1.deriv());
        let sp = r1.mul(r1).add(z1.mul(z1)).sqrt();
        let sp3 = sp.mul(sp).mul(sp);
        let km = z1.mul(r2).add(r1.mul(z2).scale(-1.0)).div(sp3);
        let kp = z1.scale(-1.0).div(rho.mul(sp));
        let h = km.add(kp).scale(0.5);
        let k = km.mul(kp);
        let g = rho.mul(h.deriv()).div(sp);
        let lap_h = g.deriv().0[0] / (rho.0[0] * sp.0[0]);
        (
            [-z1.0[0] / sp.0[0], r1.0[0] / sp.0[0]],
            h.0[0],
            k.0[0],
            lap_h,
        )
    }

    /// The exact normal, `H`, `K` and `Lap_S H` at the surface point `x`.
    ///
    /// Near a pole `rho = 0` makes the formulas 0/0, and the Taylor division by `rho` loses about
    /// `eps / theta^3` to round-off. Within `POLE_ZONE = 0.02` of a pole, `H`, `K` and `Lap_S H` (even
    /// functions of the distance `d` to the pole) are therefore interpolated as cubic polynomials in `d^2`
    /// through their values at `d = 1, 2, 3, 4` times `POLE_ZONE`: interpolation error
    /// `~ POLE_ZONE^8 * 4!^2 ~ 1e-11`, round-off `~ eps / POLE_ZONE^3 ~ 1e-11`, both in units of the shape's
    /// curvature scale; outside the zone the round-off is below `1e-11` too.
    pub fn exact(&self, x: [f64; 3]) -> ExactFields {
        const POLE_ZONE: f64 = 0.02;
        let theta = self.theta_of(x);
        let phi = x[1].atan2(x[0]);
        let (rho, z) = self.meridian(theta);
        let (r1, z1) = (rho.deriv().0[0], z.deriv().0[0]);
        let sp = (r1 * r1 + z1 * z1).sqrt();
        let nm = [-z1 / sp, r1 / sp];
        let (d, pole, dir) = if theta < POLE_ZONE {
            (theta, 0.0, 1.0)
        } else if theta > PI - POLE_ZONE {
            (PI - theta, PI, -1.0)
        } else {
            (f64::NAN, 0.0, 0.0)
        };
        let (h, k, lh) = if d.is_nan() {
            let (_, h, k, lh) = self.meridian_fields(theta);
            (h, k, lh)
        } else {
            // Lagrange interpolation in u = d^2 through u_m = (m POLE_ZONE)^2, m = 1..4.
            let u = d * d;
            let nodes: Vec<(f64, (f64, f64, f64))> = (1..=4)
                .map(|m| {
                    let dm = m as f64 * POLE_ZONE;
                    let (_, h, k, lh) = self.meridian_fields(pole + dir * dm);
                    (dm * dm, (h, k, lh))
                })
                .collect();
            let mut acc = (0.0, 0.0, 0.0);
            for (a, (ua, va)) in nodes.iter().enumerate() {
                let mut w = 1.0;
                for (b, (ub, _)) in nodes.iter().enumerate() {
                    if a != b {
                        w *= (u - ub) / (ua - ub);
                    }
                }
                acc.0 += w * va.0;
                acc.1 += w * va.1;
                acc.2 += w * va.2;
            }
            acc
        };
        ExactFields {
            normal: [nm[0] * phi.cos(), nm[0] * phi.sin(), nm[1]],
            mean_curvature: h,
            gaussian_curvature: k,
            laplacian_mean_curvature: lh,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::AxisymmetricShape;

    /// A sphere: H = 1/R, K = 1/R^2, Lap_S H = 0, n = x/R.
    #[test]
    fn sphere_fields_are_exact() {
        let s = AxisymmetricShape::sphere(2.0).unwrap();
        for &(t, p) in &[
            (0.3, 0.1),
            (1.5, 2.0),
            (3.0, -1.0),
            (1e-4, 0.0),
            (std::f64::consts::PI - 1e-5, 0.0),
        ] {
            let x = s.point(t, p);
            let e = s.exact(x);
            assert!((e.mean_curvature - 0.5).abs() < 1e-12);
            assert!((e.gaussian_curvature - 0.25).abs() < 1e-12);
            assert!(
                e.laplacian_mean_curvature.abs() < 1e-10,
                "{}",
                e.laplacian_mean_curvature
            );
            for (n, xc) in e.normal.iter().zip(x) {
                assert!((n - xc / 2.0).abs() < 1e-12);
            }
        }
    }

    /// Spheroid against the closed forms of an ellipse of revolution: at the equator `kappa_m = a/c^2`,
    /// `kappa_p = 1/a`; at the pole `kappa_m = kappa_p = c/a^2`.
    #[test]
    fn spheroid_curvatures_at_equator_and_pole() {
        let (a, c) = (1.0, 0.5);
        let s = AxisymmetricShape::spheroid(a, c).unwrap();
        let e = s.exact(s.point(std::f64::consts::FRAC_PI_2, 0.3));
        assert!((e.mean_curvature - 0.5 * (a / (c * c) + 1.0 / a)).abs() < 1e-12);
        assert!((e.gaussian_curvature - a / (c * c) / a).abs() < 1e-12);
        let p = s.exact([0.0, 0.0, c]);
        assert!((p.mean_curvature - c / (a * a)).abs() < 1e-9);
        assert!((p.gaussian_curvature - (c / (a * a)).powi(2)).abs() < 1e-9);
    }

    /// Lap_S H of a spheroid against a second-order finite-difference evaluation of the formula
    /// `(1/(rho s')) d/dtheta(rho H'/s')` using only the closed-form H(theta) (step 1e-3: error ~1e-6).
    #[test]
    fn spheroid_laplacian_matches_finite_differences() {
        let (a, c) = (1.0, 2.0);
        let s = AxisymmetricShape::spheroid(a, c).unwrap();
        let hcl = |t: f64| {
            let (st, ct) = (t.sin(), t.cos());
            let sp = (a * a * ct * ct + c * c * st * st).sqrt();
            let km = a * c / sp.powi(3);
            let kp = c / (a * sp);
            0.5 * (km + kp)
        };
        let g = |t: f64| {
            let d = 1e-4;
            let sp = (a * a * t.cos().powi(2) + c * c * t.sin().powi(2)).sqrt();
            a * t.sin() * (hcl(t + d) - hcl(t - d)) / (2.0 * d) / sp
        };
        let t = 0.8_f64;
        let d = 1e-3;
        let sp = (a * a * t.cos().powi(2) + c * c * t.sin().powi(2)).sqrt();
        let fd = (g(t + d) - g(t - d)) / (2.0 * d) / (a * t.sin() * sp);
        let e = s.exact(s.point(t, 0.0));
        assert!((e.mean_curvature - hcl(t)).abs() < 1e-12);
        assert!(
            (e.laplacian_mean_curvature - fd).abs() < 1e-5 * fd.abs().max(1.0),
            "{} vs {fd}",
            e.laplacian_mean_curvature
        );
    }

    /// The discocyte meridian reproduces z(rho) of formulas.md and theta_of inverts point.
    #[test]
    fn evans_fung_meridian_matches_closed_form() {
        let r = 3.91;
        let s = AxisymmetricShape::evans_fung(r).unwrap();
        for &t in &[0.2, 0.9, 1.4, 1.6, 2.5] {
            let x = s.point(t, 0.7);
            let rho = (x[0] * x[0] + x[1] * x[1]).sqrt();
            let q = rho / r;
            let z = 0.5
                * r
                * (1.0 - q * q).sqrt()
                * (0.207161 + 2.002558 * q * q - 1.122762 * q.powi(4));
            assert!((x[2].abs() - z).abs() < 1e-12, "{} vs {z}", x[2]);
            assert!((s.theta_of(x) - t).abs() < 1e-9);
        }
    }
}
