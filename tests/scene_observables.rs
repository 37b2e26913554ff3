//! Observables against exact cases: equivalent ellipsoids of linearly mapped icospheres, exact discrete
//! identities of the stresslet, Reynolds transport for the centroid velocity.

use std::f64::consts::PI;

use hemobim::mesh::vec3::{cross, dot, norm, scale, sub};
use hemobim::mesh::{TriMesh, ellipsoid, icosphere, rotation_from_axis_angle};
use hemobim::scene::observables::{
    ObjectObservables, ReferenceMeasures, ShearPlane, UnitNames, centroid_velocity, deformation,
    deviatoric, equivalent_radius, mean_surface_velocity, particle_stress, particle_stresslet,
    relative_viscosity,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The equivalent-ellipsoid semi-axis of the level-`l` icosphere of radius 1. By icosahedral symmetry its
/// second moment is isotropic, `M = m I`; the ellipsoid mesh is the image of the icosphere under
/// `diag(a, b, c)`, whose second moment is `det(A) A M A^T = det(A) m diag(a^2, b^2, c^2)` and volume
/// `det(A) V`. So its semi-axes are exactly `s (a, b, c)` with `s = sqrt(5 m/V)` of the unit icosphere, and
/// `D` and the inclination are exact up to round-off.
fn icosphere_factor(level: u32) -> f64 {
    let d = deformation(&icosphere(level, 1.0).unwrap(), &ShearPlane::default()).unwrap();
    for a in d.semi_axes {
        assert!((a - d.semi_axes[0]).abs() < 1e-13, "isotropic by symmetry");
    }
    d.semi_axes[0]
}

fn rotated_ellipsoid(level: u32, axes: [f64; 3], axis: [f64; 3], angle: f64) -> TriMesh {
    let mut m = ellipsoid(level, axes).unwrap();
    m.rotate(rotation_from_axis_angle(axis, angle));
    m.translate([0.3, -1.7, 2.2]);
    m
}

#[test]
fn ellipsoid_rotated_in_the_shear_plane_has_exact_deformation_and_inclination() {
    let (a, b, c) = (2.0, 1.0, 0.7);
    for level in [2, 4] {
        let s = icosphere_factor(level);
        for angle in [0.3, -1.1, 2.0] {
            let mesh = rotated_ellipsoid(level, [a, b, c], [0.0, 0.0, 1.0], angle);
            let d = deformation(&mesh, &ShearPlane::default()).unwrap();
            for (k, want) in [a, b, c].iter().enumerate() {
                assert!(
                    (d.semi_axes[k] - s * want).abs() < 1e-12,
                    "level {level}: semi-axis {k} = {}, expected {}",
                    d.semi_axes[k],
                    s * want
                );
            }
            assert!((d.taylor_plane - (a - b) / (a + b)).abs() < 1e-12);
            assert!((d.taylor_3d - (a - c) / (a + c)).abs() < 1e-12);
            // An axis has no sign: the inclination is folded into (-pi/2, pi/2].
            let mut want = angle;
            if want > PI / 2.0 {
                want -= PI;
            }
            assert!(
                (d.inclination - want).abs() < 1e-12,
                "inclination {} for rotation {angle}",
                d.inclination
            );
        }
        // The discretization factor itself converges to 1 at second order (volume and moment both O(h^2)).
        assert!(
            (s - 1.0).abs() < if level == 2 { 0.05 } else { 0.005 },
            "s = {s}"
        );
    }
}

/// In a shear plane spanned by x (flow) and z (gradient) the vorticity is along -y: an ellipsoid rotated
/// about y by `angle` (which turns x towards -z) is inclined by `-angle`.
#[test]
fn deformation_in_a_general_shear_plane() {
    let plane = ShearPlane::new([1.0, 0.0, 0.0], [0.0, 0.0, 2.0]).unwrap();
    let mesh = rotated_ellipsoid(3, [1.5, 0.6, 1.0], [0.0, 1.0, 0.0], 0.4);
    let d = deformation(&mesh, &plane).unwrap();
    // In-plane axes: 1.5 (along x rotated) and 1.0 (along z rotated); 0.6 is along the vorticity.
    assert!(
        (d.taylor_plane - 0.5 / 2.5).abs() < 1e-12,
        "{}",
        d.taylor_plane
    );
    assert!((d.inclination + 0.4).abs() < 1e-12, "{}", d.inclination);
    assert!(ShearPlane::new([1.0, 0.0, 0.0], [1.0, 1.0, 0.0]).is_err());
}

#[test]
fn sphere_is_undeformed() {
    let mut m = icosphere(3, 2.5).unwrap();
    m.rotate(rotation_from_axis_angle([0.3, 1.0, -0.2], 0.77));
    let d = deformation(&m, &ShearPlane::default()).unwrap();
    assert!(d.taylor_plane.abs() < 1e-13 && d.taylor_3d.abs() < 1e-13);
    let r = equivalent_radius(&m).unwrap();
    assert!((r - (3.0 * m.volume() / (4.0 * PI)).cbrt()).abs() < 1e-14);
}

/// Exact area gradient of a flat-triangle mesh: for the face (a, b, c) counter-clockwise,
/// `dA/dx_a = (1/2) n x (x_c - x_b)`.
fn area_gradient(m: &TriMesh) -> Vec<[f64; 3]> {
    let mut g = vec![[0.0; 3]; m.n_vertices()];
    for &f in &m.faces {
        let p = f.map(|v| m.vertices[v]);
        let n = cross(sub(p[1], p[0]), sub(p[2], p[0]));
        let n = scale(n, 1.0 / norm(n));
        for k in 0..3 {
            let d = scale(cross(n, sub(p[(k + 2) % 3], p[(k + 1) % 3])), 0.5);
            for i in 0..3 {
                g[f[k]][i] += d[i];
            }
        }
    }
    g
}

/// A uniform tension `gamma` on a closed surface: nodal forces `F = -gamma dA/dx`, traction jump
/// `Delta f_k = -F_k/w_k`. On each flat face, `sum_a x_a (x) dA/dx_a = A_f (I - n n^T)` (the area's rate
/// under `x -> x + eps M x` is `A (I - n n):M`), so the stresslet is exactly `gamma sum_f A_f (I - n n)`.
/// On an icosphere that sum is isotropic by icosahedral symmetry and its trace is `2 gamma A`.
#[test]
fn uniform_tension_stresslet_is_isotropic_on_a_sphere_and_exact_on_an_ellipsoid() {
    let gamma = 0.35;
    let mu = 1.7;
    for (name, mesh, isotropic) in [
        ("sphere", icosphere(3, 1.3).unwrap(), true),
        (
            "ellipsoid",
            rotated_ellipsoid(3, [1.4, 0.9, 0.6], [1.0, 2.0, 0.5], 0.9),
            false,
        ),
    ] {
        let w = mesh.mixed_areas();
        let dfw: Vec<[f64; 3]> = area_gradient(&mesh)
            .iter()
            .zip(&w)
            .map(|(g, wk)| scale(*g, gamma / wk))
            .collect();
        let s = particle_stresslet(&mesh, &dfw, &w, None, 1.0, mu).unwrap();
        let mut want = [[0.0; 3]; 3];
        for (n, a) in mesh.face_normals().iter().zip(mesh.face_areas()) {
            for i in 0..3 {
                for j in 0..3 {
                    want[i][j] += gamma * a * (if i == j { 1.0 } else { 0.0 } - n[i] * n[j]);
                }
            }
        }
        let scale_s = 2.0 * gamma * mesh.area();
        for i in 0..3 {
            for j in 0..3 {
                assert!(
                    (s[i][j] - want[i][j]).abs() < 1e-13 * scale_s,
                    "{name}: S[{i}][{j}]"
                );
            }
        }
        let trace = s[0][0] + s[1][1] + s[2][2];
        assert!((trace - scale_s).abs() < 1e-13 * scale_s, "{name}: trace");
        let dev = deviatoric(&s);
        let dev_max = dev.iter().flatten().fold(0.0f64, |m, x| m.max(x.abs()));
        if isotropic {
            assert!(
                dev_max < 1e-13 * scale_s,
                "{name}: deviatoric part {dev_max}"
            );
        } else {
            assert!(
                dev_max > 1e-2 * scale_s,
                "{name}: an ellipsoid is not isotropic"
            );
        }
    }
    // The literal Young-Laplace traction jump 2 gamma H n with H = 1/R and the exact normal x/R on the
    // icosphere's vertices: isotropic by symmetry, trace 2 gamma sum_k w_k = 2 gamma A.
    let r = 1.3;
    let mesh = icosphere(3, r).unwrap();
    let w = mesh.mixed_areas();
    let df: Vec<[f64; 3]> = mesh
        .vertices
        .iter()
        .map(|x| scale(*x, 2.0 * gamma / (r * r)))
        .collect();
    let s = particle_stresslet(&mesh, &df, &w, None, 1.0, mu).unwrap();
    let total = 2.0 * gamma * mesh.area();
    let dev = deviatoric(&s);
    assert!(dev.iter().flatten().all(|x| x.abs() < 1e-13 * total));
    assert!((s[0][0] + s[1][1] + s[2][2] - total).abs() < 1e-12 * total);
    // And it converges to the continuum (8/3) pi gamma R^2 I at second order (area error O(h^2)).
    assert!((s[0][0] / (8.0 / 3.0 * PI * gamma * r * r) - 1.0).abs() < 0.02);
}

/// The viscosity-ratio term `(lambda - 1) mu int (u n^T + n u^T) dS`: for a linear field
/// `u = U + G x` it equals `(lambda - 1) mu V (G + G^T)` by the divergence theorem, exactly on the polyhedron
/// because `u` is linear and `n` constant on each face.
#[test]
fn viscosity_ratio_term_is_exact_for_linear_velocity() {
    let mesh = rotated_ellipsoid(2, [1.2, 0.8, 0.5], [0.2, -1.0, 0.4], 0.6);
    let g = [[0.1, 0.7, -0.3], [0.2, -0.4, 0.5], [0.9, 0.05, 0.3]];
    let u: Vec<[f64; 3]> = mesh
        .vertices
        .iter()
        .map(|x| {
            let mut v = [0.4, -0.2, 1.0];
            for i in 0..3 {
                v[i] += dot(g[i], *x);
            }
            v
        })
        .collect();
    let zero = vec![[0.0; 3]; mesh.n_vertices()];
    let w = mesh.mixed_areas();
    let (lambda, mu) = (5.0, 1.3);
    let s = particle_stresslet(&mesh, &zero, &w, Some(&u), lambda, mu).unwrap();
    let v = mesh.volume();
    for i in 0..3 {
        for j in 0..3 {
            let want = (lambda - 1.0) * mu * v * (g[i][j] + g[j][i]);
            assert!(
                (s[i][j] - want).abs() < 1e-12,
                "S[{i}][{j}] = {}, expected {want}",
                s[i][j]
            );
        }
    }
    let e = particle_stresslet(&mesh, &zero, &w, None, lambda, mu).unwrap_err();
    assert!(e.to_string().contains("velocity"), "{e}");
}

/// Dilute rigid spheres: `S = (20/3) pi mu a^3 E` with `E_12 = gamma_dot/2` gives Einstein's
/// `mu_eff/mu = 1 + (5/2) phi`.
#[test]
fn einstein_viscosity_from_the_rigid_sphere_stresslet() {
    let (mu, a, gamma_dot, box_volume): (f64, f64, f64, f64) = (1.2, 0.7, 3.0, 50.0);
    let c = 20.0 / 3.0 * PI * mu * a.powi(3) * gamma_dot / 2.0;
    let s = [[0.0, c, 0.0], [c, 0.0, 0.0], [0.0, 0.0, 0.0]];
    let sigma = particle_stress(&[s, s], box_volume).unwrap();
    let phi = 2.0 * 4.0 / 3.0 * PI * a.powi(3) / box_volume;
    let eta = relative_viscosity(&sigma, &ShearPlane::default(), mu, gamma_dot).unwrap();
    assert!((eta - (1.0 + 2.5 * phi)).abs() < 1e-14);
    assert!(relative_viscosity(&sigma, &ShearPlane::default(), mu, 0.0).is_err());
}

/// Reynolds transport: the centroid velocity of a rigid motion `U + Omega x (x - c)` is exactly `U`, and for
/// any vertex velocities it is the time derivative of the discrete centroid (central difference with
/// eps = 1e-5: truncation ~ eps^2, round-off ~ 1e-16/eps).
#[test]
fn centroid_velocity_is_the_derivative_of_the_discrete_centroid() {
    let mesh = rotated_ellipsoid(3, [1.3, 0.9, 0.7], [1.0, 1.0, 0.0], 0.5);
    let c = mesh.centroid();
    let big_u = [0.3, -1.2, 0.8];
    let omega = [0.5, 0.2, -0.9];
    let rigid: Vec<[f64; 3]> = mesh
        .vertices
        .iter()
        .map(|x| {
            let r = cross(omega, sub(*x, c));
            [big_u[0] + r[0], big_u[1] + r[1], big_u[2] + r[2]]
        })
        .collect();
    let v = centroid_velocity(&mesh, &rigid).unwrap();
    for k in 0..3 {
        assert!((v[k] - big_u[k]).abs() < 1e-13, "{v:?}");
    }
    let m = mean_surface_velocity(&mesh, &vec![big_u; mesh.n_vertices()]).unwrap();
    for k in 0..3 {
        assert!((m[k] - big_u[k]).abs() < 1e-14);
    }
    let mut rng = ChaCha8Rng::seed_from_u64(6);
    let u: Vec<[f64; 3]> = (0..mesh.n_vertices())
        .map(|_| {
            [
                rng.gen_range(-1.0..1.0),
                rng.gen_range(-1.0..1.0),
                rng.gen_range(-1.0..1.0),
            ]
        })
        .collect();
    let eps = 1e-5;
    let moved = |s: f64| {
        let mut m = mesh.clone();
        for (x, ui) in m.vertices.iter_mut().zip(&u) {
            for k in 0..3 {
                x[k] += s * ui[k];
            }
        }
        m.centroid()
    };
    let (cp, cm) = (moved(eps), moved(-eps));
    let v = centroid_velocity(&mesh, &u).unwrap();
    for k in 0..3 {
        let fd = (cp[k] - cm[k]) / (2.0 * eps);
        assert!((fd - v[k]).abs() < 1e-8, "component {k}: {fd} vs {}", v[k]);
    }
}

#[test]
fn object_row_has_matching_columns_and_drifts() {
    let reference = icosphere(2, 1.0).unwrap();
    let refm = ReferenceMeasures::of(&reference).unwrap();
    let mut grown = reference.clone();
    grown.scale(1.01);
    let o = ObjectObservables::compute(&grown, &refm, None, &ShearPlane::default()).unwrap();
    assert_eq!(ObjectObservables::columns("obj0_").len(), o.values().len());
    let units = UnitNames {
        length: "um",
        time: "s",
    };
    let cols = ObjectObservables::csv_columns("obj0_", &units);
    assert_eq!(cols[3].name, "obj0_velocity_x");
    assert_eq!(cols[3].unit, "um/s");
    assert_eq!(cols[10].unit, "um^3");
    assert!((o.area_drift - (1.01f64.powi(2) - 1.0)).abs() < 1e-12);
    assert!((o.volume_drift - (1.01f64.powi(3) - 1.0)).abs() < 1e-12);
    let bad = particle_stresslet(&grown, &[[0.0; 3]; 3], &[1.0; 3], None, 1.0, 1.0).unwrap_err();
    assert!(bad.to_string().contains("traction_jump"), "{bad}");
}
