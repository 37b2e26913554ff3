//! Bubble volume drives: the flux is the exact derivative of the volume, windows and validation, and the
//! inertialess gas-pressure law against its closed-form solution.

use std::f64::consts::PI;

use hemobim::scene::SceneError;
use hemobim::scene::drive::{
    DriveForm, GasPressureBubble, PrescribedDrive, PulseEdge, PulseWindow, SinusoidalPhase,
};
use hemobim::scene::integrate::{Method, integrate_fixed};

fn drive(form: DriveForm, edge: PulseEdge) -> PrescribedDrive {
    let window = PulseWindow::new(0.5, 0.5 + 6.0 / 1.7, edge).unwrap();
    let phase = SinusoidalPhase::new(1.7, window).unwrap();
    PrescribedDrive::new(2.3, 0.2, phase, form).unwrap()
}

/// `Q(t)` against the fourth-order central difference of `V(t)`,
/// `(-V(t+2h) + 8 V(t+h) - 8 V(t-h) + V(t-2h))/(12 h)`, whose error is `h^4 |V^(5)|/30`. `V` is a smooth
/// function of the phase `s(t)` whose k-th derivative is bounded by `(omega + pi/tau)^k` (envelope
/// derivatives `|w^(k)| <= (pi/tau)^k/2`), so with `h (omega + pi/tau) = 0.01` the truncation is below
/// `1e-9 V0 |eps| (omega + pi/tau)` times the radius form's factor `3 (1 + eps)^2 <= 5`; round-off is
/// `~1e-16 V0/h`. The stencil must not straddle a point where the drive is less smooth: a sharp edge (Q
/// jumps by design) or a joint of a `sin^2` ramp (C^1 only: `w''` jumps), so points within 2.5 h of them
/// are skipped.
#[test]
fn flux_is_the_exact_derivative_of_the_volume() {
    let omega = 2.0 * PI * 1.7;
    for form in [DriveForm::Volume, DriveForm::Radius] {
        for edge in [PulseEdge::Sharp, PulseEdge::Smooth { ramp: 0.8 }] {
            let d = drive(form, edge);
            let rate = omega
                + if let PulseEdge::Smooth { ramp } = edge {
                    PI / ramp
                } else {
                    0.0
                };
            let h = 0.01 / rate;
            let scale = d.rest_volume * d.amplitude * rate;
            let mut checked = 0;
            for i in 0..400 {
                let t = -0.2 + i as f64 * 0.0117;
                let w = d.phase.window;
                let mut joints = vec![w.t_on, w.t_off];
                if let PulseEdge::Smooth { ramp } = edge {
                    joints.extend([w.t_on + ramp, w.t_off - ramp]);
                }
                if joints.iter().any(|&j| (t - j).abs() < 2.5 * h) {
                    continue;
                }
                let v = |t: f64| d.volume(t);
                let fd = (-v(t + 2.0 * h) + 8.0 * v(t + h) - 8.0 * v(t - h) + v(t - 2.0 * h))
                    / (12.0 * h);
                let q = d.flux(t);
                assert!(
                    (q - fd).abs() < 5e-9 * scale + 1e-13 * d.rest_volume / h,
                    "{form:?} {edge:?} t = {t}: Q = {q}, dV/dt = {fd}"
                );
                checked += 1;
            }
            assert!(checked > 350);
            // Outside the window the bubble rests at V0 with no flux.
            // (The radius form recomputes V0 from R0 = (3 V0/(4 pi))^(1/3): round-off only.)
            assert!((d.volume(0.0) - d.rest_volume).abs() < 1e-14 * d.rest_volume);
            assert_eq!(d.flux(0.0), 0.0);
            assert!((d.volume(20.0) - d.rest_volume).abs() < 1e-15);
        }
    }
}

