//! Free-space boundary integral solver against exact Stokes solutions.
//!
//! Discretisation error model: vertices on the sphere, flat triangles and linear elements give errors of
//! O(h^2) in the integrated quantities (drag, mean velocity), with h ~ 2^-level. The quadrature is requested at
//! a tolerance far below that, so the measured errors are the discretisation's.

// Tensor components are indexed as in the formulas.
#![allow(clippy::needless_range_loop)]

use hemobim::bim::{
    BackgroundFlow, DenseSolver, Domain, FreeSpace, Geometry, NearField, Object, ObjectKind, Scene,
    SolvePath, SolverOptions, double_layer_identity, solve_dense, velocity_at_points,
};
use hemobim::mesh::icosphere;
use hemobim::mesh::vec3::{dot, norm, scale};
use std::f64::consts::PI;

fn opts(tol: f64) -> SolverOptions {
    SolverOptions {
        tolerance: tol,
        ..Default::default()
    }
}

/// Drag on a rigid sphere of radius a translating at U: F = 6 pi mu a U (Stokes). The object is a wall-like
/// closed surface with prescribed velocity and unknown traction; the force on the fluid is -int Delta f.
/// Returns the relative drag error, the mean edge length h of the mesh and the GMRES iteration count.
fn sphere_drag(level: u32) -> (f64, f64, usize) {
    let a = 1.3;
    let mu = 0.7;
    let u = [0.4, -0.2, 0.1];
    let mesh = icosphere(level, a).unwrap();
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
        domain: Domain::FreeSpace,
    };
    let sol = solve_dense(&scene, &opts(1e-6)).unwrap();
    let g = Geometry::new(&[&mesh]).unwrap();
    let f = g.integral(0, &sol.traction_jump[0]);
    // Force of the fluid on the sphere is +int Delta f (Delta f = sigma_out . n here); Stokes: -6 pi mu a U.
    let exact = scale(u, -6.0 * PI * mu * a);
    let err = norm([f[0] - exact[0], f[1] - exact[1], f[2] - exact[2]]) / norm(exact);
    (err, mean_edge_length(&mesh), sol.gmres.unwrap().iterations)
}

/// Mean edge length of a closed triangle mesh (each edge counted once per adjacent face; on a closed mesh
/// every edge has two faces, so this is the plain mean).
fn mean_edge_length(mesh: &hemobim::mesh::TriMesh) -> f64 {
    let mut sum = 0.0;
    for t in &mesh.faces {
        for k in 0..3 {
            let p = mesh.vertices[t[k]];
            let q = mesh.vertices[t[(k + 1) % 3]];
            sum += norm([p[0] - q[0], p[1] - q[1], p[2] - q[2]]);
        }
    }
    sum / (3 * mesh.faces.len()) as f64
}

/// Least-squares slope of log y against log x.
fn log_log_slope(x: &[f64], y: &[f64]) -> f64 {
    let lx: Vec<f64> = x.iter().map(|v| v.ln()).collect();
    let ly: Vec<f64> = y.iter().map(|v| v.ln()).collect();
    let n = lx.len() as f64;
    let mx = lx.iter().sum::<f64>() / n;
    let my = ly.iter().sum::<f64>() / n;
    let sxy: f64 = lx.iter().zip(&ly).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = lx.iter().map(|a| (a - mx) * (a - mx)).sum();
    sxy / sxx
}

#[test]
fn rigid_sphere_drag_converges_to_stokes_law() {
    let mut errs = Vec::new();
    let mut hs = Vec::new();
    for level in 1..=4 {
        let (e, h, it) = sphere_drag(level);
        eprintln!("level {level}: h {h:.4e}, relative drag error {e:.3e}, {it} GMRES iterations");
        errs.push(e);
        hs.push(h);
    }
    let order = log_log_slope(&hs, &errs);
    eprintln!("convergence order (least-squares slope over levels 1-4) {order:.3}");
    // Acceptance: within 1 % at level 4.
    assert!(errs[3] < 0.01, "level 4 drag error {}", errs[3]);
    // Linear elements on flat triangles with vertices on the sphere: the drag error is C h^2 + O(h^3)
    // (geometry and density both second order). At level 1 (h = 0.58 a) the O(h^3) term is not yet
    // negligible against C h^2: it shifts the fitted slope by about (h1/a) * (ratio of the constants), a few
    // tenths at most, and the quadrature error (requested at 1e-6, below the level-4 error 3.5e-4) adds
    // nothing visible. Hence order 2 +- 0.2.
    assert!(
        (order - 2.0).abs() < 0.2,
        "convergence order {order}, expected 2 +- 0.2"
    );
}

