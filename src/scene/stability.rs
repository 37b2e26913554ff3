//! Stability limits of explicit time steps for the membrane force laws.
//!
//! # Mode analysis
//!
//! Take a flat membrane between fluid of viscosity `mu` outside and `lambda mu` inside, and a normal
//! undulation `zeta e^{i k x}`. The linearized traction jump is `Delta f = (kappa_B k^4 + gamma k^2) zeta`
//! (Helfrich energy `2 kappa_B int H^2 dA` with `H = (1/2) Lap zeta`, and tension `gamma`). A normal force
//! density `F e^{i k x}` on the interface moves it at `u = F / (2 mu (1 + lambda) k)`: the two-dimensional
//! Fourier transform of the Stokeslet on the plane is `(1/(4 mu k)) [zz]` and `(2 delta - k^ k^)/(4 mu k)`
//! in-plane for `lambda = 1`, and the two half-spaces act in parallel. So the mode relaxes at the rate
//!
//! ```text
//! omega(k) = (kappa_B k^3 + gamma k) / (2 mu (1 + lambda)).
//! ```
//!
//! In-plane (shear and dilatation) modes of a membrane with shear modulus `G_s` and area modulus `K_s` relax
//! at `2 G_s k/(2 mu (1 + lambda))` (transverse: restoring force `G_s k^2 xi`, mobility twice the normal one)
//! and `(K_s + G_s) k/(2 mu (1 + lambda))` (longitudinal: force `(K_s + G_s) k^2 xi`, the normal mobility).
//! The faster is `2 kappa_S k/(2 mu (1 + lambda))` with the effective in-plane modulus
//! `kappa_S = max(G_s, (K_s + G_s)/2)`; for the Skalak law `K_s = G_s (1 + 2 C)` (Barthes-Biesel et al. 2002).
//!
//! The finest mode a mesh of edge length `h` carries has `k = pi/h`. An explicit method with real stability
//! interval `beta` ([`Method::real_stability_interval`]) is stable while `omega(pi/h) dt <= beta`. This gives
//! the limits of the three functions here,
//!
//! ```text
//! bending  dt <= c_B mu h^3 / kappa_B,   c_B = s 2 beta (1 + lambda) / pi^3,
//! shear    dt <= c_S mu h   / kappa_S,   c_S = s   beta (1 + lambda) / pi,
//! tension  dt <= c_T mu h   / gamma,     c_T = s 2 beta (1 + lambda) / pi,
//! ```
//!
//! with a safety factor `s` ([`StabilityConstants::from_mode_analysis`]). For Euler at `lambda = 1` and
//! `s = 1`: `c_B = 8/pi^3 = 0.258`, `c_S = 4/pi = 1.27`, `c_T = 8/pi = 2.55`. The flat-membrane analysis
//! ignores curvature and the irregular valences of a real mesh; use the shortest edge for `h` and keep
//! `s < 1` ([`DEFAULT_SAFETY`] = 0.5). Several active laws add their rates; [`combined_time_step`] combines
//! their limits as `1 / sum (1/dt_law)`.
//!
//! # Calibration by the stable-step map
//!
//! The stress test of `hemobim validate stable_step_map` ([`crate::validate::stability_map`]) measures the
//! largest stable fixed step of each law and integrator against mesh level. It finds the mode analysis
//! pessimistic, by a factor that hardly depends on the level or the integrator: the measured stable step
//! over the mode-analysis limit is 4.18, 4.18, 4.00 for bending at levels 1, 2, 3 (Heun; Euler and RK4
//! alike), 2.95, 2.59, 2.48 for the neo-Hookean law, 3.08 and 2.71 for Skalak (levels 1, 2) and 1.3-2.1 for
//! tension. (The discrete cotangent operators are softer at the grid scale than the continuum `k^4` and
//! `k^2`: the cotangent Laplacian's largest eigenvalue on a regular triangular mesh is below `(pi/h)^2`.)
//! `hemobim run` therefore takes the bending limit times [`BENDING_CALIBRATION`] = 2, half the smallest
//! measured factor, so that with the safety 0.5 its step stays at or below a quarter of the measured stable
//! step ([`StabilityConstants::calibrated`]). The in-plane and tension limits are left as the mode analysis
//! gives them (their measured factors, 2.5 and 1.2 at the least, leave no such margin for tension and little
//! for elasticity, and their steps rarely bind where bending is present).
//!
//! Units: any consistent set; with internal units `mu` in `mu0`, lengths in `L0`, `kappa_B` in
//! `mu0 L0^3/T0`, `kappa_S` and `gamma` in `mu0 L0/T0`, the limits come out in `T0`.

