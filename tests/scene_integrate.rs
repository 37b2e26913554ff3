//! Time integrators against exact solutions of linear flows: convergence orders, embedded error estimates,
//! the adaptive controller's bounds and the failure modes.

// The velocity callbacks take `&S` with the state type `S = Vec<[f64; 3]>`, as the integrator requires.
#![allow(clippy::ptr_arg)]

use std::convert::Infallible;

use hemobim::scene::integrate::{
    AdaptiveSettings, ControllerState, IntegrateError, Method, StepLimit, adaptive_step,
    integrate_adaptive, integrate_fixed, rk_step,
};
use hemobim::scene::{Component, SceneState};

/// Points on which the flows act (awkward, asymmetric positions).
fn points() -> Vec<[f64; 3]> {
    vec![
        [1.0, 0.0, 0.3],
        [0.2, -0.7, 1.1],
        [-1.3, 0.45, -0.2],
        [0.05, 2.0, 0.0],
    ]
}

/// Elliptic linear flow `u = (a y, -b x, 0)`: a simple shear `a + b` plus a rotation; streamlines are
/// ellipses. Exact solution with `w = sqrt(a b)`: `x = x0 cos wt + (a/w) y0 sin wt`,
/// `y = y0 cos wt - (b/w) x0 sin wt`.
const A: f64 = 2.0;
const B: f64 = 0.5;

fn elliptic_velocity(_t: f64, y: &Vec<[f64; 3]>) -> Result<Vec<[f64; 3]>, Infallible> {
    Ok(y.iter().map(|p| [A * p[1], -B * p[0], 0.0]).collect())
}

fn elliptic_exact(t: f64, y0: &[[f64; 3]]) -> Vec<[f64; 3]> {
    let w = (A * B).sqrt();
    let (s, c) = (w * t).sin_cos();
    y0.iter()
        .map(|p| {
            [
                p[0] * c + A / w * p[1] * s,
                p[1] * c - B / w * p[0] * s,
                p[2],
            ]
        })
        .collect()
}

/// Rotation about z at the time-dependent rate `omega(t) = w0 (1 + cos t)`: the angle is
/// `w0 (t + sin t)`, so the nodes `c_i` of a tableau are exercised.
const W0: f64 = 0.8;

fn rotating_velocity(t: f64, y: &Vec<[f64; 3]>) -> Result<Vec<[f64; 3]>, Infallible> {
    let w = W0 * (1.0 + t.cos());
    Ok(y.iter().map(|p| [-w * p[1], w * p[0], 0.0]).collect())
}

fn rotating_exact(t: f64, y0: &[[f64; 3]]) -> Vec<[f64; 3]> {
    let (s, c) = (W0 * (t + t.sin())).sin_cos();
    y0.iter()
        .map(|p| [c * p[0] - s * p[1], s * p[0] + c * p[1], p[2]])
        .collect()
}

fn max_error(a: &[[f64; 3]], b: &[[f64; 3]]) -> f64 {
    a.iter()
        .zip(b)
        .flat_map(|(p, q)| (0..3).map(move |k| (p[k] - q[k]).abs()))
        .fold(0.0, f64::max)
}

type Flow = fn(f64, &Vec<[f64; 3]>) -> Result<Vec<[f64; 3]>, Infallible>;
type Exact = fn(f64, &[[f64; 3]]) -> Vec<[f64; 3]>;

/// Global error at `t_end` with `n` equal steps.
fn global_error(method: Method, flow: Flow, exact: Exact, t_end: f64, n: usize) -> f64 {
    let y0 = points();
    let mut f = flow;
    let y = integrate_fixed(method, 0.0, y0.clone(), t_end, n, &mut f).unwrap();
    max_error(&y, &exact(t_end, &y0))
}

