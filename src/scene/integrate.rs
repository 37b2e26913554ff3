//! Explicit time integration of the vertex positions: `dx/dt = u(t, x)`, with `u` the velocity that the
//! boundary integral solve (or any other callback) returns.
//!
//! # Methods
//!
//! Every method is an explicit Runge-Kutta scheme given by its Butcher tableau (Hairer, Norsett and Wanner
//! 1993, *Solving Ordinary Differential Equations I*, section II.1):
//!
//! ```text
//! k_i = u(t + c_i dt, y + dt sum_{j<i} a_ij k_j),   y_new = y + dt sum_i b_i k_i,
//! error estimate  e = dt sum_i (b_i - bhat_i) k_i   (embedded pairs only).
//! ```
//!
//! | [`Method`] | order | stages | embedded order | real stability interval |
//! |---|---|---|---|---|
//! | `Euler` | 1 | 1 | - | 2 |
//! | `Midpoint` (explicit midpoint RK2) | 2 | 2 | - | 2 |
//! | `Heun` (RK2, trapezoidal) | 2 | 2 | - | 2 |
//! | `Rk4` (classical) | 4 | 4 | - | 2.7853 |
//! | `HeunEuler21` | 2 | 2 | 1 | 2 |
//! | `BogackiShampine32` (Bogacki and Shampine 1989) | 3 | 4 (3 with FSAL) | 2 | 2.5127 |
//!
//! The real stability interval is the `beta` for which `|R(z)| <= 1` on `[-beta, 0]`, with `R` the method's
//! stability polynomial (for RK4 `1 + z + z^2/2 + z^3/6 + z^4/24`). The force laws of a membrane in Stokes
//! flow give (nearly) real negative eigenvalues, so a step is stable when `dt lambda_max <= beta`; see
//! [`crate::scene::stability`].
//!
//! # Adaptive steps
//!
//! [`adaptive_step`] takes one step of an embedded pair whose size is the smallest of: the error controller's
//! proposal, the stability limit `dt_stable` the caller computes from its active force laws, `dt_max`, and the
//! distance to `t_end`. The error norm is the scaled maximum norm of [`OdeVector::error_norm`]; a step with
//! norm `err <= 1` is accepted, and the next proposal is (Hairer et al. 1993, eq. II.4.13)
//!
//! ```text
//! dt_new = dt min(max_factor, max(min_factor, safety err^(-1/(q+1)))),   q = embedded (lower) order,
//! ```
//!
//! with `max_factor = 1` right after a rejection. A rejected step is retried with the shrunk `dt_new`. When
//! the step that the limits allow falls below `dt_min` (other than a last short step to reach `t_end`), the
//! step fails with [`IntegrateError::StepBelowMinimum`], naming which limit forced it there. The step never
//! exceeds `dt_stable`.
//!
//! Every velocity the callback returns is checked for its shape and for NaN or infinity, and every new state
//! for NaN or infinity; each is a typed error with the time and the component.

use crate::scene::state::{Component, OdeVector};