use crate::mesh::TriMesh;
use crate::scene::error::{Result, SceneError, non_negative, positive};
use crate::scene::integrate::Method;

/// Default safety factor `s` on the (calibrated) limits (module docs).
pub const DEFAULT_SAFETY: f64 = 0.5;

/// The factor on the mode-analysis bending constant `c_B` that [`StabilityConstants::calibrated`] applies:
/// half the smallest stable-step factor the stable-step map measured for bending (4.00, level 3; module
/// docs).
pub const BENDING_CALIBRATION: f64 = 2.0;

/// The constants `c_B`, `c_S`, `c_T` of the three limits (module docs), dimensionless.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StabilityConstants {
    /// `c_B` of the bending limit `c_B mu h^3/kappa_B`.
    pub bending: f64,
    /// `c_S` of the in-plane elastic limit `c_S mu h/kappa_S`.
    pub shear: f64,
    /// `c_T` of the tension limit `c_T mu h/gamma`.
    pub tension: f64,
}

impl StabilityConstants {
    /// The constants of the flat-membrane mode analysis (module docs) for `method`, viscosity ratio
    /// `lambda >= 0` (take the smallest of the scene, 0 for a bubble) and safety factor `safety` in (0, 1].
    pub fn from_mode_analysis(method: Method, lambda: f64, safety: f64) -> Result<Self> {
        non_negative("lambda (viscosity ratio)", lambda)?;
        if !(safety > 0.0 && safety <= 1.0) {
            return Err(SceneError::InvalidParameter {
                name: "safety",
                value: safety,
                allowed: "must be in (0, 1]".into(),
            });
        }
        let pi = std::f64::consts::PI;
        let sb = safety * method.real_stability_interval() * (1.0 + lambda);
        Ok(Self {
            bending: 2.0 * sb / pi.powi(3),
            shear: sb / pi,
            tension: 2.0 * sb / pi,
        })
    }
}

impl StabilityConstants {
    /// The constants `hemobim run` uses: [`Self::from_mode_analysis`] with the bending constant times
    /// [`BENDING_CALIBRATION`] (module docs, calibration by the stable-step map).
    pub fn calibrated(method: Method, lambda: f64, safety: f64) -> Result<Self> {
        let mut c = Self::from_mode_analysis(method, lambda, safety)?;
        c.bending *= BENDING_CALIBRATION;
        Ok(c)
    }
}

/// The bending limit `c_B mu h^3 / kappa_B` (time) for outer viscosity `mu`, edge length `h` and bending
/// modulus `kappa_B` of the Helfrich energy `2 kappa_B int (H - H0)^2 dA` (module docs).
pub fn bending_time_step(c_b: f64, mu: f64, h: f64, kappa_b: f64) -> Result<f64> {
    Ok(positive("c_B", c_b)?
        * positive("mu (viscosity)", mu)?
        * positive("h (edge length)", h)?.powi(3)
        / positive("kappa_B (bending modulus)", kappa_b)?)
}

/// The in-plane elastic limit `c_S mu h / kappa_S` (time) for the effective in-plane modulus
/// `kappa_S = max(G_s, (K_s + G_s)/2)` (module docs).
pub fn shear_time_step(c_s: f64, mu: f64, h: f64, kappa_s: f64) -> Result<f64> {
    Ok(
        positive("c_S", c_s)? * positive("mu (viscosity)", mu)? * positive("h (edge length)", h)?
            / positive("kappa_S (in-plane modulus)", kappa_s)?,
    )
}