/// Traction jump of a drop sedimenting under a net force F on the fluid: Delta f = -(3/(4 pi a^3)) (F . x) n
/// (the hydrostatic jump of a density difference; int Delta f dS = -F by the divergence theorem; the
/// surface-tension part 2 gamma n/a exerts no flow on a sphere and is left out).
fn drop_traction(mesh: &hemobim::mesh::TriMesh, a: f64, force: [f64; 3]) -> Vec<[f64; 3]> {
    mesh.vertices
        .iter()
        .map(|&x| scale(x, -3.0 / (4.0 * PI * a.powi(3)) * dot(force, x) / norm(x)))
        .collect()
}

#[test]
fn drop_translates_at_hadamard_rybczynski_speed() {
    // U = F (1 + lambda)/(2 pi mu a (2 + 3 lambda)). The drop's velocity is its volume-centroid velocity
    // (1/V) oint x (u . n) dS, second order in h like the drag; acceptance is 1 % at level 4.
    let a = 1.0;
    let mu = 1.0;
    let force = [0.0, 0.0, 1.0];
    let mesh = icosphere(4, a).unwrap();
    let dfj = drop_traction(&mesh, a, force);
    let scene_for = |lambda: f64| Scene {
        objects: vec![Object {
            mesh: &mesh,
            kind: ObjectKind::Capsule {
                viscosity_ratio: lambda,
            },
            traction_jump: dfj.clone(),
        }],
        viscosity: mu,
        background: BackgroundFlow::None,
        domain: Domain::FreeSpace,
    };
    let o = opts(1e-5);
    let solver = DenseSolver::new(&scene_for(0.1), &o).unwrap();
    let g = &solver.geometry;
    for lambda in [0.1, 1.0, 10.0] {
        let scene = scene_for(lambda);
        let sol = solver.solve(&scene, &o).unwrap();
        if lambda == 1.0 {
            assert_eq!(sol.path, SolvePath::Explicit);
        }
        // Centroid velocity: sum over triangles of A_T n_T . u_mid x_mid, linear elements at the centroid.
        let u = &sol.velocity[0];
        let mut uc = [0.0; 3];
        for f in &g.faces[0] {
            let [i, j, k] = f.vertices;
            let um = scale(
                [
                    u[i][0] + u[j][0] + u[k][0],
                    u[i][1] + u[j][1] + u[k][1],
                    u[i][2] + u[j][2] + u[k][2],
                ],
                1.0 / 3.0,
            );
            let un = dot(um, f.normal) * f.area;
            for d in 0..3 {
                uc[d] += un * f.centroid[d];
            }
        }
        let uc = scale(uc, 1.0 / g.volumes[0]);
        let exact = (1.0 + lambda) / (2.0 * PI * mu * a * (2.0 + 3.0 * lambda));
        let err = (uc[2] - exact).abs() / exact;
        eprintln!(
            "lambda {lambda}: U = {:.6} vs {exact:.6}, relative error {err:.2e}, {:?}",
            uc[2],
            sol.gmres.map(|r| r.iterations)
        );
        assert!(err < 0.01, "lambda {lambda}: error {err}");
        assert!(uc[0].abs() < 1e-3 * exact && uc[1].abs() < 1e-3 * exact);
    }
}

