//! The Evans-Fung biconcave discocyte (Evans and Fung 1972), the resting shape of a red blood cell:
//!
//! `z(rho) = +-(R/2) sqrt(1 - rho^2/R^2) (c0 + c1 rho^2/R^2 + c2 rho^4/R^4)`,
//! `c0 = 0.207161`, `c1 = 2.002558`, `c2 = -1.122762` (../shared/reference/formulas.md), symmetry axis z.
//!
//! With `rho = R sin t` the profile is the smooth curve `(rho, z) = (R sin t, (R/2) cos t P(sin^2 t))`,
//! `P(s) = c0 + c1 s + c2 s^2`, `t` in `[0, pi/2]` from the pole to the rim: the square-root singularity at the
//! rim disappears.
//!
//! # The default mesh ([`evans_fung_mesh`], behind [`super::discocyte()`])
//!
//! Method C of the bending module (the cotangent strong form) takes a second cotangent Laplacian of the
//! cotangent mean curvature, so it amplifies any vertex-to-vertex irregularity of the error of `H` by
//! `1/h^2`. Measured on earlier meshes (icosphere mapped by a polar map), that error had two sources:
//! - the icosphere's recursive projection of midpoints makes the vertex lattice non-smooth at every scale,
//!   so the `O(h)` error of the cotangent `H` on an anisotropically curved surface varies from vertex to
//!   vertex;
//! - at the twelve valence-5 vertices the cotangent formula is consistent only if the five neighbours form
//!   a regular pentagon in the tangent plane, i.e. if the map onto the surface is conformal there; where
//!   the map stretches the meridian and the parallel differently (`kappa_m != kappa_p` everywhere except at
//!   the poles of the discocyte) `H` keeps an `O(1)` error at those vertices.
//!
//! The mesh is built to avoid both:
//! 1. the regular icosahedron with one vertex on `+z` is subdivided on its flat faces (a uniform lattice
//!    on each face, no projection of midpoints) and only then projected centrally onto the unit sphere, a
//!    map that is smooth inside every face;
//! 2. a vertex at polar angle `u` (from the nearer pole) and azimuth `phi` goes to the exact surface point
//!    `(R sin t(u), phi, z(t(u)))`. The polar map `t(u)` solves
//!    `speed(t) t'(u) sin u / sin t = lambda(u)`, where the left side is the ratio of the meridional to the
//!    azimuthal stretch and `speed(t) = |d(rho, z)/dt| / R`: `lambda = 1` is conformal. It is `1` for
//!    `u <= U_CONFORMAL`, which holds the poles and the ten other valence-5 vertices (at
//!    `u = arctan 2 = 63.4 deg`), and dips smoothly to `1 - RIM_REFINEMENT` at the rim (`u = 90 deg`) to put
//!    more vertex rows across the rim, where the meridional curvature is largest. The free scale `t'(0)` is
//!    fixed by shooting for `t(pi/2) = pi/2`, and the map is symmetric about the rim.
//!
//! [`RIM_REFINEMENT`] and [`U_CONFORMAL`] were chosen for the area and volume accuracy of issue 2 (1e-3 at
//! level 5): the purely conformal map (`RIM_REFINEMENT = 0`) misses it (volume 1.1e-3), and a deeper dip
//! brings obtuse triangles and a larger error of method C.

use std::f64::consts::{FRAC_PI_2, PI};