/// Errors of time integration. `E` is the error type of the velocity callback.
#[derive(Debug, thiserror::Error)]
pub enum IntegrateError<E: std::error::Error + 'static> {
    /// The velocity callback failed.
    #[error("the velocity evaluation at t = {time} failed: {source}")]
    Velocity {
        /// Time of the evaluation (internal time units).
        time: f64,
        /// The callback's error.
        source: E,
    },
    /// The per-step observer (outputs, failure checks, checkpoints) stopped the run.
    #[error("the run stopped after the step to t = {time}: {source}")]
    Stopped {
        /// Time at the end of the accepted step.
        time: f64,
        /// The observer's error.
        source: E,
    },
    /// The callback returned a velocity whose shape differs from the state's.
    #[error("the velocity at t = {time} has shape {got}, but the state has shape {expected}")]
    ShapeMismatch {
        /// Time of the evaluation.
        time: f64,
        /// The state's shape.
        expected: String,
        /// The velocity's shape.
        got: String,
    },
    /// A velocity component is NaN or infinite.
    #[error("the velocity at t = {time} is not finite at {component}")]
    NonFiniteVelocity {
        /// Time of the evaluation.
        time: f64,
        /// Where.
        component: Component,
    },
    /// A position (or scalar) of the new state is NaN or infinite.
    #[error("the state after the step from t = {time} with dt = {dt} is not finite at {component}")]
    NonFinitePosition {
        /// Time at the start of the step.
        time: f64,
        /// The step size.
        dt: f64,
        /// Where.
        component: Component,
    },
    /// The allowed step fell below the minimum step.
    #[error(
        "at t = {time} the step size {dt:e} (limited by {limited_by}) is below the minimum step dt_min = {dt_min:e}; \
         lower dt_min, loosen the tolerance, or check the force-law parameters"
    )]
    StepBelowMinimum {
        /// Time at the start of the step.
        time: f64,
        /// The step the limits allowed.
        dt: f64,
        /// The minimum step.
        dt_min: f64,
        /// Which limit set `dt`.
        limited_by: StepLimit,
    },
    /// A parameter of the integrator is out of range.
    #[error("invalid integrator parameter `{name}` = {value}: {allowed}")]
    InvalidParameter {
        /// Parameter name.
        name: &'static str,
        /// The value given.
        value: f64,
        /// What is allowed.
        allowed: &'static str,
    },
    /// An adaptive step was asked of a method without an embedded error estimate.
    #[error(
        "method {method} has no embedded error estimate; adaptive steps need heun_euler_21 or bogacki_shampine_32"
    )]
    NotEmbedded {
        /// The method's name.
        method: &'static str,
    },
}

/// Result alias of the integrator.
pub type Result<T, E> = std::result::Result<T, IntegrateError<E>>;

/// An explicit Runge-Kutta method (module docs for the table of orders and stability intervals).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Method {
    /// Explicit (forward) Euler, order 1.
    Euler,
    /// Explicit midpoint rule, order 2.
    Midpoint,
    /// Heun's method (explicit trapezoidal rule), order 2.
    Heun,
    /// The classical fourth-order Runge-Kutta method.
    Rk4,
    /// Heun's method with the Euler solution as embedded first-order estimate; advances the order-2 solution.
    HeunEuler21,
    /// Bogacki and Shampine (1989, Appl. Math. Lett. 2, 321) 3(2) pair, first same as last; advances the
    /// order-3 solution.
    BogackiShampine32,
}

/// A Butcher tableau: `a` (strictly lower triangular, row `i` has `i` entries), weights `b`, nodes `c`, and for
/// embedded pairs the error weights `b - bhat`.
#[derive(Clone, Copy, Debug)]
pub struct Tableau {
    /// Stage coefficients `a_ij`, `j < i`.
    pub a: &'static [&'static [f64]],
    /// Weights of the advancing solution.
    pub b: &'static [f64],
    /// Nodes `c_i = sum_j a_ij`.
    pub c: &'static [f64],
    /// `b_i - bhat_i` of the embedded estimate, if any.
    pub error_weights: Option<&'static [f64]>,
    /// First same as last: the last stage is evaluated at `(t + dt, y_new)`, so its velocity starts the next
    /// step.
    pub fsal: bool,
}

const EULER: Tableau = Tableau {
    a: &[&[]],
    b: &[1.0],
    c: &[0.0],
    error_weights: None,
    fsal: false,
};
const MIDPOINT: Tableau = Tableau {
    a: &[&[], &[0.5]],
    b: &[0.0, 1.0],
    c: &[0.0, 0.5],
    error_weights: None,
    fsal: false,
};
const HEUN: Tableau = Tableau {
    a: &[&[], &[1.0]],
    b: &[0.5, 0.5],
    c: &[0.0, 1.0],
    error_weights: None,
    fsal: false,
};
const RK4: Tableau = Tableau {
    a: &[&[], &[0.5], &[0.0, 0.5], &[0.0, 0.0, 1.0]],
    b: &[1.0 / 6.0, 1.0 / 3.0, 1.0 / 3.0, 1.0 / 6.0],
    c: &[0.0, 0.5, 0.5, 1.0],
    error_weights: None,
    fsal: false,
};
// Heun (b = 1/2, 1/2) with Euler (bhat = 1, 0): b - bhat = (-1/2, 1/2).
const HEUN_EULER: Tableau = Tableau {
    a: &[&[], &[1.0]],
    b: &[0.5, 0.5],
    c: &[0.0, 1.0],
    error_weights: Some(&[-0.5, 0.5]),
    fsal: false,
};
// Bogacki-Shampine: b = (2/9, 1/3, 4/9, 0), bhat = (7/24, 1/4, 1/3, 1/8).
const BOGACKI_SHAMPINE: Tableau = Tableau {
    a: &[
        &[],
        &[0.5],
        &[0.0, 0.75],
        &[2.0 / 9.0, 1.0 / 3.0, 4.0 / 9.0],
    ],
    b: &[2.0 / 9.0, 1.0 / 3.0, 4.0 / 9.0, 0.0],
    c: &[0.0, 0.5, 0.75, 1.0],
    error_weights: Some(&[
        2.0 / 9.0 - 7.0 / 24.0,
        1.0 / 3.0 - 1.0 / 4.0,
        4.0 / 9.0 - 1.0 / 3.0,
        -1.0 / 8.0,
    ]),
    fsal: true,
};