#[test]
fn double_layer_identity_holds_off_and_on_the_surface() {
    // For any closed polyhedral surface, int T_ijk(x - x0) n_k dS = -8 pi delta_ij for x0 inside and 0 outside
    // (divergence theorem, div_x T = -8 pi delta(x - x0) I): exact, so the quadrature must reach its tolerance,
    // also for points 1 % of a radius from the surface. On the surface the principal value is -4 pi delta_ij
    // for a smooth surface; at a polyhedron's vertex it differs by O(h^2).
    let tol = 1e-6;
    let near = NearField::from_tolerance(tol).unwrap();
    let mesh = icosphere(2, 1.0).unwrap();
    let g = Geometry::new(&[&mesh]).unwrap();
    let off = [0.013, -0.021, 0.007];
    let check = |x0: [f64; 3], expect: f64| {
        let m = double_layer_identity(&g, &FreeSpace, &near, 0, x0);
        for i in 0..3 {
            for j in 0..3 {
                let e = if i == j { expect } else { 0.0 };
                // Per-triangle relative tolerance times the sum of |contributions| (~ 8 pi): 10 tol 8 pi.
                assert!(
                    (m[i][j] - e).abs() < 10.0 * tol * 8.0 * PI,
                    "x0 {x0:?}: {m:?}"
                );
            }
        }
    };
    check(off, -8.0 * PI);
    // Points near a face centre (inside and outside), 1 % of the radius away.
    let f = &g.faces[0][7];
    check(
        scale(f.centroid, 0.99 / norm(f.centroid) * norm(f.centroid)),
        -8.0 * PI,
    );
    check(
        hemobim::mesh::vec3::add_scaled(f.centroid, 0.01, f.normal),
        0.0,
    );
    check([2.0, 0.5, -0.3], 0.0);
    // On the surface: -4 pi + O(h^2), measured over levels.
    let mut errs = Vec::new();
    for level in 1..=4 {
        let mesh = icosphere(level, 1.0).unwrap();
        let g = Geometry::new(&[&mesh]).unwrap();
        let m = double_layer_identity(&g, &FreeSpace, &near, 0, mesh.vertices[5]);
        let mut e: f64 = 0.0;
        for i in 0..3 {
            for j in 0..3 {
                let ex = if i == j { -4.0 * PI } else { 0.0 };
                e = e.max((m[i][j] - ex).abs() / (4.0 * PI));
            }
        }
        errs.push(e);
    }
    let orders: Vec<f64> = errs.windows(2).map(|w| (w[0] / w[1]).log2()).collect();
    eprintln!("on-surface PV errors {errs:?}, orders {orders:?}");
    // The triangles touching x0 are flat and contribute nothing, while the smooth surface's cap of size h
    // contributes O(kappa h): first order. (With the singularity subtracted, this is multiplied by
    // u(x) - u(x0) = O(h), so the discrete double layer stays second order.)
    assert!(orders.iter().all(|o| *o > 0.9), "{orders:?}");
    assert!(errs[3] < 0.08, "{errs:?}");
}

#[test]
fn rigid_motions_are_eigenfunctions_of_the_double_layer() {
    // K[U + Omega x x] = -4 pi (U + Omega x x0) on the surface: translation by the singularity subtraction,
    // rotation because (Omega x r) . r = 0 makes T (Omega x r) vanish pointwise and linear elements interpolate
    // a rigid motion exactly. So the assembled matrix reproduces it to round-off (1e-12 relative to 4 pi |u|).
    // Off the surface the same motion gives -8 pi u(x0) inside and 0 outside, to the quadrature tolerance.
    use hemobim::bim::LayerOperator;
    let tol = 1e-6;
    let mesh = icosphere(2, 0.8).unwrap();
    let g = Geometry::new(&[&mesh]).unwrap();
    let near = NearField::from_tolerance(tol).unwrap();
    let dense = hemobim::bim::Dense::assemble(&g, &FreeSpace, &near, &[true]).unwrap();
    let t = [0.3, -0.5, 0.2];
    let w = [0.7, 0.1, -0.4];
    let rigid = |x: [f64; 3]| hemobim::mesh::vec3::add(t, hemobim::mesh::vec3::cross(w, x));
    let u: Vec<[f64; 3]> = mesh.vertices.iter().map(|&x| rigid(x)).collect();
    let mut out = vec![[0.0; 3]; u.len()];
    dense.double_layer(&u, &[1.0], &mut out);
    let mut err: f64 = 0.0;
    for (o, ui) in out.iter().zip(&u) {
        for d in 0..3 {
            err = err.max((o[d] + 4.0 * PI * ui[d]).abs());
        }
    }
    assert!(err < 1e-12 * 4.0 * PI, "max deviation {err}");
    let f = vec![[0.0; 3]; u.len()];
    for (x0, factor) in [
        ([0.1, 0.05, -0.2], -8.0 * PI),
        ([0.0, 0.0, 0.81], 0.0),
        ([1.5, 0.2, 0.0], 0.0),
    ] {
        let (_, dl) = hemobim::bim::layers_at(&g, &FreeSpace, &near, 0, &f, Some(&u), x0);
        let ex = scale(rigid(x0), factor);
        for d in 0..3 {
            assert!(
                (dl[d] - ex[d]).abs() < 10.0 * tol * 8.0 * PI * norm(rigid(x0)).max(1.0),
                "x0 {x0:?}: {dl:?} vs {ex:?}"
            );
        }
    }
}