/// The observed order `log2(e(n)/e(2n))` of every method on both flows. The global error of an order-p
/// method is `C dt^p (1 + O(dt))`, so the observed order is `p + O(dt)`. With the largest frequency of the
/// flows about 1.6 and `dt <= 0.05` for the higher orders (`0.0125` for Euler, whose leading correction is
/// larger relative to its tiny leading term's dt power), the correction is a few hundredths; 0.1 is allowed.
/// RK4's errors (~1e-8) stay far above round-off (~1e-15).
#[test]
fn every_method_converges_at_its_order() {
    let cases: [(&str, Flow, Exact); 2] = [
        ("elliptic shear flow", elliptic_velocity, elliptic_exact),
        ("time-dependent rotation", rotating_velocity, rotating_exact),
    ];
    let t_end = 2.0;
    for (name, flow, exact) in cases {
        for method in Method::ALL {
            let n = if method == Method::Euler { 160 } else { 40 };
            let e1 = global_error(method, flow, exact, t_end, n);
            let e2 = global_error(method, flow, exact, t_end, 2 * n);
            let e3 = global_error(method, flow, exact, t_end, 4 * n);
            let p1 = (e1 / e2).log2();
            let p2 = (e2 / e3).log2();
            let p = method.order() as f64;
            println!("{name}, {method}: errors {e1:.3e} {e2:.3e} {e3:.3e}, orders {p1:.3} {p2:.3}");
            assert!(
                (p2 - p).abs() < 0.1 && (p1 - p).abs() < 0.15,
                "{name}, {method}: observed orders {p1}, {p2}, expected {p}"
            );
        }
    }
}

/// The embedded error estimate of one step is `O(dt^(q+1))`, q the embedded order: halving `dt` divides it
/// by `2^(q+1)` up to `O(dt)`. The estimate also matches the true local error of the lower-order solution to
/// leading order, i.e. it is within a factor of the true local error of the advanced solution plus the
/// estimate itself; checked through the ratio only.
#[test]
fn embedded_estimates_scale_with_the_embedded_order() {
    let y0 = points();
    for method in [Method::HeunEuler21, Method::BogackiShampine32] {
        let q = method.embedded_order().unwrap() as f64;
        let mut f: Flow = elliptic_velocity;
        let norm = |dt: f64, f: &mut Flow| {
            let s = rk_step(method, 0.3, &y0, dt, None, f).unwrap();
            let e = s.error.unwrap();
            e.iter()
                .flat_map(|p| p.iter().map(|c| c.abs()))
                .fold(0.0, f64::max)
        };
        let e1 = norm(0.02, &mut f);
        let e2 = norm(0.01, &mut f);
        let observed = (e1 / e2).log2();
        assert!(
            (observed - (q + 1.0)).abs() < 0.1,
            "{method}: local estimate order {observed}, expected {}",
            q + 1.0
        );
        // The true local error of the advanced solution has order p + 1 > q + 1.
        let local = |dt: f64, f: &mut Flow| {
            let s = rk_step(method, 0.0, &y0, dt, None, f).unwrap();
            max_error(&s.y, &elliptic_exact(dt, &y0))
        };
        let l1 = local(0.02, &mut f);
        let l2 = local(0.01, &mut f);
        let p = method.order() as f64;
        assert!(
            ((l1 / l2).log2() - (p + 1.0)).abs() < 0.15,
            "{method}: local order"
        );
    }
}

/// Bogacki-Shampine is first same as last: with the end velocity passed on, a fixed-step run of n steps
/// costs 3 n + 1 evaluations instead of 4 n.
#[test]
fn first_same_as_last_saves_one_evaluation_per_step() {
    let mut count = 0usize;
    let mut f = |t: f64, y: &Vec<[f64; 3]>| {
        count += 1;
        elliptic_velocity(t, y)
    };
    integrate_fixed(Method::BogackiShampine32, 0.0, points(), 1.0, 10, &mut f).unwrap();
    assert_eq!(count, 31);
}

