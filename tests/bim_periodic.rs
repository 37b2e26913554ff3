//! The dense solver in a triply periodic box against exact identities and published series.

// Tensor components are indexed as in the formulas.
#![allow(clippy::needless_range_loop)]

use hemobim::bim::{
    BackgroundFlow, Domain, Geometry, NearField, Object, ObjectKind, Periodic, Scene,
    SolverOptions, double_layer_identity, solve_dense,
};
use hemobim::mesh::icosphere;
use hemobim::mesh::vec3::norm;
use hemobim_fmm::PeriodicBox;
use std::f64::consts::PI;

#[test]
fn periodic_double_layer_identity_has_the_zero_mode_volume_term() {
    // With the k = 0 mode dropped, div_x T^per = -8 pi (delta - 1/V) I, so for a closed surface enclosing V_S
    // (divergence theorem, exact for the polyhedron): int T^per n dS = -8 pi (1 - V_S/V) inside and
    // +8 pi V_S/V outside. The quadrature and the tabulated remainder are held to 1e-4 (the table's
    // tolerance, relative to the kernel's size at |r| ~ L/2, times the surface area ~ 8 pi).
    let tol = 1e-4;
    let bx = PeriodicBox::new([3.0, 3.3, 3.6]).unwrap();
    let mesh = icosphere(2, 1.0).unwrap();
    let g = Geometry::new(&[&mesh]).unwrap();
    let vs = g.volumes[0];
    let v = bx.volume();
    let near = NearField::from_tolerance(tol).unwrap();
    let margin = g.faces[0].iter().map(|f| f.radius).fold(0.0, f64::max);
    let kernel = Periodic::new(bx, tol, 2.0 * margin, true).unwrap();
    let cases = [
        ([0.1, -0.2, 0.15], -8.0 * PI * (1.0 - vs / v)),
        ([1.4, 0.2, -0.1], 8.0 * PI * vs / v),
        ([-1.2, 1.5, 1.7], 8.0 * PI * vs / v),
        // The image of an inside point is inside too.
        ([0.1 + 3.0, -0.2, 0.15 - 3.6], -8.0 * PI * (1.0 - vs / v)),
    ];
    for (x0, expect) in cases {
        let m = double_layer_identity(&g, &kernel, &near, 0, x0);
        for i in 0..3 {
            for j in 0..3 {
                let e = if i == j { expect } else { 0.0 };
                assert!(
                    (m[i][j] - e).abs() < 10.0 * tol * 8.0 * PI,
                    "x0 {x0:?}: {m:?} vs {expect}"
                );
            }
        }
    }
}

/// 1/K of Hasimoto (1959) and Sangani and Acrivos (1982) for a simple cubic array, c = phi^(1/3).
fn inverse_k(phi: f64) -> f64 {
    let c = phi.cbrt();
    1.0 - 1.7601 * c + c.powi(3) - 1.5593 * c.powi(6) + 3.9799 * c.powi(8) - 3.0734 * c.powi(10)
}

#[test]
fn simple_cubic_array_drag_matches_the_dilute_series() {
    // A rigid sphere (prescribed velocity U, unknown traction) in a cube of side L, phi = (4/3) pi a^3/L^3,
    // with <u> = 0: the frame in which the box average of the velocity of fluid and spheres is zero.
    // Drag F = 6 pi mu a K U. Level 3 (642 vertices) has a free-space drag error of 0.14 % (second order,
    // see bim_free_space); the series is accurate to ~1e-4 for phi <= 0.1 (Sangani and Acrivos 1982,
    // tabulated values); together well inside the 1 % acceptance.
    let a = 1.0;
    let mu = 1.0;
    let u = [0.0, 0.0, 1.0];
    let mesh = icosphere(3, a).unwrap();
    for phi in [0.001, 0.02, 0.1] {
        let l = (4.0 * PI / (3.0 * phi)).cbrt() * a;
        let scene = Scene {
            objects: vec![Object {
                mesh: &mesh,
                kind: ObjectKind::Wall {
                    velocity: vec![u; mesh.vertices.len()],
                },
                traction_jump: vec![],
            }],
            viscosity: mu,
            background: BackgroundFlow::None,
            domain: Domain::Periodic {
                bx: PeriodicBox::cube(l).unwrap(),
                mean_velocity: [0.0; 3],
            },
        };
        let o = SolverOptions {
            tolerance: 1e-4,
            ..Default::default()
        };
        let sol = solve_dense(&scene, &o).unwrap();
        let g = Geometry::new(&[&mesh]).unwrap();
        let f = g.integral(0, &sol.traction_jump[0]);
        let k = -f[2] / (6.0 * PI * mu * a * u[2]);
        let expect = 1.0 / inverse_k(phi);
        let err = (k - expect).abs() / expect;
        eprintln!(
            "phi {phi}: K = {k:.5} vs series {expect:.5}, relative error {err:.2e}, lateral {:.1e}, {} iterations",
            norm([f[0], f[1], 0.0]),
            sol.gmres.as_ref().map_or(0, |r| r.iterations)
        );
        assert!(err < 0.01, "phi {phi}: K {k} vs {expect}");
    }
}

