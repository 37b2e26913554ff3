//! Evans-Fung discocyte acceptance: area and volume of the level-5 mesh against an independent quadrature of
//! the surface-of-revolution integrals of the profile in formulas.md, and mesh quality near the rim.

use std::f64::consts::PI;

use hemobim::mesh::discocyte;

const C0: f64 = 0.207161;
const C1: f64 = 2.002558;
const C2: f64 = -1.122762;

/// Gauss-Legendre nodes and weights on [-1, 1] by Newton's method on P_n (Golub-Welsch-free, independent of
/// the library).
fn gauss_legendre(n: usize) -> Vec<(f64, f64)> {
    (0..n)
        .map(|i| {
            let mut x = (PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
            let mut dp = 0.0;
            for _ in 0..100 {
                let (mut p0, mut p1) = (1.0, x);
                for k in 2..=n {
                    let p2 = ((2 * k - 1) as f64 * x * p1 - (k - 1) as f64 * p0) / k as f64;
                    p0 = p1;
                    p1 = p2;
                }
                dp = n as f64 * (x * p1 - p0) / (x * x - 1.0);
                let dx = p1 / dp;
                x -= dx;
                if dx.abs() < 1e-16 {
                    break;
                }
            }
            (x, 2.0 / ((1.0 - x * x) * dp * dp))
        })
        .collect()
}

/// `int_a^b f` by composite Gauss-Legendre (`panels` panels of `rule`).
fn integrate(f: impl Fn(f64) -> f64, a: f64, b: f64, panels: usize, rule: &[(f64, f64)]) -> f64 {
    let h = (b - a) / panels as f64;
    (0..panels)
        .map(|p| {
            let m = a + (p as f64 + 0.5) * h;
            rule.iter()
                .map(|&(x, w)| w * f(m + 0.5 * h * x))
                .sum::<f64>()
                * 0.5
                * h
        })
        .sum()
}

/// Area and volume of the Evans-Fung cell of radius `r`, with `rho = R sin t` removing the square-root
/// singularity at the rim (t in [0, pi/2]): z(t) = (R/2) cos t P(sin^2 t) for the upper half, so
/// `A = 2 int 2 pi rho sqrt(rho_t^2 + z_t^2) dt` and `V = 2 int 2 pi rho z rho_t dt` (two halves).
/// z_t is differentiated by hand here, not taken from the library.
fn reference_area_volume(r: f64, panels: usize) -> (f64, f64) {
    let rule = gauss_legendre(20);
    let rho = |t: f64| r * t.sin();
    let rho_t = |t: f64| r * t.cos();
    let z = |t: f64| {
        let s2 = t.sin().powi(2);
        0.5 * r * t.cos() * (C0 + C1 * s2 + C2 * s2 * s2)
    };
    let z_t = |t: f64| {
        let (s, c) = t.sin_cos();
        let s2 = s * s;
        let p = C0 + C1 * s2 + C2 * s2 * s2;
        let dp_ds2 = C1 + 2.0 * C2 * s2;
        0.5 * r * (-s * p + c * dp_ds2 * 2.0 * s * c)
    };
    let area = integrate(
        |t| 4.0 * PI * rho(t) * (rho_t(t).powi(2) + z_t(t).powi(2)).sqrt(),
        0.0,
        PI / 2.0,
        panels,
        &rule,
    );
    let volume = integrate(
        |t| 4.0 * PI * rho(t) * z(t) * rho_t(t),
        0.0,
        PI / 2.0,
        panels,
        &rule,
    );
    (area, volume)
}

#[test]
fn quadrature_is_converged_and_matches_published_cell_size() {
    // The integrands are analytic on [0, pi/2]: 8 and 16 panels of 20-point Gauss agree to round-off.
    let (a1, v1) = reference_area_volume(1.0, 8);
    let (a2, v2) = reference_area_volume(1.0, 16);
    assert!((a1 - a2).abs() < 1e-13 && (v1 - v2).abs() < 1e-13);
    // Evans and Fung (1972): R = 3.91 um gives A ~ 135 um^2 and V ~ 94 um^3 (quoted to 2-3 digits).
    let (a, v) = reference_area_volume(3.91, 16);
    assert!((a - 135.0).abs() < 1.0, "area {a}");
    assert!((v - 94.0).abs() < 1.0, "volume {v}");
}

#[test]
fn level5_area_and_volume_match_quadrature() {
    // Vertices lie on the exact surface, so the flat-triangle errors are O(h^2) with h ~ 0.03 R at level 5:
    // chords cut inside where the surface is convex, so the inscribed polyhedron's area and volume are
    // biased low. The level 4 errors (2.0e-3 area, 3.9e-3 volume) divided by the ratio 4 of an O(h^2)
    // method predict about 5e-4 and 1e-3 at level 5 (measured: 5.1e-4 and 9.7e-4), under the 1e-3 the
    // acceptance asks for. Any size: check two radii (the result scales as R^2, R^3).
    for r in [1.0, 3.91] {
        let m = discocyte(5, r).unwrap();
        let (a, v) = reference_area_volume(r, 16);
        let ea = (m.area() - a).abs() / a;
        let ev = (m.volume() - v).abs() / v;
        eprintln!(
            "discocyte R = {r} level 5: area rel. error {ea:.3e}, volume rel. error {ev:.3e}"
        );
        assert!(ea < 1e-3, "area {} vs {a}", m.area());
        assert!(ev < 1e-3, "volume {} vs {v}", m.volume());
    }
}

#[test]
fn errors_converge_at_second_order() {
    // Error ratio between levels 4 and 5 (h halves) should be about 4 for an O(h^2) method.
    let (a, v) = reference_area_volume(1.0, 16);
    let e = |level| {
        let m = discocyte(level, 1.0).unwrap();
        ((m.area() - a).abs() / a, (m.volume() - v).abs() / v)
    };
    let (a4, v4) = e(4);
    let (a5, v5) = e(5);
    let (ra, rv) = (a4 / a5, v4 / v5);
    eprintln!("discocyte error ratio level 4 -> 5: area {ra:.3}, volume {rv:.3}");
    // Allow the pre-asymptotic range 3.5 .. 4.5 (order 1.8 .. 2.2).
    assert!((3.5..4.5).contains(&ra) && (3.5..4.5).contains(&rv));
}

#[test]
fn quality_near_the_rim_is_reasonable() {
    for level in 2..=5 {
        let m = discocyte(level, 3.91).unwrap();
        let q = m.quality();
        eprintln!("discocyte level {level}: {q}");
        // The polar map is conformal up to 66 degrees of polar angle and stretches the rim rows by at most
        // 1/0.65: angles stay within about 46..85 degrees at every level.
        assert!(q.min_angle_deg > 40.0 && q.max_angle_deg < 95.0, "{q}");
        m.check_nondegenerate(1e-3).unwrap();
    }
}

#[test]
fn bad_input_names_the_parameter() {
    let e = discocyte(3, -1.0).unwrap_err().to_string();
    assert!(e.contains("radius") && e.contains("-1"), "{e}");
    let e = discocyte(9, 1.0).unwrap_err().to_string();
    assert!(e.contains("level") && e.contains('9'), "{e}");
}

#[test]
fn vertices_lie_on_the_exact_surface_with_icosphere_connectivity() {
    // |z| against the closed form z(rho) of formulas.md at every vertex. Near the rim z = (R/2) sqrt(1 - q^2)
    // P(q^2) has an infinite slope in q = rho/R, so a rounding of q by eps moves it by ~R sqrt(eps) = 1.5e-8 R:
    // allow 1e-7 R.
    let r = 3.91;
    for level in 0..=5 {
        let m = discocyte(level, r).unwrap();
        assert_eq!(m.faces, hemobim::mesh::icosphere(level, 1.0).unwrap().faces);
        for v in &m.vertices {
            let q = ((v[0] * v[0] + v[1] * v[1]).sqrt() / r).min(1.0);
            let z = 0.5 * r * (1.0 - q * q).sqrt() * (C0 + C1 * q * q + C2 * q.powi(4));
            assert!(
                (v[2].abs() - z).abs() < 1e-7 * r,
                "level {level}: vertex {v:?} is {} off the surface",
                (v[2].abs() - z).abs()
            );
        }
    }
}
