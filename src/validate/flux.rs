//! The flux balance of a bubble with a prescribed volume in a triply periodic box (check `bubble_flux`).
//!
//! A periodic box holds no net source: the bubble's volume flux `Q = dV_p/dt` (from the prescribed volume
//! `V_p(t)`) comes with a uniform compensating sink `-Q/V_box` over the box, fluid and bubble interior
//! ([`crate::bim::periodic`], "A net flux"). The bubble surface then carries exactly
//! `Phi = oint u.n dS = Q (1 - phi_b)` with `phi_b = V_b/V_box`: the surface average of `u.n` is
//! `Q (1 - phi_b)/(4 pi R^2)` (issue 5). With the volume correction off, the mesh volume of a flat-triangle
//! surface moved with its vertex velocities follows `dV_b/dt = Phi` exactly (piecewise-linear velocity on
//! flat triangles), so `dV_b/dt = Q(t) (1 - V_b/V_box)`, whose solution from `V_b(0) = V0` is
//!
//! ```text
//! V_box - V_b(t) = (V_box - V0) exp(-(V_p(t) - V0)/V_box).
//! ```
//!
//! [`compare_bubble_volume`] measures how well the run's mesh volume follows this: the least-squares ratio
//! of the measured volume change to the exact one (1 when the surface flux is exact), the largest pointwise
//! deviation, and, to show that the check tells the cases apart, the ratio to the prescribed change
//! (`1 - phi_b` to first order: what a solver with `Phi = Q` would give 1 for).

use super::error::{Result, ValidateError};

/// The exact bubble volume `V_b(t)` (same units as the arguments) in a periodic box of volume `box_volume`
/// when the prescribed volume is `prescribed` and the volume was `rest_volume` at the start (module docs).
pub fn periodic_bubble_volume(box_volume: f64, rest_volume: f64, prescribed: f64) -> f64 {
    box_volume - (box_volume - rest_volume) * (-(prescribed - rest_volume) / box_volume).exp()
}

/// How a run's bubble volume compares with [`periodic_bubble_volume`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FluxComparison {
    /// The volume fraction `phi_b = V0/V_box` at the start.
    pub phi_b: f64,
    /// Least-squares ratio `sum dV_run dV_exact / sum dV_exact^2` of the volume changes from `V0`
    /// (1 for the exact flux `Phi = Q (1 - phi_b)`).
    pub ratio: f64,
    /// Largest `|V_run - V_exact|` over the run, relative to the largest `|V_exact - V0|`.
    pub max_deviation: f64,
    /// Least-squares ratio of the run's volume change to the prescribed one, `~ 1 - phi_b` (1 would mean
    /// `Phi = Q`, no compensating sink).
    pub ratio_to_prescribed: f64,
}

