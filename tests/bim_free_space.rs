//! Free-space boundary integral solver against exact Stokes solutions.
//!
//! Discretisation error model: vertices on the sphere, flat triangles and linear elements give errors of
//! O(h^2) in the integrated quantities (drag, mean velocity), with h ~ 2^-level. The quadrature is requested at
//! a tolerance far below that, so the measured errors are the discretisation's.

use hemobim::bim::{
    BackgroundFlow, DenseSolver, FreeSpace, Geometry, NearField, Object, ObjectKind, Scene, SolvePath, SolverOptions,
    double_layer_identity, solve_dense, velocity_at_points,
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
fn sphere_drag(level: u32) -> (f64, usize) {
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
    };
    let sol = solve_dense(&scene, &opts(1e-6)).unwrap();
    let g = Geometry::new(&[&mesh]).unwrap();
    let f = g.integral(0, &sol.traction_jump[0]);
    // Force of the fluid on the sphere is +int Delta f (Delta f = sigma_out . n here); Stokes: -6 pi mu a U.
    let exact = scale(u, -6.0 * PI * mu * a);
    let err = norm([f[0] - exact[0], f[1] - exact[1], f[2] - exact[2]]) / norm(exact);
    (err, sol.gmres.unwrap().iterations)
}

#[test]
fn rigid_sphere_drag_converges_to_stokes_law() {
    let mut errs = Vec::new();
    for level in 1..=4 {
        let (e, it) = sphere_drag(level);
        eprintln!("level {level}: relative drag error {e:.3e}, {it} GMRES iterations");
        errs.push(e);
    }
    let order: Vec<f64> = errs.windows(2).map(|w| (w[0] / w[1]).log2()).collect();
    eprintln!("observed orders {order:?}");
    // Acceptance: within 1 % at level 4.
    assert!(errs[3] < 0.01, "level 4 drag error {}", errs[3]);
    // Second order in h ~ 2^-level: the last observed order is close to 2.
    assert!(order[2] > 1.7, "order {order:?}");
}