impl Method {
    /// Every method, in the order of the module table.
    pub const ALL: [Method; 6] = [
        Method::Euler,
        Method::Midpoint,
        Method::Heun,
        Method::Rk4,
        Method::HeunEuler21,
        Method::BogackiShampine32,
    ];

    /// The method's name as the scene schema spells it.
    pub fn name(self) -> &'static str {
        match self {
            Method::Euler => "euler",
            Method::Midpoint => "midpoint",
            Method::Heun => "heun",
            Method::Rk4 => "rk4",
            Method::HeunEuler21 => "heun_euler_21",
            Method::BogackiShampine32 => "bogacki_shampine_32",
        }
    }

    /// The method's Butcher tableau.
    pub fn tableau(self) -> &'static Tableau {
        match self {
            Method::Euler => &EULER,
            Method::Midpoint => &MIDPOINT,
            Method::Heun => &HEUN,
            Method::Rk4 => &RK4,
            Method::HeunEuler21 => &HEUN_EULER,
            Method::BogackiShampine32 => &BOGACKI_SHAMPINE,
        }
    }

    /// Order of the solution the method advances.
    pub fn order(self) -> u32 {
        match self {
            Method::Euler => 1,
            Method::Midpoint | Method::Heun | Method::HeunEuler21 => 2,
            Method::BogackiShampine32 => 3,
            Method::Rk4 => 4,
        }
    }

    /// Order `q` of the embedded (lower-order) solution, for pairs; the local error estimate is
    /// `O(dt^(q+1))`.
    pub fn embedded_order(self) -> Option<u32> {
        match self {
            Method::HeunEuler21 => Some(1),
            Method::BogackiShampine32 => Some(2),
            _ => None,
        }
    }

    /// The real stability interval `beta`: `|R(z)| <= 1` for `z` in `[-beta, 0]` (module docs). For the
    /// `p`-stage methods of order `p <= 4` the stability polynomial is the Taylor polynomial of `e^z` of
    /// degree `p`: 2 for `p = 1, 2`, 2.5127 for `p = 3`, 2.7853 for `p = 4` (Hairer and Wanner 1996,
    /// *Solving ODEs II*, section IV.2).
    pub fn real_stability_interval(self) -> f64 {
        match self {
            Method::Euler | Method::Midpoint | Method::Heun | Method::HeunEuler21 => 2.0,
            Method::BogackiShampine32 => 2.512_745_326_618_328,
            Method::Rk4 => 2.785_293_563_405_282,
        }
    }

    /// Velocity evaluations per step (one fewer for a first-same-as-last method when the velocity at the
    /// start is known).
    pub fn stages(self) -> usize {
        self.tableau().b.len()
    }
}

