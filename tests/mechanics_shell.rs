//! Bubble shells: Marmottant regimes and radii, Young-Laplace force density on spheres, FD gradient of the
//! quasi-static shell, shell viscosity, bad input.

mod mechanics_common;

use std::f64::consts::PI;

use hemobim::mechanics::shell::{
    BubbleShell, MarmottantShell, ShellRegime, TensionLaw, area_radius,
};
use hemobim::mechanics::{ForceLaw, MechanicsError};
use hemobim::mesh::{TriMesh, icosphere};
use mechanics_common::{fd_relative_error, net_force_and_torque, random_deformation, rng};

/// A typical lipid shell (Marmottant 2005, SonoVue fit): R_b = 2.5 um, chi = 0.55 N/m, sigma_water = 0.072 N/m;
/// lengths here in micrometres, so tensions in N/m and force densities in N/m/um.
fn shell() -> MarmottantShell {
    MarmottantShell::new(2.5, 0.55, 0.072).unwrap()
}

/// A level-`level` icosphere scaled so that its discrete area is that of a sphere of radius `r`.
fn sphere_with_area_radius(level: u32, r: f64) -> TriMesh {
    let m = icosphere(level, 1.0).unwrap();
    let s = r / area_radius(m.area());
    TriMesh::new(
        m.vertices
            .iter()
            .map(|x| [s * x[0], s * x[1], s * x[2]])
            .collect(),
        m.faces,
    )
}

#[test]
fn marmottant_regimes_at_the_right_radii() {
    let m = shell();
    let (rb, chi, sw) = (2.5, 0.55, 0.072);
    let rr = rb * (1.0f64 + sw / chi).sqrt();
    assert!((m.rupture_radius() - rr).abs() < 1e-15 * rr);
    // Buckled up to R_b, elastic chi (R^2/R_b^2 - 1) between, sigma_water from R_r on; continuous at both ends.
    for &(r, regime, sigma) in &[
        (0.5 * rb, ShellRegime::Buckled, 0.0),
        (rb * (1.0 - 1e-9), ShellRegime::Buckled, 0.0),
        (rb, ShellRegime::Buckled, 0.0),
        (
            rb * (1.0 + 1e-3),
            ShellRegime::Elastic,
            chi * ((1.0f64 + 1e-3).powi(2) - 1.0),
        ),
        (
            0.5 * (rb + rr),
            ShellRegime::Elastic,
            chi * ((0.5 * (rb + rr) / rb).powi(2) - 1.0),
        ),
        (
            rr * (1.0 - 1e-9),
            ShellRegime::Elastic,
            chi * ((rr * (1.0 - 1e-9) / rb).powi(2) - 1.0),
        ),
        (rr, ShellRegime::Ruptured, sw),
        (2.0 * rr, ShellRegime::Ruptured, sw),
    ] {
        assert_eq!(m.regime(r), regime, "R = {r}");
        assert!(
            (m.tension(r) - sigma).abs() <= 1e-13 * sw,
            "R = {r}: {} vs {sigma}",
            m.tension(r)
        );
    }
    // The same on meshes whose area radius is R: the interface reports the regime and tension.
    let b = BubbleShell::new(TensionLaw::Marmottant(m), 0.0).unwrap();
    for &(r, regime) in &[
        (0.9 * rb, ShellRegime::Buckled),
        (1.01 * rb, ShellRegime::Elastic),
        (1.1 * rr, ShellRegime::Ruptured),
    ] {
        let out = b.evaluate(&sphere_with_area_radius(3, r), 0.0).unwrap();
        assert!((out.radius - r).abs() < 1e-13 * r);
        assert_eq!(out.regime, Some(regime));
        assert!((out.tension - m.tension(r)).abs() <= 1e-12 * sw);
    }
}