#[test]
fn bubble_with_prescribed_flux_is_a_point_source() {
    // A spherical bubble of radius R with flux Q and uniform pressure jump: u = Q r_hat/(4 pi r^2) outside,
    // Q/(4 pi R^2) n on the surface. Surface values carry the O(h^2) discretisation error (level 3: h^2 ~ 1e-2,
    // measured ~1e-3); the flow at r = 2R, 3R must decay like a point source.
    let r = 0.9;
    let q = 0.37;
    let mesh = icosphere(3, r).unwrap();
    let g = Geometry::new(&[&mesh]).unwrap();
    // A uniform normal traction jump (surface tension, gas pressure) exerts no flow on a sphere; on the
    // polyhedron with linearly interpolated vertex normals it would leave an O(h^2) flow scaled by the
    // (large) pressure, so the jump is left at zero.
    let dfj = vec![[0.0; 3]; mesh.vertices.len()];
    let scene = Scene {
        objects: vec![Object {
            mesh: &mesh,
            kind: ObjectKind::Bubble { flux: q },
            traction_jump: dfj,
        }],
        viscosity: 1.0,
        background: BackgroundFlow::None,
        domain: Domain::FreeSpace,
    };
    let o = opts(1e-6);
    let sol = solve_dense(&scene, &o).unwrap();
    let un = q / (4.0 * PI * r * r);
    let flux = g.flux(0, &sol.velocity[0]);
    // The polyhedron's flux functional sees its own area (below 4 pi R^2 by O(h^2)): at level 1 the flux is
    // 15 % low and the error falls by 4 per level (measured), so 1.5 % bounds it at level 3.
    eprintln!("bubble flux {flux} vs {q}");
    assert!((flux - q).abs() < 0.015 * q, "flux {flux} vs {q}");
    // The vertex values of u . n are far more accurate: second order with a small constant (6e-4 at level 3).
    let mean_un: f64 = sol.velocity[0]
        .iter()
        .zip(&mesh.vertices)
        .map(|(u, x)| dot(*u, *x) / norm(*x))
        .sum::<f64>()
        / mesh.vertices.len() as f64;
    assert!(
        (mean_un - un).abs() < 2e-3 * un,
        "mean u.n {mean_un} vs {un}"
    );
    for (x, u) in mesh.vertices.iter().zip(&sol.velocity[0]) {
        let n = scale(*x, 1.0 / norm(*x));
        let e = norm([u[0] - un * n[0], u[1] - un * n[1], u[2] - un * n[2]]);
        assert!(e < 0.01 * un, "vertex {x:?}: {u:?}");
    }
    let pts = [
        [2.0 * r, 0.0, 0.0],
        [0.0, -3.0 * r, 0.0],
        [1.1 * r, 1.1 * r, 1.1 * r],
    ];
    let v = velocity_at_points(&scene, &g, &FreeSpace, &sol, &pts, 1e-6).unwrap();
    for (p, u) in pts.iter().zip(&v) {
        let d = norm(*p);
        let ex = scale(*p, q / (4.0 * PI * d.powi(3)));
        let e = norm([u[0] - ex[0], u[1] - ex[1], u[2] - ex[2]]) / norm(ex);
        assert!(e < 0.01, "point {p:?}: {u:?} vs {ex:?}");
    }
}
