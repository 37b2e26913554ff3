//! Jeffery's (1922) orbit of a rigid spheroid in simple shear (check `jeffery_quarter_turn`).
//!
//! A spheroid of aspect ratio `r` (axis length over diameter) whose axis lies in the shear plane of
//! `u = (gamma y, 0, 0)` turns as `dphi/dt = -gamma (r^2 sin^2 phi + cos^2 phi)/(r^2 + 1)`, `phi` the angle
//! of its axis from the flow direction (G. B. Jeffery, The motion of ellipsoidal particles immersed in a
//! viscous fluid, Proc. R. Soc. Lond. A 102 (1922) 161-179). From the flow direction at `t = 0` the turned
//! angle is
//!
//! ```text
//! theta(t) = atan((1/r) tan(2 pi t/T)),   T = (2 pi/gamma) (r + 1/r),
//! ```
//!
//! so the axis stands across the flow (`theta = pi/2`, where it turns fastest, at `gamma r^2/(r^2 + 1)`)
//! at `t = T/4`. [`quarter_turn`] finds that time in a run's inclination series and the largest deviation
//! of the turned angle from `theta(t)` before it.

use std::f64::consts::{FRAC_PI_2, PI};

use super::error::{Result, ValidateError};

/// Jeffery's period `T = (2 pi/gamma) (r + 1/r)` (units of `1/shear_rate`).
pub fn jeffery_period(aspect_ratio: f64, shear_rate: f64) -> f64 {
    2.0 * PI / shear_rate * (aspect_ratio + 1.0 / aspect_ratio)
}

/// The angle Jeffery's spheroid has turned from the flow direction at time `t` (rad, continuous in `t`;
/// module docs).
pub fn jeffery_turned_angle(t: f64, aspect_ratio: f64, shear_rate: f64) -> f64 {
    let psi = 2.0 * PI * t / jeffery_period(aspect_ratio, shear_rate);
    // atan2 keeps the angle continuous through pi/2; whole turns of psi add whole turns of theta.
    let turns = (psi / (2.0 * PI)).round();
    let rest = psi - 2.0 * PI * turns;
    (rest.sin() / aspect_ratio).atan2(rest.cos()) + 2.0 * PI * turns
}

/// What [`quarter_turn`] measured.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct QuarterTurn {
    /// The time at which the turned angle first reaches `pi/2` (linear interpolation between rows).
    pub time: f64,
    /// Jeffery's `T/4`.
    pub jeffery_time: f64,
    /// Largest `|turned - theta(t)|` (rad) over the rows before [`QuarterTurn::time`].
    pub max_orbit_deviation: f64,
}

/// Measures the quarter turn in an inclination series `angle[i]` (rad, in the shear plane, defined modulo
/// pi as an axis is) at `time[i]`, starting along the flow. The series is unwrapped modulo pi and its sign
/// taken from the net turn, so either sign convention of the inclination works.
pub fn quarter_turn(
    time: &[f64],
    angle: &[f64],
    aspect_ratio: f64,
    shear_rate: f64,
) -> Result<QuarterTurn> {
    let bad = |value: String, allowed: &str| ValidateError::BadValue {
        field: "jeffery_quarter_turn".into(),
        value,
        allowed: allowed.into(),
    };
    if time.len() != angle.len() || time.len() < 3 {
        return Err(bad(
            format!("{} times, {} angles", time.len(), angle.len()),
            "at least three rows",
        ));
    }
    if !(aspect_ratio > 0.0 && shear_rate > 0.0) {
        return Err(bad(
            format!("r = {aspect_ratio}, gamma = {shear_rate}"),
            "an aspect ratio > 0 and a shear rate > 0",
        ));
    }
    let mut unwrapped = Vec::with_capacity(angle.len());
    let mut offset = 0.0;
    for (i, &a) in angle.iter().enumerate() {
        if i > 0 {
            let prev = angle[i - 1] + offset;
            offset += PI * ((prev - (a + offset)) / PI).round();
        }
        unwrapped.push(a + offset - angle[0]);
    }
    let sign = unwrapped.last().copied().unwrap_or(0.0).signum();
    let turned: Vec<f64> = unwrapped.iter().map(|u| sign * u).collect();
    let jeffery_time = jeffery_period(aspect_ratio, shear_rate) / 4.0;
    let mut deviation = 0.0f64;
    for i in 0..turned.len() {
        if turned[i] >= FRAC_PI_2 {
            if i == 0 {
                break;
            }
            let f = (FRAC_PI_2 - turned[i - 1]) / (turned[i] - turned[i - 1]);
            return Ok(QuarterTurn {
                time: time[i - 1] + f * (time[i] - time[i - 1]),
                jeffery_time,
                max_orbit_deviation: deviation,
            });
        }
        deviation = deviation
            .max((turned[i] - jeffery_turned_angle(time[i], aspect_ratio, shear_rate)).abs());
    }
    Err(bad(
        format!(
            "largest turned angle {:.3} rad by t = {:.4e}",
            turned.iter().cloned().fold(f64::MIN, f64::max),
            time.last().copied().unwrap_or(0.0)
        ),
        "a run long enough for the axis to turn by pi/2 (past Jeffery's T/4)",
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The closed form solves Jeffery's equation: central difference, error O(h^2) ~ 1e-8.
    #[test]
    fn turned_angle_solves_jefferys_equation() {
        let (r, g) = (2.0, 1.0);
        let h = 1e-4;
        for t in [0.3, 2.0, 3.9, 7.0] {
            let th = jeffery_turned_angle(t, r, g);
            let rate =
                (jeffery_turned_angle(t + h, r, g) - jeffery_turned_angle(t - h, r, g)) / (2.0 * h);
            let want = g * (r * r * th.sin().powi(2) + th.cos().powi(2)) / (r * r + 1.0);
            assert!((rate - want).abs() < 1e-6, "t = {t}: {rate} vs {want}");
        }
        assert!((jeffery_turned_angle(jeffery_period(r, g) / 4.0, r, g) - FRAC_PI_2).abs() < 1e-12);
    }

    /// A sampled Jeffery orbit, wrapped into (-pi/2, pi/2] with the opposite sign, gives back T/4 to the
    /// interpolation error (rows 0.01 apart near the steepest point: < 1e-4 of T/4 here).
    #[test]
    fn quarter_turn_of_a_sampled_orbit() {
        let (r, g) = (2.0, 100.0);
        let t: Vec<f64> = (0..=500).map(|i| i as f64 * 1e-4).collect();
        let a: Vec<f64> = t
            .iter()
            .map(|&s| {
                let th = -jeffery_turned_angle(s, r, g);
                th - PI * (th / PI).round()
            })
            .collect();
        let q = quarter_turn(&t, &a, r, g).unwrap();
        assert!(
            (q.time - q.jeffery_time).abs() < 1e-4 * q.jeffery_time,
            "{q:?}"
        );
        assert!(q.max_orbit_deviation < 1e-12);
        let e = quarter_turn(&t[..100], &a[..100], r, g).unwrap_err();
        assert!(e.to_string().contains("long enough"), "{e}");
    }
}
