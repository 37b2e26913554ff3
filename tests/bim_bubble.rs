//! Bubbles with a net volume flux in the periodic box: eq. (3.5) with the compensating sink (module docs of
//! `hemobim::bim::periodic`, "A net flux"), held to mass conservation, to the periodic Laplace point source
//! and to the Dense backend.

// Tensor components are indexed as in the formulas.
#![allow(clippy::needless_range_loop)]

use hemobim::bim::laplace::PeriodicLaplace;
use hemobim::bim::system::{NetFlux, sink_velocity_at_points};
use hemobim::bim::{
    BackgroundFlow, DenseSolver, Domain, FastSolver, Geometry, NearField, Object, ObjectKind,
    PointwisePeriodic, Scene, Solution, SolverOptions, velocity_at_points,
};
use hemobim::mesh::{TriMesh, discocyte, icosphere};
use hemobim_fmm::PeriodicBox;
use std::f64::consts::PI;

fn shifted(mut m: TriMesh, c: [f64; 3]) -> TriMesh {
    for v in &mut m.vertices {
        for d in 0..3 {
            v[d] += c[d];
        }
    }
    m
}

/// A bubble of strength `q` without membrane force. A uniform Laplace pressure `2 gamma/R` would drive no
/// flow in the continuum (`N n = 0`), but its discretised single layer adds an O(h^2) velocity of size
/// `gamma/mu`, which would hide the flux (`Q/(4 pi R^2)`) behind the mesh error; `Delta f` enters the sink
/// terms nowhere, so the flux tests take none. [`bubble_with_tension`] has one.
fn bubble(mesh: &TriMesh, q: f64) -> Object<'_> {
    Object {
        mesh,
        kind: ObjectKind::Bubble { flux: q },
        traction_jump: vec![[0.0; 3]; mesh.vertices.len()],
    }
}

/// A bubble of strength `q` with surface tension `gamma`: `Delta f = 2 gamma n/R` (Young-Laplace, radius
/// `r`).
fn bubble_with_tension(mesh: &TriMesh, q: f64, gamma: f64, r: f64) -> Object<'_> {
    Object {
        mesh,
        kind: ObjectKind::Bubble { flux: q },
        traction_jump: vertex_normals(mesh)
            .iter()
            .map(|n| n.map(|c| 2.0 * gamma * c / r))
            .collect(),
    }
}