/// The adaptive step never exceeds the stability limit the caller supplies, whatever the tolerance allows,
/// and ends exactly at t_end. The limit here varies in time, as it would with a deforming mesh; the loose
/// tolerance makes the error controller propose much larger steps, so the limit is active (checked).
#[test]
fn adaptive_steps_never_exceed_the_stability_limit() {
    let dt_stable = |t: f64| 0.01 * (1.5 + t.sin());
    for method in [Method::HeunEuler21, Method::BogackiShampine32] {
        let settings = AdaptiveSettings::new(1e-3, 1e-3, 1e-9, 1.0).unwrap();
        let mut ctrl = ControllerState::new(0.1);
        let mut t = 0.0;
        let mut y = points();
        let mut k1 = None;
        let mut limited = 0;
        let mut steps = 0;
        let t_end = 3.0;
        let mut f = rotating_velocity;
        while t < t_end {
            let bound = dt_stable(t);
            let s = adaptive_step(
                method,
                &settings,
                &mut ctrl,
                t,
                &y,
                t_end,
                bound,
                k1.as_ref(),
                &mut f,
            )
            .unwrap();
            assert!(
                s.dt <= bound,
                "{method}: dt {} > stability limit {bound}",
                s.dt
            );
            if s.limited_by == StepLimit::Stability {
                limited += 1;
            }
            steps += 1;
            t = s.t;
            y = s.y;
            k1 = s.velocity_end;
        }
        assert_eq!(t, t_end);
        assert!(
            limited > steps / 2,
            "{method}: the limit was active in only {limited} of {steps} steps"
        );
        // Stable and accurate: within the local tolerance times the number of steps (a crude global bound).
        let err = max_error(&y, &rotating_exact(t_end, &points()));
        assert!(err < 1e-3 * steps as f64, "{method}: global error {err}");
    }
}

/// With the stability limit inactive, the global error of the adaptive run falls with the tolerance: for an
/// error-per-step controller of a pair that advances order p with estimator order q, the step scales as
/// tol^(1/(q+1)) and the global error as tol^(p/(q+1)), which for both pairs is at least tol^1 (p = q + 1).
/// A tenfold tighter tolerance must therefore give at least a fivefold smaller error (allowing for the
/// controller's discrete safety factors).
#[test]
fn adaptive_error_follows_the_tolerance() {
    for method in [Method::HeunEuler21, Method::BogackiShampine32] {
        let run = |tol: f64| {
            let settings = AdaptiveSettings::new(tol, tol, 1e-12, 1.0).unwrap();
            let mut ctrl = ControllerState::new(1e-3);
            let mut f = elliptic_velocity;
            let (t, y) = integrate_adaptive(
                method,
                &settings,
                &mut ctrl,
                0.0,
                points(),
                4.0,
                |_, _| f64::INFINITY,
                &mut f,
                |_| Ok(()),
            )
            .unwrap();
            assert_eq!(t, 4.0);
            (
                max_error(&y, &elliptic_exact(4.0, &points())),
                ctrl.accepted,
            )
        };
        let (e1, n1) = run(1e-4);
        let (e2, n2) = run(1e-5);
        println!("{method}: tol 1e-4 -> {e1:.3e} ({n1} steps), 1e-5 -> {e2:.3e} ({n2} steps)");
        assert!(e2 < e1 / 5.0, "{method}: errors {e1} and {e2}");
        assert!(n2 > n1);
    }
}

#[test]
fn a_stability_limit_below_the_minimum_step_fails_with_a_diagnostic() {
    let settings = AdaptiveSettings::new(1e-6, 1e-6, 1e-4, 1.0).unwrap();
    let mut ctrl = ControllerState::new(0.1);
    let mut f = elliptic_velocity;
    let err = adaptive_step(
        Method::BogackiShampine32,
        &settings,
        &mut ctrl,
        0.5,
        &points(),
        1.0,
        1e-5,
        None,
        &mut f,
    )
    .unwrap_err();
    match &err {
        IntegrateError::StepBelowMinimum {
            time,
            dt,
            dt_min,
            limited_by,
        } => {
            assert_eq!((*time, *dt, *dt_min), (0.5, 1e-5, 1e-4));
            assert_eq!(*limited_by, StepLimit::Stability);
        }
        other => panic!("unexpected {other}"),
    }
    assert!(err.to_string().contains("dt_min"), "{err}");
}