/// The surface-tension limit `c_T mu h / gamma` (time) for a tension `gamma` (drops; bubbles with their
/// largest shell tension).
pub fn tension_time_step(c_t: f64, mu: f64, h: f64, gamma: f64) -> Result<f64> {
    Ok(
        positive("c_T", c_t)? * positive("mu (viscosity)", mu)? * positive("h (edge length)", h)?
            / positive("gamma (surface tension)", gamma)?,
    )
}

/// The normal self-mobility of a vertex of a flat mesh of edge `h` under its own traction, times `mu h`:
/// a nodal force `F` spread as the traction `F/A_v` with the hat function of the vertex (support of radius
/// `h`, `A_v = (sqrt 3/2) h^2` on a regular mesh) moves the vertex at
/// `u = (1/(8 pi mu)) int phi_v (1/r) dA F/A_v ~ (pi h/(8 pi mu)) F/A_v = F/(4 sqrt 3 mu h)` (the
/// Stokeslet's normal-normal part `1/r`, lambda = 1, the hat function integrated over a disc of radius `h`).
pub const VERTEX_MOBILITY: f64 = 0.144_337_567_297_406_4;

/// The contact-repulsion limit (time) for a pair stiffness `stiffness = phi''(d_min)` (force per length, at
/// the smallest gap in range; [`crate::mechanics::contact::ContactRepulsion::stiffness`]) between surfaces
/// of shortest edge `h`, viscosity `mu`, for `method` at `safety`: a vertex held by the pair spring relaxes
/// towards the triangle at the rate `omega = 2 m phi''` with `m = VERTEX_MOBILITY/(mu h)` (both sides of the
/// pair move), so `dt <= s beta mu h/(2 VERTEX_MOBILITY phi'')`. A flat-patch estimate like the laws' mode
/// analysis, not measured by the stable-step map; infinite without pairs in range.
pub fn contact_time_step(
    method: Method,
    safety: f64,
    mu: f64,
    h: f64,
    stiffness: f64,
) -> Result<f64> {
    non_negative("contact stiffness", stiffness)?;
    if stiffness == 0.0 {
        return Ok(f64::INFINITY);
    }
    let rate = 2.0 * VERTEX_MOBILITY * stiffness
        / (positive("mu (viscosity)", mu)? * positive("h (edge length)", h)?);
    Ok(safety * method.real_stability_interval() / rate)
}

/// The limit of several active laws acting together: their relaxation rates add, so
/// `dt = 1 / sum_l (1/dt_l)`. Infinite for an empty list (no law limits the step). Every entry must be `> 0`
/// (`+inf` allowed).
pub fn combined_time_step(limits: &[f64]) -> Result<f64> {
    let mut rate = 0.0;
    for &dt in limits {
        if dt.is_nan() || dt <= 0.0 {
            return Err(SceneError::InvalidParameter {
                name: "stability limit",
                value: dt,
                allowed: "every limit must be > 0 (infinite allowed)".into(),
            });
        }
        rate += 1.0 / dt;
    }
    Ok(if rate > 0.0 {
        1.0 / rate
    } else {
        f64::INFINITY
    })
}

/// The shortest edge of a mesh, the `h` of the limits. Errors on a mesh without edges or with a zero-length
/// edge.
pub fn shortest_edge(mesh: &TriMesh) -> Result<f64> {
    let h = mesh
        .edge_lengths()
        .into_iter()
        .fold(f64::INFINITY, f64::min);
    if h.is_finite() && h > 0.0 {
        Ok(h)
    } else {
        Err(SceneError::InvalidParameter {
            name: "shortest edge length",
            value: h,
            allowed: "the mesh needs edges of positive length".into(),
        })
    }
}