/// On a sphere, Delta f = (2 sigma / R) n. Checks against independent truth:
/// (1) exact normal part: for vertices on a sphere of radius R, x_i . (x_i - x_j) = |x_i - x_j|^2 / 2, so the
///     normal part of the cotangent formula is sum_j (cot a + cot b) |x_i - x_j|^2 / (4 R) = 2 A_i^Voronoi / R
///     (Meyer et al. 2003, eq. for the Voronoi area). Icospheres have no obtuse triangles, so the mixed area is
///     the Voronoi area and Delta f . x/|x| = 2 sigma/R holds at every vertex to round-off. The cotangent sum
///     cancels terms of size ~ (R/h)^2 times the result, so round-off is ~ (R/h)^2 eps (~1e-13 at level 5);
///     asserted: 100 (R/h)^2 eps.
/// (2) the tangential part is the discretisation error of the cotangent mean-curvature normal. Pointwise it
///     converges only at first order on meshes with irregular vertex valences (Xu 2004, Comput. Aided Geom.
///     Des. 21, 767; the icosphere has valence-5 vertices and non-uniform triangles), so the maximum must fall
///     by about 2 per level (asserted: by more than 1.8) and the RMS at least as fast (asserted: 1.8).
/// (3) the reported H = |2 H n| / 2 then satisfies |H R - 1| <= max tangential part (as |K| = sqrt(f_n^2 + t^2)).
#[test]
fn force_density_on_a_sphere_is_two_sigma_over_r() {
    let m = shell();
    let b = BubbleShell::new(TensionLaw::Marmottant(m), 0.0).unwrap();
    let (mut previous, mut previous_rms) = (f64::INFINITY, f64::INFINITY);
    for level in 2..=5 {
        let r_v = 2.6;
        let mesh = icosphere(level, r_v).unwrap();
        let out = b.evaluate(&mesh, 0.0).unwrap();
        let sigma = out.tension;
        assert!(out.regime == Some(ShellRegime::Elastic) && sigma > 0.0);
        let expected = 2.0 * sigma / r_v;
        let (mut normal_err, mut tangential, mut rms) = (0.0f64, 0.0f64, 0.0f64);
        for (x, df) in mesh.vertices.iter().zip(&out.traction_jump) {
            let r = (x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt();
            let n = [x[0] / r, x[1] / r, x[2] / r];
            let fn_ = df[0] * n[0] + df[1] * n[1] + df[2] * n[2];
            normal_err = normal_err.max((fn_ - expected).abs() / expected);
            let t = [df[0] - fn_ * n[0], df[1] - fn_ * n[1], df[2] - fn_ * n[2]];
            let tn = (t[0] * t[0] + t[1] * t[1] + t[2] * t[2]).sqrt() / expected;
            tangential = tangential.max(tn);
            rms += tn * tn;
        }
        let rms = (rms / mesh.vertices.len() as f64).sqrt();
        println!(
            "level {level}: max normal error {normal_err:.2e}, max tangential / (2 sigma/R) {tangential:.3e}, rms {rms:.3e}"
        );
        let h = mesh.edge_lengths().iter().sum::<f64>() / mesh.edge_lengths().len() as f64;
        assert!(normal_err < 100.0 * (r_v / h).powi(2) * f64::EPSILON);
        assert!(
            tangential < previous / 1.8 && rms < previous_rms / 1.8,
            "tangential error must converge"
        );
        previous = tangential;
        previous_rms = rms;
        assert!(
            out.mean_curvature
                .iter()
                .all(|h| (h * r_v - 1.0).abs() <= tangential + 1e-12)
        );
        let (f, t) = net_force_and_torque(&mesh, &out.force.nodal);
        assert!(f < 1e-12 && t < 1e-12);
    }
}

/// The quasi-static shell is the exact gradient of its surface energy E(A). FD step and tolerance as in
/// the elastic tests (energy ~ 1, lengths ~ 1: error ~ 1e-10 of the force scale, bound 1e-6).
#[test]
fn shell_force_is_minus_energy_gradient() {
    let m = MarmottantShell::new(1.0, 0.5, 0.072).unwrap();
    for (seed, radius) in [(1u64, 1.05), (2, 1.2)] {
        let b = BubbleShell::new(TensionLaw::Marmottant(m), 0.0).unwrap();
        let mesh = random_deformation(
            &sphere_with_area_radius(2, radius),
            &mut rng(seed),
            0.02,
            0.01,
        );
        let out = b.forces(&mesh).unwrap();
        let err = fd_relative_error(&mesh, &out.nodal, 1e-5, |x| {
            b.forces(x).unwrap().energy.unwrap()
        });
        let r = area_radius(mesh.area());
        println!(
            "R = {r:.4} ({:?}): FD relative error {err:.2e}",
            m.regime(r)
        );
        assert!(err < 1e-6);
        let (f, t) = net_force_and_torque(&mesh, &out.nodal);
        assert!(f < 1e-11 && t < 1e-11);
    }
    let clean = BubbleShell::new(TensionLaw::Constant(0.072), 0.0).unwrap();
    let mesh = random_deformation(&icosphere(2, 1.0).unwrap(), &mut rng(5), 0.1, 0.01);
    let out = clean.forces(&mesh).unwrap();
    let err = fd_relative_error(&mesh, &out.nodal, 1e-5, |x| {
        clean.forces(x).unwrap().energy.unwrap()
    });
    assert!(err < 1e-6, "{err}");
}

/// Shell viscosity adds the isotropic tension kappa_s A'/A: for a sphere of radius R growing at R', the
/// normal force density gains 4 kappa_s R'/R^2 (Marmottant 2005), i.e. with A'/A = 2 R'/R.
#[test]
fn shell_viscosity_adds_the_dilatational_term() {
    let m = shell();
    let kappa = 3e-9; // kg/s, order of Marmottant's fits (with um units only the ratio below matters)
    let elastic = BubbleShell::new(TensionLaw::Marmottant(m), 0.0).unwrap();
    let viscous = BubbleShell::new(TensionLaw::Marmottant(m), kappa).unwrap();
    let r = 2.6;
    let mesh = sphere_with_area_radius(4, r);
    let r_dot = 0.7;
    let area_rate = 8.0 * PI * r * r_dot;
    let e = elastic.evaluate(&mesh, area_rate).unwrap();
    let v = viscous.evaluate(&mesh, area_rate).unwrap();
    assert!((v.viscous_tension - 2.0 * kappa * r_dot / r).abs() < 1e-14 * kappa);
    assert!(v.force.energy.is_none() && e.force.energy.is_some());
    // Delta f scales with the total tension: (sigma + kappa A'/A) / sigma, vertex by vertex.
    let ratio = (e.tension + v.viscous_tension) / e.tension;
    for (a, b) in e.traction_jump.iter().zip(&v.traction_jump) {
        for k in 0..3 {
            assert!((b[k] - ratio * a[k]).abs() <= 1e-12 * a[k].abs().max(1e-300) + 1e-18);
        }
    }
    // The viscous pressure jump 2 sigma_v/R equals 4 kappa R'/R^2.
    assert!((2.0 * v.viscous_tension / r - 4.0 * kappa * r_dot / (r * r)).abs() < 1e-14 * kappa);
    let err = viscous.forces(&mesh).unwrap_err();
    assert!(err.to_string().contains("kappa_s"), "{err}");
}

#[test]
fn bad_shell_input_is_rejected() {
    for v in [0.0, -1.0, f64::NAN] {
        assert!(
            MarmottantShell::new(v, 0.5, 0.07)
                .unwrap_err()
                .to_string()
                .contains("R_b")
        );
        assert!(
            MarmottantShell::new(1.0, v, 0.07)
                .unwrap_err()
                .to_string()
                .contains("chi")
        );
        assert!(
            MarmottantShell::new(1.0, 0.5, v)
                .unwrap_err()
                .to_string()
                .contains("sigma_water")
        );
    }
    assert!(matches!(
        BubbleShell::new(TensionLaw::Constant(-1.0), 0.0),
        Err(MechanicsError::InvalidParameter { .. })
    ));
    assert!(BubbleShell::new(TensionLaw::Constant(0.07), -1.0).is_err());
    let b = BubbleShell::new(TensionLaw::Constant(0.07), 1.0).unwrap();
    assert!(b.evaluate(&icosphere(1, 1.0).unwrap(), f64::NAN).is_err());
    let mut nan = icosphere(1, 1.0).unwrap();
    nan.vertices[3][2] = f64::INFINITY;
    assert!(matches!(
        b.evaluate(&nan, 0.0),
        Err(MechanicsError::NonFiniteVertex { vertex: 3, .. })
    ));
}