impl std::fmt::Display for Method {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// The outcome of one Runge-Kutta step.
#[derive(Clone, Debug)]
pub struct RkStep<S> {
    /// The state at `t + dt`.
    pub y: S,
    /// The embedded error estimate `e = dt sum (b_i - bhat_i) k_i` (pairs only).
    pub error: Option<S>,
    /// The velocity at `(t + dt, y)` when the method is first-same-as-last; pass it as `k1` to the next step.
    pub velocity_end: Option<S>,
    /// The velocity at the start `(t, y_old)` (evaluated or the one passed in), for reuse after a rejection.
    pub velocity_start: S,
    /// Number of velocity evaluations made.
    pub evaluations: usize,
}

fn evaluate<S, E, F>(f: &mut F, t: f64, y: &S) -> Result<S, E>
where
    S: OdeVector,
    E: std::error::Error + 'static,
    F: FnMut(f64, &S) -> std::result::Result<S, E>,
{
    let k = f(t, y).map_err(|source| IntegrateError::Velocity { time: t, source })?;
    if !k.same_shape(y) {
        return Err(IntegrateError::ShapeMismatch {
            time: t,
            expected: y.shape_description(),
            got: k.shape_description(),
        });
    }
    if let Some(component) = k.first_non_finite() {
        return Err(IntegrateError::NonFiniteVelocity { time: t, component });
    }
    Ok(k)
}

fn check_dt<E: std::error::Error + 'static>(name: &'static str, dt: f64) -> Result<(), E> {
    if dt.is_finite() && dt > 0.0 {
        Ok(())
    } else {
        Err(IntegrateError::InvalidParameter {
            name,
            value: dt,
            allowed: "must be finite and > 0",
        })
    }
}

/// One explicit Runge-Kutta step of `method` from `(t, y)` with step `dt > 0`, velocities from
/// `velocity(t, &y)`. `k1`, when given, is the velocity at `(t, y)` already known (from a first-same-as-last
/// previous step or a rejected attempt) and saves one evaluation.
pub fn rk_step<S, E, F>(
    method: Method,
    t: f64,
    y: &S,
    dt: f64,
    k1: Option<&S>,
    velocity: &mut F,
) -> Result<RkStep<S>, E>
where
    S: OdeVector,
    E: std::error::Error + 'static,
    F: FnMut(f64, &S) -> std::result::Result<S, E>,
{
    check_dt("dt", dt)?;
    if let Some(k) = k1
        && !k.same_shape(y)
    {
        return Err(IntegrateError::ShapeMismatch {
            time: t,
            expected: y.shape_description(),
            got: k.shape_description(),
        });
    }
    let tab = method.tableau();
    let s = tab.b.len();
    let mut ks: Vec<S> = Vec::with_capacity(s);
    let mut evaluations = 0;
    let mut velocity_end = None;
    for i in 0..s {
        if i == 0 {
            match k1 {
                Some(k) => ks.push(k.clone()),
                None => {
                    ks.push(evaluate(velocity, t, y)?);
                    evaluations += 1;
                }
            }
            continue;
        }
        let mut yi = y.clone();
        for (j, &aij) in tab.a[i].iter().enumerate() {
            if aij != 0.0 {
                yi.axpy(dt * aij, &ks[j]);
            }
        }
        let ti = t + tab.c[i] * dt;
        let is_fsal_stage = tab.fsal && i == s - 1;
        if is_fsal_stage && let Some(component) = yi.first_non_finite() {
            return Err(IntegrateError::NonFinitePosition {
                time: t,
                dt,
                component,
            });
        }
        ks.push(evaluate(velocity, ti, &yi)?);
        evaluations += 1;
        if is_fsal_stage {
            velocity_end = Some(ks[i].clone());
        }
    }
    let mut y_new = y.clone();
    for (k, &bi) in ks.iter().zip(tab.b) {
        if bi != 0.0 {
            y_new.axpy(dt * bi, k);
        }
    }
    if let Some(component) = y_new.first_non_finite() {
        return Err(IntegrateError::NonFinitePosition {
            time: t,
            dt,
            component,
        });
    }
    let error = tab.error_weights.map(|w| {
        let mut e = ks[0].clone();
        e.axpy(-1.0, &ks[0]);
        for (k, &wi) in ks.iter().zip(w) {
            if wi != 0.0 {
                e.axpy(dt * wi, k);
            }
        }
        e
    });
    let velocity_start = ks.swap_remove(0);
    Ok(RkStep {
        y: y_new,
        error,
        velocity_end,
        velocity_start,
        evaluations,
    })
}