use super::TriMesh;
use super::generators::icosahedral_subdivision;
use super::transform::rotation_from_axis_angle;
use super::vec3::normalize;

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
        // Cubic Hermite with the exact derivative g = F' at the nodes.
        let (a, b) = (k as f64 * self.dt, (k + 1) as f64 * self.dt);
        let (ga, gb) = (Self::g(a), Self::g(b));
        let h00 = (1.0 + 2.0 * w) * (1.0 - w) * (1.0 - w);
        let h10 = w * (1.0 - w) * (1.0 - w);
        let h01 = w * w * (3.0 - 2.0 * w);
        let h11 = w * w * (w - 1.0);
        h00 * self.table[k] + h10 * self.dt * ga + h01 * self.table[k + 1] + h11 * self.dt * gb
    }

    fn g(s: f64) -> f64 {
        if s < 1e-6 {
            0.0
        } else {
            (meridional_speed(s) - 1.0) / s.sin()
        }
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

/// Depth of the dip of the stretch ratio `lambda(u)` at the rim (see the module docs): `lambda = 0.65` at
/// the rim, i.e. meridional vertex spacing 0.65 times the azimuthal one there.
pub const RIM_REFINEMENT: f64 = 0.35;

/// Polar angle (radians, on the unit sphere, from the nearer pole) up to which the polar map of the
/// default mesh is conformal: just beyond the valence-5 vertices at `arctan 2 = 1.107`.
pub const U_CONFORMAL: f64 = 1.15;

/// Steps of the tabulated polar map [`StretchRatioMap`].
const MAP_STEPS: usize = 4000;

/// The polar map `t(u)` on `[0, pi/2]` with a prescribed ratio `lambda(u)` of meridional to azimuthal
/// stretch: `t'(u) = lambda(u) sin t / (speed(t) sin u)`, `t(0) = 0`, `t(pi/2) = pi/2` (module docs).
/// Tabulated by classical Runge-Kutta on a uniform grid and read by cubic Hermite interpolation with the
/// exact slope, so the map is smooth to round-off at the vertex scale (interpolation error `O(du^4)`,
/// `du = pi/8000`).
pub(crate) struct StretchRatioMap {
    u0: f64,
    du: f64,
    t: Vec<f64>,
    dt: Vec<f64>,
}

impl StretchRatioMap {
    /// The map with `lambda(u) = 1` for `u <= u1` and `1 - dip sin^6(pi/2 (u - u1)/(pi/2 - u1))` beyond,
    /// mirrored about `pi/2` (smooth at `u1`, where the first five derivatives of the dip vanish, and at the
    /// rim).
    pub(crate) fn new(dip: f64, u1: f64) -> Self {
        let lambda = |u: f64| {
            let u = if u > FRAC_PI_2 { PI - u } else { u };
            if u <= u1 {
                1.0
            } else {
                1.0 - dip * (FRAC_PI_2 * (u - u1) / (FRAC_PI_2 - u1)).sin().powi(6)
            }
        };
        let rhs = |u: f64, t: f64| lambda(u) * t.sin() / (meridional_speed(t) * u.sin());
        // Start just off the pole, where t = c u + O(u^3) (the map is odd in u): an error of c u0^3 ~ 1e-18.
        let u0 = 1e-6;
        let du = (FRAC_PI_2 - u0) / MAP_STEPS as f64;
        let solve = |c: f64| -> (Vec<f64>, Vec<f64>) {
            let mut ts = Vec::with_capacity(MAP_STEPS + 1);
            let mut ds = Vec::with_capacity(MAP_STEPS + 1);
            let (mut u, mut t) = (u0, c * u0);
            ts.push(t);
            ds.push(rhs(u, t));
            for _ in 0..MAP_STEPS {
                let k1 = rhs(u, t);
                let k2 = rhs(u + 0.5 * du, t + 0.5 * du * k1);
                let k3 = rhs(u + 0.5 * du, t + 0.5 * du * k2);
                let k4 = rhs(u + du, t + du * k3);
                t += du / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
                u += du;
                ts.push(t);
                ds.push(rhs(u, t));
            }
            (ts, ds)
        };
        // t(pi/2) grows monotonically with the slope c = t'(0): bisection in log c.
        let (mut lo, mut hi) = (0.05_f64, 20.0_f64);
        for _ in 0..60 {
            let mid = (lo * hi).sqrt();
            let (ts, _) = solve(mid);
            if ts[MAP_STEPS] < FRAC_PI_2 {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let (t, dt) = solve((lo * hi).sqrt());
        Self { u0, du, t, dt }
    }

    /// `t(u)` for `u` in `[0, pi/2]` (linear below the first node, where `t = t'(0) u` to round-off).
    pub(crate) fn map(&self, u: f64) -> f64 {
        if u <= self.u0 {
            return self.dt[0] * u;
        }
        let x = ((u - self.u0) / self.du).min(MAP_STEPS as f64);
        let k = (x.floor() as usize).min(MAP_STEPS - 1);
        let w = x - k as f64;
        let h00 = (1.0 + 2.0 * w) * (1.0 - w) * (1.0 - w);
        let h10 = w * (1.0 - w) * (1.0 - w);
        let h01 = w * w * (3.0 - 2.0 * w);
        let h11 = w * w * (w - 1.0);
        h00 * self.t[k]
            + h10 * self.du * self.dt[k]
            + h01 * self.t[k + 1]
            + h11 * self.du * self.dt[k + 1]
    }
}

/// The unit sphere meshed as the flat-face subdivision of the regular icosahedron (`level` times, uniform
/// lattice on each face) projected centrally onto the sphere, rotated so that the icosahedron's vertex 0
/// lies on `+z` (then vertex 3, its antipode, lies on `-z`, and the other ten at polar angles
/// `arctan 2` and `pi - arctan 2`). Same connectivity as the icosphere of `level`.
pub fn flat_icosahedral_sphere(level: u32) -> TriMesh {
    let mut m = icosahedral_subdivision(level, false);
    let top = normalize(m.vertices[0]).unwrap_or([0.0, 0.0, 1.0]);
    // Rotate `top` onto +z about the axis top x z.
    let axis = [top[1], -top[0], 0.0];
    let rot = rotation_from_axis_angle(axis, top[2].clamp(-1.0, 1.0).acos());
    for v in &mut m.vertices {
        let p = *v;
        let q = [0, 1, 2].map(|i| rot[i][0] * p[0] + rot[i][1] * p[1] + rot[i][2] * p[2]);
        // Never zero: lattice points of the icosahedron's faces are at distance >= its inradius 0.79.
        *v = normalize(q).unwrap_or(q);
    }
    m
}

/// The default Evans-Fung mesh of radius `radius` at subdivision `level` (module docs): the
/// [`flat_icosahedral_sphere`] mapped onto the exact surface by the stretch-ratio polar map (module docs) with
/// [`RIM_REFINEMENT`] and [`U_CONFORMAL`]. `10 * 4^level + 2` vertices, all on the exact surface
/// (`rho = R sin t`, `|z| = (R/2) cos t P(sin^2 t)`), outward orientation. The caller checks `level` and
/// `radius`.
pub fn evans_fung_mesh(level: u32, radius: f64) -> TriMesh {
    let map = StretchRatioMap::new(RIM_REFINEMENT, U_CONFORMAL);
    let mut m = flat_icosahedral_sphere(level);
    for v in &mut m.vertices {
        let rxy = (v[0] * v[0] + v[1] * v[1]).sqrt();
        let u = rxy.atan2(v[2].abs());
        let (rho, z) = profile(map.map(u), radius);
        let (cx, cy) = if rxy > 0.0 {
            (v[0] / rxy, v[1] / rxy)
        } else {
            (0.0, 0.0)
        };
        *v = [rho * cx, rho * cy, z.copysign(v[2])];
    }
    m
}