#[test]
fn bubble_pair_fluxes_are_the_prescribed_ones() {
    // Two bubbles with Q and -Q in a periodic box (fluxes summing to zero, seed section 3.2). Taking the flux
    // of the bubble rows of eq. (3.5) gives Phi_k + 2 phi_k (Phi_1 + Phi_2) = Q_k, hence Phi_k = Q_k exactly
    // in the continuum. The discrete flux functional sees the polyhedron (3.8 % low at level 2 for an
    // isolated bubble, second order, bim_free_space), so 5 % bounds it; the fluxes of the two bubbles cancel
    // (Phi_1 + Phi_2 = 0 follows from summing the two relations) to the GMRES tolerance. Net fluxes:
    // tests/bim_bubble.rs.
    let r = 0.6;
    let q = 0.25;
    let a = icosphere(2, r).unwrap();
    let mut b = icosphere(2, r).unwrap();
    for v in &mut b.vertices {
        v[0] += 1.5;
        v[1] += 0.3;
    }
    let zero = vec![[0.0; 3]; a.vertices.len()];
    let bx = PeriodicBox::new([3.0, 2.6, 2.8]).unwrap();
    let scene = Scene {
        objects: vec![
            Object {
                mesh: &a,
                kind: ObjectKind::Bubble { flux: q },
                traction_jump: zero.clone(),
            },
            Object {
                mesh: &b,
                kind: ObjectKind::Bubble { flux: -q },
                traction_jump: zero.clone(),
            },
        ],
        viscosity: 1.0,
        background: BackgroundFlow::None,
        domain: Domain::Periodic {
            bx,
            mean_velocity: [0.0; 3],
        },
    };
    let o = SolverOptions {
        tolerance: 1e-4,
        ..Default::default()
    };
    let sol = solve_dense(&scene, &o).unwrap();
    let g = Geometry::new(&[&a, &b]).unwrap();
    let mut all = sol.velocity[0].clone();
    all.extend_from_slice(&sol.velocity[1]);
    let (f0, f1) = (g.flux(0, &all), g.flux(1, &all));
    eprintln!("fluxes {f0} {f1} vs {q} {}", -q);
    assert!(
        (f0 - q).abs() < 0.05 * q && (f1 + q).abs() < 0.05 * q,
        "{f0} {f1}"
    );
    assert!((f0 + f1).abs() < 10.0 * o.tolerance * q, "{f0} {f1}");
}

/// Pressure-driven flow in the rectangle |y| < a, |z| < b (series solution, e.g. White, Viscous Fluid Flow,
/// eq. 3-48), up to the factor 16 a^2 G/(mu pi^3): sum over odd n.
fn duct_profile(a: f64, b: f64, y: f64, z: f64) -> f64 {
    let mut s = 0.0;
    for i in 0..200 {
        let n = (2 * i + 1) as f64;
        let sign = if i % 2 == 0 { 1.0 } else { -1.0 };
        let k = n * PI / (2.0 * a);
        // cosh(k z)/cosh(k b) without overflow.
        let ratio =
            ((k * (z.abs() - b)).exp() + (-k * (z.abs() + b)).exp()) / (1.0 + (-2.0 * k * b).exp());
        s += sign * (1.0 - ratio) * (k * y).cos() / n.powi(3);
    }
    s
}

#[test]
fn empty_periodic_channel_has_the_duct_profile() {
    // A duct of width 1 and height 0.8 along x, periodic with the box in x, driven by a mean flow. The walls
    // (no-slip, unknown traction) separate the inside from the fluid outside the duct, which the same
    // mean pressure gradient also drives; the inside profile is the duct series times a constant, so the
    // test compares u(y, z)/u(0, 0) with the series at interior points. Error budget: linear elements with
    // h = 1/16 (O(h^2) ~ 4e-3 on the traction, far less on the velocity away from the wall, where the
    // single layer smooths it) and quadrature 1e-4: within the 1 % acceptance. Velocities at points 0.02
    // from the wall must vanish to the same relative accuracy as the no-slip condition is imposed.
    use hemobim::mesh::channel;
    let (w, h) = (1.0, 0.8);
    let mesh = channel(1.0, w, h, [0.0, 0.0], 1.0 / 16.0).unwrap();
    let bx = PeriodicBox::new([1.0, 2.0, 1.8]).unwrap();
    let scene = Scene {
        objects: vec![Object {
            mesh: &mesh,
            kind: ObjectKind::Wall {
                velocity: vec![[0.0; 3]; mesh.vertices.len()],
            },
            traction_jump: vec![],
        }],
        viscosity: 1.0,
        background: BackgroundFlow::None,
        domain: Domain::Periodic {
            bx,
            mean_velocity: [1.0, 0.0, 0.0],
        },
    };
    let tol = 1e-4;
    let o = SolverOptions {
        tolerance: tol,
        ..Default::default()
    };
    let sol = solve_dense(&scene, &o).unwrap();
    let g = Geometry::new(&[&mesh]).unwrap();
    let margin = g.faces[0].iter().map(|f| f.radius).fold(0.0, f64::max);
    let kernel = Periodic::new(bx, tol, 2.0 * margin, false).unwrap();
    let pts = [
        [0.5, 0.0, 0.0],
        [0.3, 0.25, 0.1],
        [0.7, -0.3, -0.2],
        [0.1, 0.4, 0.3],
        [0.5, -0.1, 0.35],
        [0.5, 0.48, 0.0],
        [0.5, 0.0, -0.38],
    ];
    let u = hemobim::bim::velocity_at_points(&scene, &g, &kernel, &sol, &pts, tol).unwrap();
    let c = u[0][0];
    let p0 = duct_profile(0.5 * w, 0.5 * h, 0.0, 0.0);
    for (p, v) in pts.iter().zip(&u) {
        let expect = duct_profile(0.5 * w, 0.5 * h, p[1], p[2]) / p0;
        let got = v[0] / c;
        eprintln!(
            "point {p:?}: u/u0 = {got:.5} vs {expect:.5}; transverse {:.1e} {:.1e}",
            v[1] / c,
            v[2] / c
        );
        assert!(
            (got - expect).abs() < 0.01,
            "point {p:?}: {got} vs {expect}"
        );
        assert!(v[1].abs() < 0.01 * c && v[2].abs() < 0.01 * c);
    }
}
