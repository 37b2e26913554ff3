//! ALE meshes of elastic membranes (module `hemobim::scene::mesh_motion`): vertices that move with the
//! normal velocity plus a tangential relaxation carry their material points `X_v` on the stress-free
//! surface, `dX_v/dt = G (w_v - u_v)`.
//!
//! Independent truth: a stress-free capsule in solid-body rotation `u = Omega x x` stays stress-free and its
//! vertices stay where they are (`u.n = 0` on the sphere), so the material point under a fixed vertex is the
//! analytic back-rotation `X_v(t) = Rot(-Omega t) x_v`. The projection onto the analytic stress-free
//! surfaces is checked against the surfaces' equations, and the scene options against what they allow.

use std::convert::Infallible;
use std::path::Path;

use hemobim::config::parse_scene;
use hemobim::mechanics::ForceLaw;
use hemobim::mechanics::elastic::{ElasticMembrane, ReferenceElastic};
use hemobim::mesh::discocyte::{C0, C1, C2};
use hemobim::mesh::transform::rotation_from_axis_angle;
use hemobim::mesh::vec3::{cross, norm, sub};
use hemobim::mesh::{TriMesh, discocyte, icosphere};
use hemobim::scene::SceneState;
use hemobim::scene::integrate::{Method, rk_step};
use hemobim::scene::mesh_motion::{
    ReferenceSurface, SurfaceShape, normal_relaxed_velocity, one_rings, reference_velocity,
};
use hemobim::scene::stability::shortest_edge;

const IDENTITY: [[f64; 3]; 3] = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];

fn apply(r: [[f64; 3]; 3], x: [f64; 3]) -> [f64; 3] {
    [0, 1, 2].map(|i| r[i][0] * x[0] + r[i][1] * x[1] + r[i][2] * x[2])
}

/// The result of [`rotate`].
struct Rotated {
    /// Max over vertices of `|X_v - P(Rot(-theta) x_v)|` (`P` the projection onto the sphere).
    err: f64,
    /// Elastic energy against the tracked reference, `W/(G_s A)` (dimensionless).
    strain_energy: f64,
    /// The same against the initial mesh as reference (what material-point bookkeeping would give).
    frozen_energy: f64,
    /// The largest vertex displacement.
    moved: f64,
    /// The shortest edge.
    h: f64,
}

/// A sphere of radius 2 at `level` in solid-body rotation `u = Omega x x` by `theta = |Omega| t = 1` rad,
/// integrated by RK2 (Heun) in `steps` steps with the vertex velocity `w` the tangential relaxation of
/// rate `c |Omega|` and the reference points `dX/dt = G (w - u)`.
fn rotate(level: u32, steps: usize, c: f64) -> Rotated {
    let radius = 2.0;
    let omega = [0.3, -0.2, 1.0];
    let w = norm(omega);
    let mesh0 = icosphere(level, radius).unwrap();
    let faces = mesh0.faces.clone();
    let rings = one_rings(mesh0.vertices.len(), &faces);
    let surface = ReferenceSurface {
        shape: SurfaceShape::Ellipsoid {
            semi_axes: [radius; 3],
        },
        rotation: IDENTITY,
        position: [0.0; 3],
        scale: 1.0,
    };
    let project = |r: &[[f64; 3]]| -> Vec<[f64; 3]> {
        r.iter().map(|p| surface.project(*p).unwrap()).collect()
    };
    let mut velocity = |_t: f64, y: &SceneState| -> Result<SceneState, Infallible> {
        let mesh = TriMesh::new(y.objects[0].clone(), faces.clone());
        let fluid: Vec<[f64; 3]> = mesh.vertices.iter().map(|x| cross(omega, *x)).collect();
        // The tangential relaxation only: the exact normal velocity u.n of a rigid rotation is 0 on the
        // sphere (the run's (u.n_h) n_h with discrete normals n_h is an O(h^2) error of the normal
        // velocity, not of the reference tracking tested here).
        let zero = vec![[0.0; 3]; fluid.len()];
        let wv = normal_relaxed_velocity(&mesh, &zero, &rings, c * w);
        let refs = project(&y.references[0]);
        let dx = reference_velocity(&mesh, &refs, &rings, &wv, &fluid);
        Ok(SceneState {
            objects: vec![wv],
            references: vec![dx],
            scalars: vec![],
        })
    };
    let mut y = SceneState {
        objects: vec![mesh0.vertices.clone()],
        references: vec![project(&mesh0.vertices)],
        scalars: vec![],
    };
    let t_end = 1.0 / w;
    let dt = t_end / steps as f64;
    for n in 0..steps {
        y = rk_step(Method::Heun, n as f64 * dt, &y, dt, None, &mut velocity)
            .unwrap()
            .y;
        y.references[0] = project(&y.references[0]);
        // The relaxation moves the vertices along the polyhedron, off the sphere by O(h^2): back onto it.
        y.objects[0] = project(&y.objects[0]);
    }
    let back = rotation_from_axis_angle(omega, -1.0);
    let err = y.objects[0]
        .iter()
        .zip(&y.references[0])
        .map(|(x, r)| norm(sub(*r, surface.project(apply(back, *x)).unwrap())))
        .fold(0.0, f64::max);
    let moved = y.objects[0]
        .iter()
        .zip(&mesh0.vertices)
        .map(|(a, b)| norm(sub(*a, *b)))
        .fold(0.0, f64::max);
    let law = ElasticMembrane::neo_hookean(&mesh0, 1.0).unwrap();
    let area: f64 = law.reference().areas().iter().sum();
    let current = TriMesh::new(y.objects[0].clone(), faces.clone());
    let reference = TriMesh::new(y.references[0].clone(), faces.clone());
    let tracked = law.with_reference(&reference).unwrap();
    let energy = |l: &dyn ForceLaw| l.forces(&current).unwrap().energy.unwrap() / area;
    let h = shortest_edge(&mesh0).unwrap();
    Rotated {
        err,
        strain_energy: energy(tracked.as_ref()),
        frozen_energy: energy(&law),
        moved,
        h,
    }
}