/// Integrates with `n_steps` equal steps of `method` from `(t0, y0)` to `t_end`; returns the state at `t_end`.
/// The step is `dt = (t_end - t0)/n_steps` and the time of step `i` is `t0 + i dt` (no accumulated sum).
pub fn integrate_fixed<S, E, F>(
    method: Method,
    t0: f64,
    y0: S,
    t_end: f64,
    n_steps: usize,
    velocity: &mut F,
) -> Result<S, E>
where
    S: OdeVector,
    E: std::error::Error + 'static,
    F: FnMut(f64, &S) -> std::result::Result<S, E>,
{
    if n_steps == 0 {
        return Err(IntegrateError::InvalidParameter {
            name: "n_steps",
            value: 0.0,
            allowed: "must be at least 1",
        });
    }
    let dt = (t_end - t0) / n_steps as f64;
    check_dt("dt = (t_end - t0)/n_steps", dt)?;
    let mut y = y0;
    let mut k1: Option<S> = None;
    for i in 0..n_steps {
        let t = t0 + i as f64 * dt;
        let step = rk_step(method, t, &y, dt, k1.as_ref(), velocity)?;
        y = step.y;
        k1 = step.velocity_end;
    }
    Ok(y)
}

/// Which bound set the size of an adaptive step.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StepLimit {
    /// The error controller's proposal.
    ErrorEstimate,
    /// The stability limit of the active force laws.
    Stability,
    /// The largest step allowed, `dt_max`.
    MaxStep,
    /// The distance to the end time.
    EndTime,
}

impl std::fmt::Display for StepLimit {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            StepLimit::ErrorEstimate => "the error estimate",
            StepLimit::Stability => "the stability limit of the force laws",
            StepLimit::MaxStep => "dt_max",
            StepLimit::EndTime => "the end time",
        })
    }
}

/// Settings of the adaptive step controller (module docs for the formulas). Times in internal time units;
/// `atol` in the units of the state components (lengths for positions).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AdaptiveSettings {
    /// Relative tolerance of the local error, `>= 0`.
    pub rtol: f64,
    /// Absolute tolerance of the local error, `>= 0`; `atol + rtol > 0`.
    pub atol: f64,
    /// Safety factor on the optimal step, in (0, 1]; 0.9 is usual.
    pub safety: f64,
    /// Smallest factor by which one step may shrink the next, in (0, 1).
    pub min_factor: f64,
    /// Largest factor by which one step may grow the next, `> 1`.
    pub max_factor: f64,
    /// Minimum step, `> 0`: below it the run fails.
    pub dt_min: f64,
    /// Maximum step, `>= dt_min` (may be infinite).
    pub dt_max: f64,
}

impl AdaptiveSettings {
    /// Settings with the given tolerances and step bounds and the usual safety 0.9, factors 0.2 and 5
    /// (Hairer et al. 1993, section II.4); validated as [`AdaptiveSettings::validate`].
    pub fn new(rtol: f64, atol: f64, dt_min: f64, dt_max: f64) -> crate::scene::Result<Self> {
        let s = Self {
            rtol,
            atol,
            safety: 0.9,
            min_factor: 0.2,
            max_factor: 5.0,
            dt_min,
            dt_max,
        };
        s.validate()?;
        Ok(s)
    }

    /// Checks every field's range; the error names the field, its value and what is allowed.
    pub fn validate(&self) -> crate::scene::Result<()> {
        match self.first_bad_field() {
            None => Ok(()),
            Some((name, value, allowed)) => Err(crate::scene::SceneError::InvalidParameter {
                name,
                value,
                allowed: allowed.into(),
            }),
        }
    }