/// `y' = y^2` from `y = 1` blows up at t = 1: the controller shrinks the step until it falls below the
/// minimum, and says the error estimate forced it there.
#[test]
fn a_blow_up_ends_below_the_minimum_step() {
    let settings = AdaptiveSettings::new(1e-8, 1e-8, 1e-7, 1.0).unwrap();
    let mut ctrl = ControllerState::new(1e-3);
    let mut f = |_t: f64, y: &Vec<f64>| Ok::<_, Infallible>(vec![y[0] * y[0]]);
    let err = integrate_adaptive(
        Method::BogackiShampine32,
        &settings,
        &mut ctrl,
        0.0,
        vec![1.0],
        2.0,
        |_, _| f64::INFINITY,
        &mut f,
        |_| Ok(()),
    )
    .unwrap_err();
    match err {
        IntegrateError::StepBelowMinimum {
            time, limited_by, ..
        } => {
            assert!(time > 0.9 && time < 1.0, "failed at t = {time}");
            assert_eq!(limited_by, StepLimit::ErrorEstimate);
        }
        other => panic!("unexpected {other}"),
    }
}

#[test]
fn non_finite_and_misshapen_velocities_are_typed_errors() {
    let y0 = SceneState {
        objects: vec![points(), points()],
        references: vec![],
        scalars: vec![1.0],
    };
    let mut nan = |_t: f64, y: &SceneState| {
        let mut v = y.clone();
        v.objects[1][2][1] = f64::NAN;
        Ok::<_, Infallible>(v)
    };
    let err = rk_step(Method::Rk4, 0.25, &y0, 0.1, None, &mut nan).unwrap_err();
    match err {
        IntegrateError::NonFiniteVelocity { time, component } => {
            assert_eq!(time, 0.25);
            assert_eq!(
                component,
                Component::Vertex {
                    object: 1,
                    vertex: 2,
                    axis: 1
                }
            );
        }
        other => panic!("unexpected {other}"),
    }
    let mut short = |_t: f64, y: &SceneState| {
        let mut v = y.clone();
        v.objects[0].pop();
        Ok::<_, Infallible>(v)
    };
    let err = rk_step(Method::Euler, 0.0, &y0, 0.1, None, &mut short).unwrap_err();
    assert!(matches!(err, IntegrateError::ShapeMismatch { .. }), "{err}");
    let mut inf_scalar = |_t: f64, y: &SceneState| {
        let mut v = y.clone();
        v.scalars[0] = f64::INFINITY;
        Ok::<_, Infallible>(v)
    };
    let err = rk_step(Method::Heun, 0.0, &y0, 0.1, None, &mut inf_scalar).unwrap_err();
    assert!(
        matches!(
            err,
            IntegrateError::NonFiniteVelocity {
                component: Component::Scalar { index: 0 },
                ..
            }
        ),
        "{err}"
    );
}

#[test]
fn bad_settings_name_the_field() {
    let e = AdaptiveSettings::new(1e-3, 1e-3, 0.0, 1.0).unwrap_err();
    assert!(e.to_string().contains("dt_min"), "{e}");
    let e = AdaptiveSettings::new(-1.0, 1e-3, 1e-6, 1.0).unwrap_err();
    assert!(e.to_string().contains("rtol"), "{e}");
    let e = AdaptiveSettings::new(1e-3, 1e-3, 1e-3, 1e-4).unwrap_err();
    assert!(e.to_string().contains("dt_max"), "{e}");
    let settings = AdaptiveSettings::new(1e-3, 1e-3, 1e-6, 1.0).unwrap();
    let mut ctrl = ControllerState::new(0.1);
    let mut f = elliptic_velocity;
    let e = adaptive_step(
        Method::Rk4,
        &settings,
        &mut ctrl,
        0.0,
        &points(),
        1.0,
        1.0,
        None,
        &mut f,
    )
    .unwrap_err();
    assert!(matches!(e, IntegrateError::NotEmbedded { .. }), "{e}");
    let e = adaptive_step(
        Method::HeunEuler21,
        &settings,
        &mut ctrl,
        0.0,
        &points(),
        1.0,
        f64::NAN,
        None,
        &mut f,
    )
    .unwrap_err();
    assert!(e.to_string().contains("dt_stable"), "{e}");
}
