//! Stability limits: the real stability intervals of the methods, and the constants of the mode analysis.

use std::convert::Infallible;
use std::f64::consts::PI;

use hemobim::mesh::icosphere;
use hemobim::scene::integrate::{Method, rk_step};
use hemobim::scene::stability::{
    StabilityConstants, VERTEX_MOBILITY, bending_time_step, combined_time_step, contact_time_step,
    shear_time_step, shortest_edge, tension_time_step,
};

/// The stability function `R(z)` of a method: one step of size 1 on `y' = z y` from `y = 1`, through the
/// same tableau code that advances a scene.
fn stability_function(method: Method, z: f64) -> f64 {
    let mut f = |_t: f64, y: &Vec<f64>| Ok::<_, Infallible>(vec![z * y[0]]);
    rk_step(method, 0.0, &vec![1.0], 1.0, None, &mut f)
        .unwrap()
        .y[0]
}

/// `|R(z)| <= 1` on `[-beta, 0]` (sampled finely) and `|R| > 1` just beyond: the stated intervals are the
/// true ones of the tableaus to 1e-6 relative.
#[test]
fn real_stability_intervals_match_the_tableaus() {
    for method in Method::ALL {
        let beta = method.real_stability_interval();
        for i in 0..=2000 {
            let z = -beta * i as f64 / 2000.0;
            let r = stability_function(method, z).abs();
            assert!(r <= 1.0 + 1e-12, "{method}: |R({z})| = {r}");
        }
        let r = stability_function(method, -beta * (1.0 + 1e-6)).abs();
        assert!(r > 1.0, "{method}: |R| = {r} just beyond -beta = {}", -beta);
    }
}

/// The constants follow from `omega(pi/h) dt <= beta` with
/// `omega = (kappa_B k^3 + gamma k)/(2 mu (1 + lambda))` and the in-plane rate `2 kappa_S k/(2 mu (1 +
/// lambda))`: at the limit, `omega dt` equals `s beta` for each law.
#[test]
fn limits_put_the_fastest_mode_at_the_edge_of_the_stability_interval() {
    let (mu, h, kappa_b, kappa_s, gamma) = (1.3, 0.07, 0.02, 0.5, 0.8);
    for method in Method::ALL {
        for lambda in [0.0, 1.0, 5.0] {
            let s = 0.5;
            let c = StabilityConstants::from_mode_analysis(method, lambda, s).unwrap();
            let k = PI / h;
            let beta = method.real_stability_interval();
            let m = 2.0 * mu * (1.0 + lambda);
            let dt = bending_time_step(c.bending, mu, h, kappa_b).unwrap();
            assert!((kappa_b * k.powi(3) / m * dt - s * beta).abs() < 1e-12);
            let dt = shear_time_step(c.shear, mu, h, kappa_s).unwrap();
            assert!((2.0 * kappa_s * k / m * dt - s * beta).abs() < 1e-12);
            let dt = tension_time_step(c.tension, mu, h, gamma).unwrap();
            assert!((gamma * k / m * dt - s * beta).abs() < 1e-12);
        }
    }
    // Euler, lambda = 1, s = 1: c_B = 8/pi^3, c_S = 4/pi, c_T = 8/pi.
    let c = StabilityConstants::from_mode_analysis(Method::Euler, 1.0, 1.0).unwrap();
    assert!((c.bending - 8.0 / PI.powi(3)).abs() < 1e-15);
    assert!((c.shear - 4.0 / PI).abs() < 1e-15);
    assert!((c.tension - 8.0 / PI).abs() < 1e-15);
}

#[test]
fn combined_limits_add_rates_and_bad_input_is_named() {
    let dt = combined_time_step(&[2.0, 2.0, f64::INFINITY]).unwrap();
    assert!((dt - 1.0).abs() < 1e-15);
    assert_eq!(combined_time_step(&[]).unwrap(), f64::INFINITY);
    assert!(combined_time_step(&[1.0, 0.0]).is_err());
    let e = bending_time_step(0.2, 1.0, 0.1, -1.0).unwrap_err();
    assert!(e.to_string().contains("kappa_B"), "{e}");
    let e = shear_time_step(0.2, 0.0, 0.1, 1.0).unwrap_err();
    assert!(e.to_string().contains("mu"), "{e}");
    let e = StabilityConstants::from_mode_analysis(Method::Rk4, 1.0, 1.5).unwrap_err();
    assert!(e.to_string().contains("safety"), "{e}");
    // The shortest edge of an icosphere is positive and below the mean edge.
    let m = icosphere(3, 1.0).unwrap();
    let h = shortest_edge(&m).unwrap();
    let mean = m.edge_lengths().iter().sum::<f64>() / m.edge_lengths().len() as f64;
    assert!(h > 0.0 && h < mean);
}

/// The contact limit is `s beta mu h/(2 m phi'')` with the flat-patch vertex mobility `m = 1/(4 sqrt 3)`,
/// infinite without stiffness, and a negative stiffness is refused.
#[test]
fn contact_limit_follows_the_vertex_mobility() {
    assert!((VERTEX_MOBILITY - 1.0 / (4.0 * 3f64.sqrt())).abs() < 1e-15);
    let dt = contact_time_step(Method::Heun, 0.5, 2.0, 0.1, 30.0).unwrap();
    let expected = 0.5 * 2.0 * 2.0 * 0.1 / (2.0 * VERTEX_MOBILITY * 30.0);
    assert!(
        (dt - expected).abs() < 1e-15 * expected,
        "{dt} vs {expected}"
    );
    assert_eq!(
        contact_time_step(Method::Euler, 0.5, 1.0, 0.1, 0.0).unwrap(),
        f64::INFINITY
    );
    assert!(contact_time_step(Method::Euler, 0.5, 1.0, 0.1, -1.0).is_err());
}