    /// The first field out of range: its name, value and what is allowed.
    fn first_bad_field(&self) -> Option<(&'static str, f64, &'static str)> {
        if !(self.rtol.is_finite() && self.rtol >= 0.0) {
            return Some(("rtol", self.rtol, "must be finite and >= 0"));
        }
        if !(self.atol.is_finite() && self.atol >= 0.0) {
            return Some(("atol", self.atol, "must be finite and >= 0"));
        }
        if self.rtol + self.atol <= 0.0 {
            return Some(("atol", self.atol, "atol + rtol must be > 0"));
        }
        if !(self.safety > 0.0 && self.safety <= 1.0) {
            return Some(("safety", self.safety, "must be in (0, 1]"));
        }
        if !(self.min_factor > 0.0 && self.min_factor < 1.0) {
            return Some(("min_factor", self.min_factor, "must be in (0, 1)"));
        }
        if !(self.max_factor > 1.0 && self.max_factor.is_finite()) {
            return Some(("max_factor", self.max_factor, "must be finite and > 1"));
        }
        if !(self.dt_min.is_finite() && self.dt_min > 0.0) {
            return Some(("dt_min", self.dt_min, "must be finite and > 0"));
        }
        if self.dt_max.is_nan() || self.dt_max < self.dt_min {
            return Some(("dt_max", self.dt_max, "must be >= dt_min"));
        }
        None
    }
}

/// The controller's state between steps: everything a checkpoint needs to continue bit for bit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ControllerState {
    /// The step the controller proposes next (before the stability, `dt_max` and end-time bounds).
    pub dt: f64,
    /// Accepted steps so far.
    pub accepted: u64,
    /// Rejected attempts so far.
    pub rejected: u64,
    /// Error norm of the last accepted step (0 before the first).
    pub last_error_norm: f64,
}

impl ControllerState {
    /// A controller that proposes `dt_initial` first.
    pub fn new(dt_initial: f64) -> Self {
        Self {
            dt: dt_initial,
            accepted: 0,
            rejected: 0,
            last_error_norm: 0.0,
        }
    }
}

/// An accepted adaptive step.
#[derive(Clone, Debug)]
pub struct AcceptedStep<S> {
    /// Time at the end of the step.
    pub t: f64,
    /// State at the end of the step.
    pub y: S,
    /// The step size taken.
    pub dt: f64,
    /// The scaled error norm of the step (`<= 1`).
    pub error_norm: f64,
    /// The component where the error norm sits.
    pub error_component: Option<Component>,
    /// Which bound set `dt`.
    pub limited_by: StepLimit,
    /// Attempts rejected before this one was accepted.
    pub rejections: u32,
    /// Velocity at `(t, y)` for a first-same-as-last method: pass it as `k1` to the next step.
    pub velocity_end: Option<S>,
    /// Velocity evaluations made, including rejected attempts.
    pub evaluations: usize,
}

