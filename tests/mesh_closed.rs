//! Every closed generator: Euler characteristic 2, closed 2-manifold, consistent outward orientation
//! (positive volume; each face normal points away from the centroid for the convex shapes), analytic volumes
//! of ellipsoids and their principal axes.

use std::f64::consts::PI;

use hemobim::mesh::vec3::{dot, norm, sub};
use hemobim::mesh::{MeshError, TriMesh, discocyte, ellipsoid, icosphere, spheroid};

fn closed_generators(level: u32) -> Vec<(&'static str, TriMesh, bool)> {
    vec![
        ("icosphere", icosphere(level, 1.3).unwrap(), true),
        (
            "ellipsoid",
            ellipsoid(level, [1.0, 2.0, 0.5]).unwrap(),
            true,
        ),
        ("prolate spheroid", spheroid(level, 1.0, 3.0).unwrap(), true),
        ("oblate spheroid", spheroid(level, 2.0, 0.4).unwrap(), true),
        ("discocyte", discocyte(level, 3.91).unwrap(), false),
    ]
}

#[test]
fn euler_two_closed_manifold_outward() {
    for level in 0..=4 {
        for (name, m, convex) in closed_generators(level) {
            assert_eq!(m.euler_characteristic(), 2, "{name} level {level}");
            m.check_closed_manifold()
                .unwrap_or_else(|e| panic!("{name} level {level}: {e}"));
            m.check_orientation()
                .unwrap_or_else(|e| panic!("{name} level {level}: {e}"));
            m.check_nondegenerate(1e-6)
                .unwrap_or_else(|e| panic!("{name} level {level}: {e}"));
            assert!(m.volume() > 0.0, "{name}");
            if convex {
                let c = m.centroid();
                for (f, n) in m.face_normals().iter().enumerate() {
                    let p = m.face_points(f);
                    let mid = [0, 1, 2].map(|i| (p[0][i] + p[1][i] + p[2][i]) / 3.0);
                    assert!(
                        dot(*n, sub(mid, c)) > 0.0,
                        "{name} level {level}: face {f} points inward"
                    );
                }
            }
        }
    }
}

#[test]
fn discocyte_normals_follow_the_surface() {
    // Non-convex: compare each vertex normal with the analytic outward normal of the profile. The upper
    // half is the curve (rho(t), z(t)), t from 0 (pole) to pi/2 (rim), with tangent (rho_t, z_t); turning it
    // by +90 degrees gives the outward normal (-z_t, rho_t) (at the pole: +z; at the rim: +rho). It is set to
    // the vertex azimuth and mirrored in z for the lower half. The discrete angle-weighted normal differs by
    // O(h): require a cosine above 0.9 everywhere at level 3.
    let m = discocyte(3, 1.0).unwrap();
    let normals = m.vertex_normals();
    for (v, p) in m.vertices.iter().enumerate() {
        let rho = (p[0] * p[0] + p[1] * p[1]).sqrt();
        let t = rho.min(1.0).asin();
        let (dr, dz) = hemobim::mesh::discocyte::profile_derivative(t, 1.0);
        let l = (dr * dr + dz * dz).sqrt();
        let (nr, nz) = (-dz / l, dr / l);
        let (cx, cy) = if rho > 0.0 {
            (p[0] / rho, p[1] / rho)
        } else {
            (0.0, 0.0)
        };
        let n = [nr * cx, nr * cy, if p[2] < 0.0 { -nz } else { nz }];
        assert!(
            dot(n, normals[v]) > 0.9,
            "vertex {v} at {p:?}: {n:?} vs {:?}",
            normals[v]
        );
    }
}

#[test]
fn ellipsoid_volume_and_principal_axes() {
    let (a, b, c) = (1.0, 2.0, 3.0);
    let m = ellipsoid(5, [a, b, c]).unwrap();
    let v = 4.0 / 3.0 * PI * a * b * c;
    // O(h^2) with h ~ 0.034 (unit-sphere edge at level 5) times axis ratios: well under 1e-2.
    assert!((m.volume() - v).abs() / v < 1e-2);
    let (moments, axes) = m.principal_axes();
    // Solid ellipsoid: I_x = V (b^2 + c^2)/5, I_y = V (a^2 + c^2)/5, I_z = V (a^2 + b^2)/5; ascending is
    // I_z < I_y < I_x, so the first axis is z (the longest semi-axis) and the last is x.
    let expect = [
        v * (a * a + b * b) / 5.0,
        v * (a * a + c * c) / 5.0,
        v * (b * b + c * c) / 5.0,
    ];
    for k in 0..3 {
        assert!(
            (moments[k] - expect[k]).abs() / expect[k] < 2e-2,
            "{moments:?} vs {expect:?}"
        );
    }
    assert!(axes[0][2].abs() > 1.0 - 1e-9);
    assert!(axes[1][1].abs() > 1.0 - 1e-9);
    assert!(axes[2][0].abs() > 1.0 - 1e-9);
}

#[test]
fn open_and_broken_meshes_are_refused() {
    let mut m = icosphere(1, 1.0).unwrap();
    m.faces.pop();
    let e = m.check_closed_manifold().unwrap_err();
    assert!(
        matches!(e, MeshError::OpenBoundary { n_boundary: 3, .. }),
        "{e}"
    );
    let mut m = icosphere(1, 1.0).unwrap();
    m.faces[0].swap(1, 2);
    let e = m.check_orientation().unwrap_err();
    assert!(
        matches!(e, MeshError::InconsistentOrientation { .. }),
        "{e}"
    );
    let mut m = icosphere(1, 1.0).unwrap();
    for f in &mut m.faces {
        f.swap(1, 2);
    }
    let e = m.check_orientation().unwrap_err();
    assert!(matches!(e, MeshError::InwardOrientation { .. }), "{e}");
    let mut m = icosphere(1, 1.0).unwrap();
    let f0 = m.faces[0];
    m.faces.push(f0);
    assert!(m.adjacency().is_err());
    let mut m = icosphere(1, 1.0).unwrap();
    m.faces[3] = [0, 0, 1];
    let e = m.check_closed_manifold().unwrap_err().to_string();
    assert!(e.contains("face 3"), "{e}");
    let mut m = icosphere(1, 1.0).unwrap();
    m.faces[3][1] = 999;
    let e = m.check_closed_manifold().unwrap_err().to_string();
    assert!(e.contains("999") && e.contains("face 3"), "{e}");
    let mut m = icosphere(1, 1.0).unwrap();
    let c = m.vertices[m.faces[5][0]];
    m.vertices[m.faces[5][1]] = c;
    let e = m.check_nondegenerate(1e-6).unwrap_err().to_string();
    assert!(e.contains("face"), "{e}");
    let mut m = icosphere(1, 1.0).unwrap();
    m.vertices[7][2] = f64::NAN;
    let e = m.check_closed_manifold().unwrap_err().to_string();
    assert!(e.contains("vertex 7"), "{e}");
    let mut m = icosphere(1, 1.0).unwrap();
    m.vertices.push([5.0, 0.0, 0.0]);
    let e = m.check_closed_manifold().unwrap_err();
    assert!(matches!(e, MeshError::UnusedVertex { vertex: 42 }), "{e}");
    assert!(norm(icosphere(0, 1.0).unwrap().centroid()) < 1e-14);
}