/// Heun's method on a rotation has the local error `(Omega dt)^3/6 |x|`, so after `theta = 1` rad in `n`
/// steps the global error is at most `theta (theta/n)^2/6 R` (plus round-off).
fn rk2_bound(steps: usize) -> f64 {
    2.0 * (1.0 / steps as f64).powi(2) / 6.0
}

/// Fixed vertices (no relaxation): the reference points rotate backwards as the analytic rotation says,
/// to the RK2 error alone (`G` is exact for a rigid motion), and the elastic energy against them is the
/// square of a strain of that error over an edge, `(err/h)^2`: zero to the integration error. Halving
/// the step divides the error by 4 (second order).
#[test]
fn solid_body_rotation_of_a_stress_free_capsule() {
    let a = rotate(2, 100, 0.0);
    let b = rotate(2, 200, 0.0);
    assert!(a.moved < 1e-12, "vertices moved by {:e}", a.moved);
    assert!(a.err < rk2_bound(100), "back-rotation error {:e}", a.err);
    assert!(b.err < rk2_bound(200), "back-rotation error {:e}", b.err);
    let order = (a.err / b.err).log2();
    assert!((order - 2.0).abs() < 0.2, "order {order}");
    let strain = (rk2_bound(100) / a.h).powi(2);
    assert!(a.strain_energy < strain, "energy {:e}", a.strain_energy);
}

/// With the tangential relaxation (rate 5 |Omega|) the vertices slide within the sphere (by about a
/// tenth of an edge), and `X_v` still is the back-rotated point under the vertex, to the RK2 error: the
/// relaxation adds `G w` to `dX/dt` and `X` moves with the vertex. The energy against the tracked
/// reference stays at the integration error, while against the initial mesh (the material-vertex
/// bookkeeping, wrong here) it is that of a strain of order `moved/h`.
#[test]
fn solid_body_rotation_with_relaxation() {
    let a = rotate(2, 100, 5.0);
    assert!(
        a.moved > 0.05 * a.h,
        "the relaxation moved vertices by {:e}",
        a.moved
    );
    assert!(a.err < rk2_bound(100), "back-rotation error {:e}", a.err);
    let strain = (rk2_bound(100) / a.h).powi(2);
    assert!(a.strain_energy < strain, "energy {:e}", a.strain_energy);
    assert!(
        a.frozen_energy > 1e3 * a.strain_energy,
        "frozen {:e} tracked {:e}",
        a.frozen_energy,
        a.strain_energy
    );
}