/// With smooth edges `V` and `Q` are continuous at the joints of the ramps; with sharp edges `V` is
/// continuous at both ends (whole cycles) and `Q` jumps by `V0 eps omega`.
#[test]
fn window_edges() {
    let d = drive(DriveForm::Volume, PulseEdge::Smooth { ramp: 0.8 });
    let w = d.phase.window;
    for t in [w.t_on, w.t_on + 0.8, w.t_off - 0.8, w.t_off] {
        let (a, b) = (d.flux(t - 1e-9), d.flux(t + 1e-9));
        assert!((a - b).abs() < 1e-6, "Q jumps at {t}: {a} vs {b}");
    }
    let d = drive(DriveForm::Volume, PulseEdge::Sharp);
    let w = d.phase.window;
    let jump = d.rest_volume * d.amplitude * 2.0 * PI * 1.7;
    for t in [w.t_on, w.t_off] {
        assert!((d.volume(t - 1e-12) - d.volume(t + 1e-12)).abs() < 1e-9);
    }
    assert!((d.flux(w.t_on + 1e-12) - jump).abs() < 1e-6 * jump);
    assert_eq!(d.flux(w.t_on - 1e-12), 0.0);
}

#[test]
fn bad_drives_get_clear_errors() {
    // A sharp window must hold whole cycles.
    let w = PulseWindow::new(0.0, 1.3, PulseEdge::Sharp).unwrap();
    let e = SinusoidalPhase::new(2.0, w).unwrap_err();
    assert!(
        e.to_string().contains("t_off") && e.to_string().contains("whole number"),
        "{e}"
    );
    let w = PulseWindow::new(0.0, 1.5, PulseEdge::Sharp).unwrap();
    assert!(SinusoidalPhase::new(2.0, w).is_ok());
    // A period shorter than the time step.
    let phase = SinusoidalPhase::new(2.0, w).unwrap();
    let d = PrescribedDrive::new(1.0, 0.1, phase, DriveForm::Radius).unwrap();
    let e = d.validate_time_step(0.6).unwrap_err();
    assert!(matches!(e, SceneError::PeriodShorterThanStep { .. }), "{e}");
    let msg = e.to_string();
    assert!(msg.contains("frequency") && msg.contains("dt"), "{msg}");
    assert!(d.validate_time_step(0.4).is_ok());
    // Ranges.
    let e = PrescribedDrive::new(1.0, 1.0, phase, DriveForm::Volume).unwrap_err();
    assert!(e.to_string().contains("amplitude"), "{e}");
    let e = PrescribedDrive::new(-1.0, 0.1, phase, DriveForm::Volume).unwrap_err();
    assert!(e.to_string().contains("rest_volume"), "{e}");
    let e = PulseWindow::new(1.0, 0.5, PulseEdge::Sharp).unwrap_err();
    assert!(e.to_string().contains("t_off"), "{e}");
    let e = PulseWindow::new(0.0, 1.0, PulseEdge::Smooth { ramp: 0.6 }).unwrap_err();
    assert!(e.to_string().contains("ramp"), "{e}");
    let e = SinusoidalPhase::new(0.0, w).unwrap_err();
    assert!(e.to_string().contains("frequency"), "{e}");
}

/// With zero tension and an isothermal gas (`kappa = 1`), no shell viscosity and a constant far-field
/// pressure, `u = R^3` obeys `du/dt = (3/(4 mu)) (p_g0 R0^3 - p0 u)`, so
/// `u(t) = R0^3 + (u(0) - R0^3) e^{-3 p0 t/(4 mu)}` (since p_g0 = p0). RK4 on the radius law must reach it
/// with the global error falling 16-fold per halving of dt (order 4).
#[test]
fn gas_law_relaxes_as_its_closed_form() {
    let (r0, p0, mu) = (1.1, 2.0, 0.7);
    let bubble = GasPressureBubble::new(r0, p0, 1.0, mu, 0.0, |_r: f64| 0.0, 0.0, None).unwrap();
    let u0 = (1.4 * r0).powi(3);
    let t_end = 1.5;
    let exact = (r0.powi(3) + (u0 - r0.powi(3)) * (-3.0 * p0 * t_end / (4.0 * mu)).exp()).cbrt();
    let run = |n: usize| {
        let mut f = |t: f64, y: &Vec<f64>| -> Result<Vec<f64>, SceneError> {
            Ok(vec![bubble.radius_rate(t, y[0])?])
        };
        let y = integrate_fixed(Method::Rk4, 0.0, vec![1.4 * r0], t_end, n, &mut f).unwrap();
        (y[0] - exact).abs()
    };
    let (e1, e2) = (run(50), run(100));
    assert!(e1 < 1e-6, "error {e1}");
    let order = (e1 / e2).log2();
    assert!((order - 4.0).abs() < 0.2, "order {order}");
}