/// One accepted step of an embedded pair from `(t, y)` towards `t_end > t`, no larger than `dt_stable` (the
/// caller's stability limit, `> 0`, may be infinite), `settings.dt_max` or `t_end - t`, with the error
/// control of the module docs. `ctrl` is updated (next proposal, counts). `k1` is the velocity at `(t, y)`
/// if known.
#[allow(clippy::too_many_arguments)]
pub fn adaptive_step<S, E, F>(
    method: Method,
    settings: &AdaptiveSettings,
    ctrl: &mut ControllerState,
    t: f64,
    y: &S,
    t_end: f64,
    dt_stable: f64,
    k1: Option<&S>,
    velocity: &mut F,
) -> Result<AcceptedStep<S>, E>
where
    S: OdeVector,
    E: std::error::Error + 'static,
    F: FnMut(f64, &S) -> std::result::Result<S, E>,
{
    if let Some((name, value, allowed)) = settings.first_bad_field() {
        return Err(IntegrateError::InvalidParameter {
            name,
            value,
            allowed,
        });
    }
    let q = method.embedded_order().ok_or(IntegrateError::NotEmbedded {
        method: method.name(),
    })?;
    if dt_stable.is_nan() || dt_stable <= 0.0 {
        return Err(IntegrateError::InvalidParameter {
            name: "dt_stable",
            value: dt_stable,
            allowed: "the stability limit must be > 0 (infinite when no force law limits the step)",
        });
    }
    if t_end.is_nan() || t_end <= t || !t.is_finite() {
        return Err(IntegrateError::InvalidParameter {
            name: "t_end",
            value: t_end,
            allowed: "must be finite and later than the current time",
        });
    }
    check_dt("controller dt", ctrl.dt)?;
    let exponent = -1.0 / (q as f64 + 1.0);
    let mut known_k1: Option<S> = k1.cloned();
    let mut rejections = 0u32;
    let mut evaluations = 0usize;
    loop {
        let mut dt = ctrl.dt;
        let mut limited_by = StepLimit::ErrorEstimate;
        if dt_stable < dt {
            dt = dt_stable;
            limited_by = StepLimit::Stability;
        }
        if settings.dt_max < dt {
            dt = settings.dt_max;
            limited_by = StepLimit::MaxStep;
        }
        let remaining = t_end - t;
        if remaining <= dt {
            dt = remaining;
            limited_by = StepLimit::EndTime;
        }
        if dt < settings.dt_min && limited_by != StepLimit::EndTime {
            return Err(IntegrateError::StepBelowMinimum {
                time: t,
                dt,
                dt_min: settings.dt_min,
                limited_by,
            });
        }
        let step = rk_step(method, t, y, dt, known_k1.as_ref(), velocity)?;
        evaluations += step.evaluations;
        let error = step.error.as_ref().unwrap_or(&step.y);
        let (err, error_component) = error.error_norm(y, &step.y, settings.atol, settings.rtol);
        let optimal = if err > 0.0 {
            settings.safety * err.powf(exponent)
        } else {
            settings.max_factor
        };
        if err <= 1.0 {
            let max_factor = if rejections > 0 {
                1.0
            } else {
                settings.max_factor
            };
            let factor = optimal.clamp(settings.min_factor, max_factor);
            let mut proposal = dt * factor;
            if limited_by != StepLimit::ErrorEstimate && factor >= 1.0 {
                // A step cut short by another bound says nothing against the earlier proposal.
                proposal = proposal.max(ctrl.dt);
            }
            ctrl.dt = proposal;
            ctrl.accepted += 1;
            ctrl.last_error_norm = err;
            return Ok(AcceptedStep {
                t: if limited_by == StepLimit::EndTime {
                    t_end
                } else {
                    t + dt
                },
                y: step.y,
                dt,
                error_norm: err,
                error_component,
                limited_by,
                rejections,
                velocity_end: step.velocity_end,
                evaluations,
            });
        }
        // Rejected (err > 1, or NaN which compares false above and shrinks by min_factor).
        ctrl.rejected += 1;
        rejections += 1;
        let factor = if optimal.is_finite() {
            optimal.clamp(settings.min_factor, settings.safety)
        } else {
            settings.min_factor
        };
        ctrl.dt = dt * factor;
        known_k1 = Some(step.velocity_start);
    }
}

/// Integrates adaptively from `(t0, y0)` to `t_end` with [`adaptive_step`]. Before every step,
/// `stability(t, &y)` gives the stability limit of the active force laws at the current state (see
/// [`crate::scene::stability`]); after every accepted step `on_step(&step)` sees it (for outputs, checks and
/// checkpoints) and may stop the run by returning an error, which is passed through as
/// [`IntegrateError::Stopped`]. Returns the final time and state.
#[allow(clippy::too_many_arguments)]
pub fn integrate_adaptive<S, E, F, G, H>(
    method: Method,
    settings: &AdaptiveSettings,
    ctrl: &mut ControllerState,
    t0: f64,
    y0: S,
    t_end: f64,
    mut stability: G,
    velocity: &mut F,
    mut on_step: H,
) -> Result<(f64, S), E>
where
    S: OdeVector,
    E: std::error::Error + 'static,
    F: FnMut(f64, &S) -> std::result::Result<S, E>,
    G: FnMut(f64, &S) -> f64,
    H: FnMut(&AcceptedStep<S>) -> std::result::Result<(), E>,
{
    let mut t = t0;
    let mut y = y0;
    let mut k1: Option<S> = None;
    while t < t_end {
        let dt_stable = stability(t, &y);
        let step = adaptive_step(
            method,
            settings,
            ctrl,
            t,
            &y,
            t_end,
            dt_stable,
            k1.as_ref(),
            velocity,
        )?;
        on_step(&step).map_err(|source| IntegrateError::Stopped {
            time: step.t,
            source,
        })?;
        t = step.t;
        k1 = step.velocity_end;
        y = step.y;
    }
    Ok((t, y))
}