/// The projection is the identity on the analytic surfaces (sphere, spheroid, the Evans-Fung discocyte
/// with its vertical rim), takes nearby points onto them (the surface equations hold to round-off), and
/// follows the object's placement.
#[test]
fn projection_onto_the_analytic_stress_free_surfaces() {
    let r = 3.91;
    let rot = rotation_from_axis_angle([1.0, 0.5, 0.0], 0.7);
    let pos = [1.0, -2.0, 0.5];
    let place = |y: [f64; 3]| {
        let p = apply(rot, y);
        [p[0] + pos[0], p[1] + pos[1], p[2] + pos[2]]
    };
    let unplace = |x: [f64; 3]| {
        let d = sub(x, pos);
        [0, 1, 2].map(|j| rot[0][j] * d[0] + rot[1][j] * d[1] + rot[2][j] * d[2])
    };
    let disc = ReferenceSurface {
        shape: SurfaceShape::Discocyte { radius: r },
        rotation: rot,
        position: pos,
        scale: 1.0,
    };
    // The generated discocyte mesh (rim vertices included) is fixed by the projection.
    let m = discocyte(3, r).unwrap();
    let mut worst: f64 = 0.0;
    for v in &m.vertices {
        let x = place(*v);
        worst = worst.max(norm(sub(disc.project(x).unwrap(), x)));
    }
    assert!(worst < 1e-12 * r, "discocyte vertices move by {worst:e}");
    // Perturbed points land on z^2 = (R^2/4)(1 - q)(c0 + c1 q + c2 q^2)^2, q = rho^2/R^2 <= 1.
    for (k, v) in m.vertices.iter().enumerate().step_by(7) {
        let bump = 0.05 * r * ((k as f64) * 0.37).sin();
        let x = place([v[0] + bump, v[1] - 0.5 * bump, v[2] + bump]);
        let y = unplace(disc.project(x).unwrap());
        let q = (y[0] * y[0] + y[1] * y[1]) / (r * r);
        assert!(q <= 1.0 + 1e-12, "q = {q}");
        let p = C0 + C1 * q + C2 * q * q;
        let z2 = 0.25 * r * r * (1.0 - q).max(0.0) * p * p;
        assert!((y[2] * y[2] - z2).abs() < 1e-12 * r * r, "off the surface");
    }
    // A spheroid: (x^2 + y^2)/a^2 + z^2/c^2 = 1.
    let (a, c) = (2.0, 1.2);
    let spheroid = ReferenceSurface {
        shape: SurfaceShape::Ellipsoid {
            semi_axes: [a, a, c],
        },
        rotation: rot,
        position: pos,
        scale: 1.5,
    };
    for k in 0..20 {
        let t = k as f64;
        let x = place([3.0 * t.sin(), 2.0 * (0.7 * t).cos(), 1.0 + 0.3 * t.cos()]);
        let y = unplace(spheroid.project(x).unwrap()).map(|c| c / 1.5);
        let e = (y[0] * y[0] + y[1] * y[1]) / (a * a) + y[2] * y[2] / (c * c);
        assert!((e - 1.0).abs() < 1e-13, "{e}");
    }
    assert!(disc.project(pos).is_none(), "the centre has no projection");
}

const CAPSULE: &str = r#"
[domain]
kind = "free_space"
[[objects]]
type = "TYPE"
mesh_motion = "normal_relaxed"
SHAPE
position = [0.0, 0.0, 0.0]
membrane = MEMBRANE
"#;

/// `mesh_motion = "normal_relaxed"` is accepted for RBCs and capsules on analytic shapes, refused for a
/// rigid particle and for an elastic membrane read from an OFF file (no analytic stress-free surface).
#[test]
fn ale_scene_options() {
    let scene = |ty: &str, shape: &str, membrane: &str| {
        parse_scene(
            &CAPSULE
                .replace("TYPE", ty)
                .replace("SHAPE", shape)
                .replace("MEMBRANE", membrane),
            Path::new("<t>"),
            Path::new(env!("CARGO_TARGET_TMPDIR")),
        )
    };
    let sphere = "shape = { kind = \"sphere\", radius = 2.0 }\nmesh = { level = 2 }";
    let disc = "shape = { kind = \"discocyte\", radius = 3.91 }\nmesh = { level = 2 }";
    scene("capsule", sphere, "{ shear_modulus_n_per_m = 1e-5 }").unwrap();
    scene("rbc", disc, "{ shear_modulus_n_per_m = 5e-6 }").unwrap();
    let e = scene("rigid", sphere, "{}").unwrap_err().to_string();
    assert!(e.starts_with("objects[0].mesh_motion"), "{e}");
    assert!(e.contains("material"), "{e}");
    // An OFF file (a closed icosphere written in micrometres).
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR"));
    let off = dir.join("run_ale_sphere.off");
    let m = icosphere(1, 2.0).unwrap();
    let mut text = format!("OFF\n{} {} 0\n", m.vertices.len(), m.faces.len());
    for v in &m.vertices {
        text.push_str(&format!("{} {} {}\n", v[0], v[1], v[2]));
    }
    for f in &m.faces {
        text.push_str(&format!("3 {} {} {}\n", f[0], f[1], f[2]));
    }
    std::fs::write(&off, text).unwrap();
    let e = scene(
        "capsule",
        "shape = { kind = \"off\", file = \"run_ale_sphere.off\" }",
        "{ shear_modulus_n_per_m = 1e-5 }",
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.starts_with("objects[0].mesh_motion") && e.contains("analytic"),
        "{e}"
    );
}