/// At rest under a constant tension and any polytropic exponent, `R0` is an equilibrium (`p_g0` includes the
/// Laplace pressure); a higher outside pressure compresses the bubble, a lower one expands it, and the shell
/// viscosity slows the response by `(4 mu/R)/(4 mu/R + 4 kappa_s/R^2)`.
#[test]
fn gas_law_equilibrium_and_response() {
    let sigma = 0.05;
    let window = PulseWindow::new(0.0, f64::INFINITY, PulseEdge::Sharp).unwrap();
    let phase = SinusoidalPhase::new(1.0, window).unwrap();
    let plain =
        GasPressureBubble::new(1.0, 1.0, 1.4, 1.0, 0.0, |_r: f64| sigma, 0.3, Some(phase)).unwrap();
    let at_rest =
        GasPressureBubble::new(1.0, 1.0, 1.4, 1.0, 0.0, |_r: f64| sigma, 0.0, None).unwrap();
    assert!(at_rest.radius_rate(0.3, 1.0).unwrap().abs() < 1e-15);
    assert!((plain.gas_pressure(1.0) - (1.0 + 2.0 * sigma)).abs() < 1e-15);
    // sin(2 pi 0.25) = 1: p_inf = p0 + 0.3, compression; at t = 0.75 expansion.
    assert!((plain.far_field_pressure(0.25) - 1.3).abs() < 1e-15);
    let compress = plain.radius_rate(0.25, 1.0).unwrap();
    assert!((compress - (-0.3 / 4.0)).abs() < 1e-15, "{compress}");
    assert!(plain.radius_rate(0.75, 1.0).unwrap() > 0.0);
    let viscous_shell =
        GasPressureBubble::new(1.0, 1.0, 1.4, 1.0, 0.5, |_r: f64| sigma, 0.3, Some(phase)).unwrap();
    let slowed = viscous_shell.radius_rate(0.25, 1.0).unwrap();
    assert!((slowed - compress * 4.0 / (4.0 + 2.0)).abs() < 1e-15);
    assert!((viscous_shell.flux(0.25, 1.0).unwrap() - 4.0 * PI * slowed).abs() < 1e-15);
    // Bad radius and parameters.
    let e = plain.radius_rate(0.0, -1.0).unwrap_err();
    assert!(e.to_string().contains("radius"), "{e}");
    let e =
        GasPressureBubble::new(1.0, 1.0, 0.0, 1.0, 0.0, |_r: f64| sigma, 0.0, None).unwrap_err();
    assert!(e.to_string().contains("polytropic"), "{e}");
    let e = plain.validate_time_step(1.5).unwrap_err();
    assert!(matches!(e, SceneError::PeriodShorterThanStep { .. }));
}

/// The mechanics module's Marmottant shell as the tension law: at rest at R0 in the elastic regime, and the
/// tension of the law enters the rest gas pressure `p0 + 2 sigma(R0)/R0`.
#[test]
fn gas_law_with_a_marmottant_shell() {
    use hemobim::mechanics::shell::{MarmottantShell, TensionLaw};
    let shell = MarmottantShell::new(0.95, 0.5, 0.072).unwrap();
    let r0 = 1.0;
    let sigma0 = 0.5 * (r0 * r0 / (0.95f64 * 0.95) - 1.0);
    for law in [TensionLaw::Marmottant(shell), TensionLaw::Constant(sigma0)] {
        let b = GasPressureBubble::new(r0, 1.0, 1.07, 1.0, 0.0, law, 0.0, None).unwrap();
        assert!(b.radius_rate(0.0, r0).unwrap().abs() < 1e-15);
        assert!((b.gas_pressure(r0) - (1.0 + 2.0 * sigma0 / r0)).abs() < 1e-15);
    }
    // Buckled below R_b: zero tension, so only the gas and the ambient pressure act.
    let b = GasPressureBubble::new(r0, 1.0, 1.0, 1.0, 0.0, shell, 0.0, None).unwrap();
    let r = 0.9;
    let want = (b.gas_pressure(r) - 1.0) / (4.0 / r);
    assert!((b.radius_rate(0.0, r).unwrap() - want).abs() < 1e-15);
}