/// Compares the run's bubble volume `volume[i]` at `time[i]` with the exact periodic-box solution, given
/// the prescribed volume `prescribed(t)` and the box volume (all in one set of units; module docs).
pub fn compare_bubble_volume(
    time: &[f64],
    volume: &[f64],
    box_volume: f64,
    prescribed: impl Fn(f64) -> f64,
) -> Result<FluxComparison> {
    let bad = |value: String, allowed: &str| ValidateError::BadValue {
        field: "bubble_flux".into(),
        value,
        allowed: allowed.into(),
    };
    if time.len() != volume.len() || time.len() < 3 {
        return Err(bad(
            format!("{} times, {} volumes", time.len(), volume.len()),
            "at least three rows of time and volume",
        ));
    }
    let v0 = volume[0];
    if !(box_volume.is_finite() && v0 > 0.0 && box_volume > v0) {
        return Err(bad(
            format!("V0 = {v0}, V_box = {box_volume}"),
            "a bubble volume V0 > 0 below the box volume",
        ));
    }
    let (mut me, mut ee, mut mp, mut pp) = (0.0, 0.0, 0.0, 0.0);
    let (mut dev, mut amp) = (0.0f64, 0.0f64);
    for (&t, &v) in time.iter().zip(volume) {
        let vp = prescribed(t);
        let ve = periodic_bubble_volume(box_volume, v0, vp);
        let (dm, de, dp) = (v - v0, ve - v0, vp - v0);
        me += dm * de;
        ee += de * de;
        mp += dm * dp;
        pp += dp * dp;
        dev = dev.max((v - ve).abs());
        amp = amp.max(de.abs());
    }
    if !(ee > 0.0 && pp > 0.0) {
        return Err(bad(
            "no volume change".into(),
            "a run in which the prescribed volume changes",
        ));
    }
    Ok(FluxComparison {
        phi_b: v0 / box_volume,
        ratio: me / ee,
        max_deviation: dev / amp,
        ratio_to_prescribed: mp / pp,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The exact solution solves dV/dt = Q (1 - V/V_box): checked by a central difference (error
    /// O(h^2) ~ 1e-8 of the rate here).
    #[test]
    fn exact_volume_solves_the_flux_balance() {
        let (vb, v0) = (216.0, 33.5);
        let vp = |t: f64| v0 * (1.0 + 0.1 * (2.0 * std::f64::consts::PI * t).sin());
        let q =
            |t: f64| v0 * 0.1 * 2.0 * std::f64::consts::PI * (2.0 * std::f64::consts::PI * t).cos();
        let h = 1e-4;
        for t in [0.1, 0.37, 0.8] {
            let v = periodic_bubble_volume(vb, v0, vp(t));
            let rate = (periodic_bubble_volume(vb, v0, vp(t + h))
                - periodic_bubble_volume(vb, v0, vp(t - h)))
                / (2.0 * h);
            let want = q(t) * (1.0 - v / vb);
            assert!(
                (rate - want).abs() <= 1e-6 * want.abs().max(1.0),
                "{rate} vs {want}"
            );
        }
    }

    /// Data on the exact curve give ratio 1; data that follow the prescribed volume (Phi = Q) give a
    /// ratio to the exact near 1/(1 - phi_b) and a ratio to the prescribed of 1.
    #[test]
    fn comparison_tells_exact_from_uncompensated() {
        let (vb, v0) = (216.0, 33.5);
        let vp = |t: f64| v0 * (1.0 + 0.1 * (2.0 * std::f64::consts::PI * t).sin());
        let t: Vec<f64> = (0..=100).map(|i| i as f64 / 100.0).collect();
        let exact: Vec<f64> = t
            .iter()
            .map(|&s| periodic_bubble_volume(vb, v0, vp(s)))
            .collect();
        let c = compare_bubble_volume(&t, &exact, vb, vp).unwrap();
        assert!((c.ratio - 1.0).abs() < 1e-12 && c.max_deviation < 1e-12);
        // First order in (V_p - V0)/V_box = 0.1 phi_b: ratio_to_prescribed = 1 - phi_b to ~1e-2 phi_b.
        assert!((c.ratio_to_prescribed - (1.0 - c.phi_b)).abs() < 0.02 * c.phi_b);
        let naive: Vec<f64> = t.iter().map(|&s| vp(s)).collect();
        let n = compare_bubble_volume(&t, &naive, vb, vp).unwrap();
        assert!((n.ratio_to_prescribed - 1.0).abs() < 1e-12);
        assert!((n.ratio - 1.0 / (1.0 - n.phi_b)).abs() < 0.02 * n.phi_b);
    }

    #[test]
    fn too_short_or_empty_runs_are_refused() {
        let e = compare_bubble_volume(&[0.0], &[1.0], 8.0, |_| 1.0).unwrap_err();
        assert!(e.to_string().contains("at least three rows"), "{e}");
        let e = compare_bubble_volume(&[0.0, 1.0, 2.0], &[1.0; 3], 8.0, |_| 1.0).unwrap_err();
        assert!(e.to_string().contains("prescribed volume changes"), "{e}");
    }
}