fn periodic(objects: Vec<Object<'_>>, bx: PeriodicBox) -> Scene<'_> {
    Scene {
        objects,
        viscosity: 1.0,
        background: BackgroundFlow::None,
        domain: Domain::Periodic {
            bx,
            mean_velocity: [0.0; 3],
        },
    }
}

/// Outward unit normal at each vertex (area-weighted mean of the face normals).
fn vertex_normals(m: &TriMesh) -> Vec<[f64; 3]> {
    let mut n = vec![[0.0; 3]; m.vertices.len()];
    for t in &m.faces {
        let [a, b, c] = [m.vertices[t[0]], m.vertices[t[1]], m.vertices[t[2]]];
        let e1 = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
        let e2 = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
        let cr = [
            e1[1] * e2[2] - e1[2] * e2[1],
            e1[2] * e2[0] - e1[0] * e2[2],
            e1[0] * e2[1] - e1[1] * e2[0],
        ];
        for &i in t {
            for d in 0..3 {
                n[i][d] += cr[d];
            }
        }
    }
    n.iter()
        .map(|v| {
            let l = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            v.map(|c| c / l)
        })
        .collect()
}

/// The velocity of all objects in the global numbering of `g`.
fn all_velocity(sol: &Solution) -> Vec<[f64; 3]> {
    sol.velocity.iter().flatten().copied().collect()
}

fn norm(a: [f64; 3]) -> f64 {
    (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt()
}

fn opts(tolerance: f64) -> SolverOptions {
    SolverOptions {
        tolerance,
        ..Default::default()
    }
}

/// Box side of a cube in which a sphere of radius `r` has volume fraction `phi`.
fn cube_side(r: f64, phi: f64) -> f64 {
    (4.0 * PI * r.powi(3) / (3.0 * phi)).cbrt()
}

/// Relative error of the surface average of u.n on a single bubble of radius 1 with flux Q at level
/// `level` in a cube with phi_b = 0.05, against Q (1 - phi_b)/(4 pi R^2) of the sphere, for the Dense (or
/// Fast) backend, with surface tension `gamma`; also returns the solution and geometry.
fn single_bubble(
    level: u32,
    fast: bool,
    tol: f64,
    gamma: f64,
) -> (f64, Solution, Geometry, PeriodicBox) {
    let (r, q, phi) = (1.0, 0.3, 0.05);
    let bx = PeriodicBox::cube(cube_side(r, phi)).unwrap();
    let mesh = shifted(icosphere(level, r).unwrap(), [0.4, -0.3, 0.2]);
    let scene = periodic(vec![bubble_with_tension(&mesh, q, gamma, r)], bx);
    let o = opts(tol);
    let t = std::time::Instant::now();
    let sol = if fast {
        FastSolver::new(&scene, &o)
            .unwrap()
            .solve(&scene, &o)
            .unwrap()
    } else {
        DenseSolver::new(&scene, &o)
            .unwrap()
            .solve(&scene, &o)
            .unwrap()
    };
    let g = Geometry::new(&[&mesh]).unwrap();
    let u = all_velocity(&sol);
    let average = g.flux(0, &u) / g.areas[0];
    let exact = q * (1.0 - phi) / (4.0 * PI * r * r);
    let err = (average - exact).abs() / exact;
    eprintln!(
        "level {level} {}: <u.n> = {average:.6e}, exact {exact:.6e}, rel. error {err:.3e}; GMRES {:?} it.; {:.1} s (not a benchmark)",
        if fast { "Fast" } else { "Dense" },
        sol.gmres.as_ref().map(|r| r.iterations),
        t.elapsed().as_secs_f64()
    );
    (err, sol, g, bx)
}

#[test]
fn single_bubble_surface_average_of_u_n_is_q_one_minus_phi() {
    // Mass conservation with the sink s = Q/V over fluid and bubble: the bubble's volume flux is
    // Q (1 - phi_b), so the surface average of u.n is Q (1 - phi_b)/(4 pi R^2). The continuum system has
    // this flux exactly (module docs: the flux balance of the bubble row); the discrete flux functional and
    // area see the polyhedron, an O(h^2) error. So the error must fall by about 4 per level (asserted > 3,
    // allowing for the quadrature at tolerance 1e-4 and the non-asymptotic level 2) and be within the
    // acceptance's 0.5 % at level 3 already. Without the sink term the flux would be Q/(1 + 2 phi_b), 14 %
    // away (and 5 % for the point source with sink over the box only): the test discriminates. Level 4 is
    // the next test.
    let errs: Vec<f64> = (2..=3)
        .map(|l| single_bubble(l, false, 1e-4, 0.0).0)
        .collect();
    eprintln!(
        "error trend: {:.3e} {:.3e}; ratio {:.2}",
        errs[0],
        errs[1],
        errs[0] / errs[1]
    );
    assert!(errs[1] < 5e-3, "level 3: {:.3e}", errs[1]);
    assert!(errs[0] / errs[1] > 3.0, "{errs:?}");
}

#[test]
fn single_bubble_surface_average_at_level_4() {
    // The acceptance of issue 5 at level 4 (2562 vertices, the Dense backend): within 0.5 %. The O(h^2)
    // trend of the previous test puts it near a quarter of the level-3 error.
    let (err, ..) = single_bubble(4, false, 1e-4, 0.0);
    assert!(err < 5e-3, "level 4: {err:.3e}");
}

#[test]
fn single_bubble_fast_backend_matches_the_flux_and_dense() {
    // The sink term goes through the backend's own double layer, so the Fast backend gets it too. With a
    // surface tension (gamma = 0.1, Laplace pressure 0.2) at level 2, Fast and Dense agree to 10 times the
    // requested tolerance 1e-4 (the criterion for two-cell scenes), velocity and surface average.
    let tol = 1e-4;
    let level = 2;
    let (ef, sf, _, _) = single_bubble(level, true, tol, 0.1);
    let (ed, sd, _, _) = single_bubble(level, false, tol, 0.1);
    let (uf, ud) = (all_velocity(&sf), all_velocity(&sd));
    let num: f64 = uf
        .iter()
        .zip(&ud)
        .map(|(a, b)| norm([a[0] - b[0], a[1] - b[1], a[2] - b[2]]).powi(2))
        .sum();
    let den: f64 = ud.iter().map(|b| norm(*b).powi(2)).sum();
    let diff = (num / den).sqrt();
    eprintln!("level {level}: Fast vs Dense velocity {diff:.2e}");
    assert!(diff < 10.0 * tol, "level {level}: {diff:.2e}");
    assert!((ef - ed).abs() < 10.0 * tol, "level {level}: {ef} vs {ed}");
}

#[test]
fn single_bubble_flow_decays_as_a_periodic_point_source() {
    // In a cube, the flow of a spherical bubble of strength Q is the periodic point source Q grad G(x - c)
    // (the potential flow of lap G = delta - 1/V): it has the flux Q (1 - phi_b) through the bubble, and on
    // the sphere its stress is normal up to the cubic harmonic of G_reg (the Hessian of G_reg at 0 is
    // -I/(3V) in a cube), which leaves a correction of relative size phi^(5/3) ~ 7e-3 at phi = 0.05. The
    // discretisation at level 3 adds the O(h^2) error of the surface velocity, pointwise ~1-2 % (the 0.36 %
    // of the previous test is that of the mean), and a uniform offset of the same order from the box mean
    // of the discrete velocity. So |u - Q grad G| <= 3 % of the free-space size Q/(4 pi r^2), r the
    // minimum-image distance, from r = 1.5 R to 0.45 L.
    let level = 3;
    let tol = 1e-4;
    let (_, sol, g, bx) = single_bubble(level, false, tol, 0.0);
    let q = 0.3;
    let c = g.centroid(0);
    let l = bx.lengths[0];
    let lap = PeriodicLaplace::new(bx).unwrap();
    let mut points = Vec::new();
    let dirs = [
        [1.0, 0.0, 0.0],
        [0.0, -1.0, 0.0],
        [0.6, 0.0, 0.8],
        [-0.48, 0.6, 0.64],
        [0.577, 0.577, 0.577],
    ];
    for dir in dirs {
        for r in [1.5, 2.0, 0.45 * l] {
            points.push([c[0] + r * dir[0], c[1] + r * dir[1], c[2] + r * dir[2]]);
        }
    }
    let scene_mesh = shifted(icosphere(level, 1.0).unwrap(), [0.4, -0.3, 0.2]);
    let scene = periodic(vec![bubble(&scene_mesh, q)], bx);
    let kernel = PointwisePeriodic::new(bx).unwrap();
    let u = velocity_at_points(&scene, &g, &kernel, &sol, &points, tol).unwrap();
    let exact = lap.point_source_velocity(&[(c, q)], &points);
    for ((p, u), e) in points.iter().zip(&u).zip(&exact) {
        let r = norm(bx.min_image([p[0] - c[0], p[1] - c[1], p[2] - c[2]]));
        let size = q / (4.0 * PI * r * r);
        let err = norm([u[0] - e[0], u[1] - e[1], u[2] - e[2]]) / size;
        eprintln!("r = {r:.2}: u = {u:?}, Q grad G = {e:?}, error {err:.2e} of Q/(4 pi r^2)");
        assert!(err < 0.03, "at {p:?}: {u:?} vs {e:?}");
    }
}

#[test]
fn sink_velocity_of_spheres_equals_point_sources_at_their_centres() {
    // E(x0) = (s/(24 pi)) sum_q K_q(x - c_q)(x0) in the fluid is -(s/(8 pi)) sum_q int_{O_q} P^per dV; for a
    // ball that is s V_q grad G(x0 - c_q) (Newton's theorem for 1/r, the mean-value property for the
    // harmonic grad G_reg). The icosphere polyhedron has icosahedral symmetry, so its first non-zero
    // multipole beyond the monopole is of degree 6, ~ (a/d)^6 (1 - V_h/V_ball) at distance d: < 1e-5 at the
    // test points, all beyond 1.4 radii (close to the surface the polyhedron's shape shows: 5e-4 at 0.04
    // from it).
    // The quadrature is at tolerance 1e-6 with the pointwise lattice sums (~1e-13). So E matches s V_h grad G to 1e-4 of its size: a check of the
    // identity int_O P dV = -(1/3) [K (x - c) + 8 pi chi (x0 - c)], periodic 1/V terms included.
    let bx = PeriodicBox::new([4.0, 3.6, 4.4]).unwrap();
    let a = shifted(icosphere(3, 0.8).unwrap(), [0.3, 0.2, -0.1]);
    let b = shifted(icosphere(3, 0.6).unwrap(), [2.2, -1.3, 1.5]);
    let scene = periodic(vec![bubble(&a, 0.7), bubble(&b, -0.2)], bx);
    let g = Geometry::new(&[&a, &b]).unwrap();
    let flux = NetFlux::new(&scene, &g);
    let s = 0.5 / bx.volume();
    assert!((flux.sink - s).abs() < 1e-15, "{flux:?}");
    let tol = 1e-6;
    let near = NearField::from_tolerance(tol).unwrap();
    let kernel = PointwisePeriodic::new(bx).unwrap();
    let points = vec![
        [1.5, 0.1, 0.0],
        [-1.5, -1.7, 0.2],
        [2.0, 0.6, 2.1],
        [0.3, 0.2, 1.6],
        [3.4, -1.2, 1.4],
    ];
    let e = sink_velocity_at_points(&scene, &g, &kernel, &near, &points);
    let lap = PeriodicLaplace::new(bx).unwrap();
    let sources = [
        (g.centroid(0), s * g.volumes[0]),
        (g.centroid(1), s * g.volumes[1]),
    ];
    for p in &points {
        for (c, _) in &sources {
            let d = norm(bx.min_image([p[0] - c[0], p[1] - c[1], p[2] - c[2]]));
            assert!(d > 1.4 * 0.8, "test point {p:?} too close to a sphere");
        }
    }
    let exact = lap.point_source_velocity(&sources, &points);
    let size = exact.iter().map(|v| norm(*v)).fold(0.0, f64::max);
    for ((p, e), x) in points.iter().zip(&e).zip(&exact) {
        let err = norm([e[0] - x[0], e[1] - x[1], e[2] - x[2]]) / size;
        eprintln!("{p:?}: E = {e:?}, point sources {x:?}, error {err:.2e}");
        assert!(err < 1e-4, "{p:?}: {e:?} vs {x:?}");
    }
}

#[test]
fn two_bubbles_with_unequal_fluxes_share_the_sink() {
    // Q_1 = 0.5, Q_2 = -0.2 (net 0.3): s = 0.3/V and Phi_k = Q_k - s V_k (mass balance
    // Phi_1 + Phi_2 = s (V - V_1 - V_2)). Each bubble's flux carries the O(h^2) error of the discrete flux
    // functional, relative to the total flux scale |Q_1| + |Q_2| (3.8 % at level 2, ~1 % at level 3),
    // so 2 % at level 3 bounds it.
    let bx = PeriodicBox::new([3.6, 3.2, 3.4]).unwrap();
    let a = shifted(icosphere(3, 0.7).unwrap(), [0.0, 0.0, 0.0]);
    let b = shifted(icosphere(3, 0.5).unwrap(), [1.7, 0.4, -0.6]);
    let (q1, q2) = (0.5, -0.2);
    let scene = periodic(vec![bubble(&a, q1), bubble(&b, q2)], bx);
    let o = opts(1e-4);
    let sol = DenseSolver::new(&scene, &o)
        .unwrap()
        .solve(&scene, &o)
        .unwrap();
    let g = Geometry::new(&[&a, &b]).unwrap();
    let u = all_velocity(&sol);
    let s = (q1 + q2) / bx.volume();
    let expect = [q1 - s * g.volumes[0], q2 - s * g.volumes[1]];
    let scale = q1.abs() + q2.abs();
    for k in 0..2 {
        let phi = g.flux(k, &u);
        let err = (phi - expect[k]).abs() / scale;
        eprintln!(
            "bubble {k}: flux {phi:.6e}, expected {:.6e}, error {err:.2e}",
            expect[k]
        );
        assert!(err < 0.02, "bubble {k}: {phi} vs {}", expect[k]);
    }
}

#[test]
fn bubble_with_net_flux_beside_an_rbc() {
    // A bubble of strength Q beside an RBC (lambda = 5, no membrane force): the sink covers fluid and bubble,
    // s = Q/(V - V_rbc), the bubble's flux is Q - s V_b and the RBC's flux is zero (incompressible). The RBC
    // row's flux balance reads Phi_rbc ~ phi_rbc (s |Omega| - Phi_b); without the sink term Phi_rbc would be
    // -phi_rbc Phi_b, 3 % of Q here. Level 3: the flux functionals carry ~1 % of Q (O(h^2)); the RBC's net
    // flux is a difference of in- and outflow of ~0.1 Q each, so 2e-3 Q bounds it. Fast and Dense agree to 10
    // times the tolerance 1e-4 (checked at level 2, where the Dense solve is cheap).
    let bx = PeriodicBox::new([3.4, 3.2, 3.6]).unwrap();
    for level in [2, 3] {
        let rbc = discocyte(level, 0.9).unwrap();
        let b = shifted(icosphere(level, 0.45).unwrap(), [1.5, 0.2, 0.1]);
        let q = 0.25;
        let scene = periodic(
            vec![
                Object {
                    mesh: &rbc,
                    kind: ObjectKind::Capsule {
                        viscosity_ratio: 5.0,
                    },
                    traction_jump: vec![[0.0; 3]; rbc.vertices.len()],
                },
                bubble(&b, q),
            ],
            bx,
        );
        let o = opts(1e-4);
        let sol = DenseSolver::new(&scene, &o)
            .unwrap()
            .solve(&scene, &o)
            .unwrap();
        let g = Geometry::new(&[&rbc, &b]).unwrap();
        let u = all_velocity(&sol);
        let s = q / (bx.volume() - g.volumes[0]);
        let flux = NetFlux::new(&scene, &g);
        assert!((flux.sink - s).abs() < 1e-14 * s, "{flux:?}");
        let (f_rbc, f_b) = (g.flux(0, &u), g.flux(1, &u));
        let expect = q - s * g.volumes[1];
        eprintln!(
            "level {level}: RBC flux {f_rbc:.3e} ({:.2e} Q), bubble flux {f_b:.6e} vs {expect:.6e} ({:.2e} Q)",
            f_rbc / q,
            (f_b - expect) / q
        );
        if level == 3 {
            assert!(f_rbc.abs() < 2e-3 * q, "RBC flux {f_rbc}");
            assert!(
                (f_b - expect).abs() < 0.02 * q,
                "bubble flux {f_b} vs {expect}"
            );
        } else {
            let fast = FastSolver::new(&scene, &o)
                .unwrap()
                .solve(&scene, &o)
                .unwrap();
            let uf = all_velocity(&fast);
            let num: f64 = uf
                .iter()
                .zip(&u)
                .map(|(a, b)| norm([a[0] - b[0], a[1] - b[1], a[2] - b[2]]).powi(2))
                .sum();
            let den: f64 = u.iter().map(|b| norm(*b).powi(2)).sum();
            let diff = (num / den).sqrt();
            eprintln!("level {level}: Fast vs Dense velocity {diff:.2e}");
            assert!(diff < 10.0 * o.tolerance, "{diff:.2e}");
        }
    }
}

#[test]
fn net_flux_with_an_open_wall_is_refused() {
    // The sink of a net flux lives in the fluid and the bubbles; beyond an open (channel) wall there is
    // neither, so the scene is refused with the reason and the wall's index.
    use hemobim::mesh::channel;
    let bx = PeriodicBox::new([2.0, 2.4, 2.4]).unwrap();
    let wall = channel(2.0, 1.6, 1.6, [0.0, 0.0], 0.25).unwrap();
    let b = shifted(icosphere(2, 0.3).unwrap(), [1.0, 0.0, 0.0]);
    let scene = periodic(
        vec![
            bubble(&b, 0.1),
            Object {
                mesh: &wall,
                kind: ObjectKind::Wall {
                    velocity: vec![[0.0; 3]; wall.vertices.len()],
                },
                traction_jump: vec![],
            },
        ],
        bx,
    );
    let err = DenseSolver::new(&scene, &opts(1e-4))
        .err()
        .expect("refused")
        .to_string();
    assert!(
        err.contains("summing to") && err.contains("open wall 1"),
        "{err}"
    );
}
