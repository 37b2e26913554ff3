//! Icosphere acceptance: counts, convergence of area and volume to the sphere's at second order (order
//! measured by a least-squares fit of log error against log edge length), outward orientation, mixed areas
//! and ordered one-rings.

use std::f64::consts::PI;

use hemobim::mesh::vec3::{cross, dot, norm, sub};
use hemobim::mesh::{MeshError, icosphere};

/// Least-squares slope of y against x.
fn slope(x: &[f64], y: &[f64]) -> f64 {
    let n = x.len() as f64;
    let mx = x.iter().sum::<f64>() / n;
    let my = y.iter().sum::<f64>() / n;
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = x.iter().map(|a| (a - mx) * (a - mx)).sum();
    sxy / sxx
}

#[test]
fn vertex_and_face_counts() {
    for level in 0..=6 {
        let m = icosphere(level, 1.0).unwrap();
        assert_eq!(m.n_vertices(), 10 * 4usize.pow(level) + 2);
        assert_eq!(m.n_faces(), 20 * 4usize.pow(level));
    }
}

#[test]
fn bad_parameters_are_refused() {
    assert!(matches!(
        icosphere(7, 1.0),
        Err(MeshError::InvalidParameter { name: "level", .. })
    ));
    for r in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        let e = icosphere(2, r).unwrap_err();
        assert!(e.to_string().contains("radius"), "{e}");
    }
}

#[test]
fn area_and_volume_converge_at_second_order() {
    // Vertices lie on the sphere, so the flat triangles differ from the sphere by O(h^2) in the normal
    // direction: the relative errors of area and volume are C h^2 + O(h^4). Over levels 2..=6 (h from about
    // 0.3 R to 0.02 R) the O(h^4) correction shifts the fitted slope by at most a few hundredths, so the
    // measured order must be within 0.1 of 2.
    let r = 1.7;
    let (mut lh, mut la, mut lv) = (Vec::new(), Vec::new(), Vec::new());
    for level in 2..=6 {
        let m = icosphere(level, r).unwrap();
        let lengths = m.edge_lengths();
        let h = lengths.iter().sum::<f64>() / lengths.len() as f64;
        let ea = (m.area() - 4.0 * PI * r * r).abs() / (4.0 * PI * r * r);
        let ev = (m.volume() - 4.0 / 3.0 * PI * r.powi(3)).abs() / (4.0 / 3.0 * PI * r.powi(3));
        lh.push(h.ln());
        la.push(ea.ln());
        lv.push(ev.ln());
    }
    let pa = slope(&lh, &la);
    let pv = slope(&lh, &lv);
    eprintln!("icosphere levels 2..=6: measured order area {pa:.4}, volume {pv:.4}");
    assert!((pa - 2.0).abs() < 0.1, "area order {pa}");
    assert!((pv - 2.0).abs() < 0.1, "volume order {pv}");
    // Inscribed polyhedron: both area and volume are below the sphere's.
    let m = icosphere(6, r).unwrap();
    assert!(m.area() < 4.0 * PI * r * r && m.volume() < 4.0 / 3.0 * PI * r.powi(3));
}

#[test]
fn faces_point_outward_and_vertex_normals_are_radial() {
    for level in 0..=4 {
        let m = icosphere(level, 2.0).unwrap();
        assert!(m.volume() > 0.0);
        let c = m.centroid();
        // Symmetric mesh: the centroid is the origin up to round-off of O(1e-16) per term.
        assert!(norm(c) < 1e-12, "centroid {c:?}");
        for (f, n) in m.face_normals().iter().enumerate() {
            let [p0, p1, p2] = m.face_points(f);
            let mid = [
                (p0[0] + p1[0] + p2[0]) / 3.0,
                (p0[1] + p1[1] + p2[1]) / 3.0,
                (p0[2] + p1[2] + p2[2]) / 3.0,
            ];
            assert!(dot(*n, sub(mid, c)) > 0.0, "face {f} points inward");
        }
        // Angle-weighted normals of a sphere mesh approach the radial direction; the deviation is
        // O(h^2) (a few 1e-3 at level 0, where h ~ R): require better than 0.05 rad everywhere.
        for (v, n) in m.vertex_normals().iter().enumerate() {
            let radial = m.vertices[v].map(|x| x / 2.0);
            assert!(dot(*n, radial) > (0.05f64).cos(), "vertex {v}");
        }
    }
}

#[test]
fn mixed_areas_sum_to_area_and_are_uniform_on_sphere() {
    let m = icosphere(4, 1.0).unwrap();
    let a = m.mixed_areas();
    let total: f64 = a.iter().sum();
    // Each triangle's area is distributed exactly; round-off only.
    assert!((total - m.area()).abs() < 1e-12 * m.area());
    let mean = total / a.len() as f64;
    // Icosphere cells differ in size by at most about a factor 2 (pentagon cells are smaller).
    assert!(a.iter().all(|&x| x > 0.4 * mean && x < 1.6 * mean));
}

#[test]
fn mixed_area_obtuse_rule() {
    // One obtuse triangle: corner 0 at the obtuse angle gets half, the others a quarter each (Meyer 2003).
    let m = hemobim::mesh::TriMesh::new(
        vec![[0.0, 0.0, 0.0], [1.0, -0.1, 0.0], [-1.0, -0.1, 0.0]],
        vec![[0, 2, 1]],
    );
    let a = m.area();
    let mixed = m.mixed_areas();
    assert!((mixed[0] - 0.5 * a).abs() < 1e-15 && (mixed[1] - 0.25 * a).abs() < 1e-15);
    // Non-obtuse (equilateral): each corner gets a third.
    let s = 3f64.sqrt() / 2.0;
    let m = hemobim::mesh::TriMesh::new(
        vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.5, s, 0.0]],
        vec![[0, 1, 2]],
    );
    let a = m.area();
    for x in m.mixed_areas() {
        assert!((x - a / 3.0).abs() < 1e-15);
    }
}

#[test]
fn one_rings_are_closed_and_counter_clockwise() {
    let m = icosphere(3, 1.0).unwrap();
    let adj = m.adjacency().unwrap();
    assert_eq!(adj.edges.len(), m.n_vertices() + m.n_faces() - 2);
    assert!(adj.boundary_edges().is_empty());
    for v in 0..m.n_vertices() {
        let ring = &adj.one_rings[v];
        let fans = &adj.vertex_faces[v];
        assert!(ring.len() == 5 || ring.len() == 6);
        assert_eq!(ring.len(), fans.len());
        let x = m.vertices[v];
        for k in 0..ring.len() {
            let a = ring[k];
            let b = ring[(k + 1) % ring.len()];
            // The face between consecutive neighbours is (v, a, b) up to rotation.
            let f = m.faces[fans[k]];
            let rot = f.iter().position(|&i| i == v).unwrap();
            assert_eq!([f[(rot + 1) % 3], f[(rot + 2) % 3]], [a, b]);
            let n = cross(sub(m.vertices[a], x), sub(m.vertices[b], x));
            assert!(dot(n, x) > 0.0, "ring of {v} is clockwise");
        }
    }
    for e in &adj.edges {
        assert!(e.vertices[0] < e.vertices[1]);
        let f0 = m.faces[e.faces[0].unwrap()];
        let k = f0.iter().position(|&i| i == e.vertices[0]).unwrap();
        assert_eq!(f0[(k + 1) % 3], e.vertices[1]);
        assert_eq!(
            adj.edge_index(e.vertices[1], e.vertices[0])
                .map(|i| &adj.edges[i]),
            Some(e)
        );
    }
}
