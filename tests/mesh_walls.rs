//! Wall generators: the periodic channel tiles its box seamlessly, covers the duct perimeter, has area
//! perimeter x length and normals into the duct; the plane patch has the right area, normal and quality.

use std::collections::HashMap;

use hemobim::mesh::generators::{ChannelLayout, periodic_seam_pairs};
use hemobim::mesh::vec3::{dist, dot, sub};
use hemobim::mesh::{TriMesh, channel, plane_patch};

/// Two copies of `m`, the second translated by `d`, with coincident vertices (to `tol`) merged.
fn weld_with_translate(m: &TriMesh, d: [f64; 3], tol: f64) -> TriMesh {
    let mut vertices = m.vertices.clone();
    let mut faces = m.faces.clone();
    let n = m.vertices.len();
    let mut map = vec![usize::MAX; n];
    for (j, v) in m.vertices.iter().enumerate() {
        let w = [v[0] + d[0], v[1] + d[1], v[2] + d[2]];
        map[j] = (0..n)
            .find(|&i| dist(vertices[i], w) <= tol)
            .unwrap_or_else(|| {
                vertices.push(w);
                vertices.len() - 1
            });
    }
    faces.extend(m.faces.iter().map(|f| f.map(|i| map[i])));
    TriMesh::new(vertices, faces)
}

#[test]
fn channel_tiles_the_periodic_box_seamlessly() {
    // Awkward sizes so that the segment counts are not round.
    let (l, w, h, c, e) = (7.3, 2.9, 1.7, [0.4, -0.2], 0.37);
    let m = channel(l, w, h, c, e).unwrap();
    let lay = ChannelLayout::new(l, w, h, e);
    assert_eq!(m.n_vertices(), (lay.n_axial + 1) * lay.n_perimeter);
    assert_eq!(lay.n_axial % 2, 0);
    // Open tube: Euler characteristic 0; an oriented manifold.
    assert_eq!(m.euler_characteristic(), 0);
    let adj = m.adjacency().unwrap();
    // End vertices coincide modulo the period, bit for bit (the stations are built from the same (y, z)).
    for k in 0..lay.n_perimeter {
        let a = m.vertices[lay.vertex(0, k)];
        let b = m.vertices[lay.vertex(lay.n_axial, k)];
        assert_eq!(a[0], 0.0);
        assert_eq!(b[0], l);
        assert_eq!([a[1], a[2]], [b[1], b[2]]);
    }
    let pairs = periodic_seam_pairs(&m, 0, l, 1e-12).unwrap();
    assert_eq!(pairs.len(), lay.n_perimeter);
    let image: HashMap<usize, usize> = pairs.iter().copied().collect();
    // The boundary edges are exactly the two end loops, and the edges along the cut match under the map.
    let boundary: Vec<[usize; 2]> = adj
        .boundary_edges()
        .iter()
        .map(|&i| adj.edges[i].vertices)
        .collect();
    assert_eq!(boundary.len(), 2 * lay.n_perimeter);
    let low: Vec<[usize; 2]> = boundary
        .iter()
        .copied()
        .filter(|e| m.vertices[e[0]][0] == 0.0)
        .collect();
    assert_eq!(low.len(), lay.n_perimeter);
    for e in &low {
        let (a, b) = (image[&e[0]], image[&e[1]]);
        assert!(
            adj.edge_index(a, b)
                .is_some_and(|i| adj.edges[i].is_boundary())
        );
    }
    // The low-end loop covers the duct perimeter: its length is 2 (w + h).
    let perimeter: f64 = low
        .iter()
        .map(|e| dist(m.vertices[e[0]], m.vertices[e[1]]))
        .sum();
    assert!((perimeter - 2.0 * (w + h)).abs() < 1e-12);
    // Area equals perimeter x length (flat walls: exact up to round-off).
    assert!((m.area() - 2.0 * (w + h) * l).abs() < 1e-11 * m.area());
    // Two periods welded together are still one oriented manifold tube whose only boundary is the two far
    // ends: the seam has consistent orientation and no gap or overlap.
    let two = weld_with_translate(&m, [l, 0.0, 0.0], 1e-9);
    assert_eq!(two.n_vertices(), (2 * lay.n_axial + 1) * lay.n_perimeter);
    let adj2 = two.adjacency().unwrap();
    assert_eq!(adj2.boundary_edges().len(), 2 * lay.n_perimeter);
    assert_eq!(two.euler_characteristic(), 0);
}

#[test]
fn channel_normals_point_into_the_duct_and_cover_all_four_walls() {
    let (l, w, h, c) = (4.0, 2.0, 1.0, [1.0, 0.5]);
    let m = channel(l, w, h, c, 0.25).unwrap();
    let mut wall_area = [0.0; 4]; // -y, +y, -z, +z walls by inward normal
    let areas = m.face_areas();
    for (f, n) in m.face_normals().iter().enumerate() {
        let p = m.face_points(f);
        let mid = [0, 1, 2].map(|i| (p[0][i] + p[1][i] + p[2][i]) / 3.0);
        let to_axis = sub([mid[0], c[0], c[1]], mid);
        assert!(
            dot(*n, to_axis) > 0.0,
            "face {f} normal {n:?} points out of the duct"
        );
        // Each face lies on one wall: its normal is a coordinate direction.
        let k = if n[1] > 0.99 {
            0
        } else if n[1] < -0.99 {
            1
        } else if n[2] > 0.99 {
            2
        } else if n[2] < -0.99 {
            3
        } else {
            panic!("face {f} normal {n:?} is not a wall normal");
        };
        wall_area[k] += areas[f];
    }
    for (k, expect) in [h * l, h * l, w * l, w * l].into_iter().enumerate() {
        assert!(
            (wall_area[k] - expect).abs() < 1e-12 * expect,
            "wall {k}: {wall_area:?}"
        );
    }
    let q = m.quality();
    assert!(
        q.min_angle_deg > 44.9 && q.max_angle_deg < 90.1 + 1e-9,
        "{q}"
    );
    assert!(q.max_edge <= 0.25 * 2f64.sqrt() + 1e-12);
}

#[test]
fn plane_patch_area_normal_quality() {
    let (u, v) = ([3.0, 0.0, 0.0], [0.0, 0.0, 2.0]);
    let m = plane_patch([1.0, 2.0, 3.0], u, v, 0.3).unwrap();
    assert_eq!(m.euler_characteristic(), 1);
    m.adjacency().unwrap();
    assert!((m.area() - 6.0).abs() < 1e-12);
    // u x v = (0, -6, 0): every face normal is -y.
    for n in m.face_normals() {
        assert!((n[1] + 1.0).abs() < 1e-12);
    }
    let q = m.quality();
    assert!(
        q.max_edge <= 0.3 * 2f64.sqrt() + 1e-12 && q.min_angle_deg > 40.0,
        "{q}"
    );
    m.check_nondegenerate(1e-3).unwrap();
}

#[test]
fn wall_bad_input_names_the_parameter() {
    let e = channel(1.0, -2.0, 1.0, [0.0; 2], 0.1)
        .unwrap_err()
        .to_string();
    assert!(e.contains("width") && e.contains("-2"), "{e}");
    let e = channel(1.0, 1.0, 1.0, [0.0; 2], 1e-5)
        .unwrap_err()
        .to_string();
    assert!(e.contains("edge_length"), "{e}");
    let e = plane_patch([0.0; 3], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0], 0.1)
        .unwrap_err()
        .to_string();
    assert!(e.contains("parallel"), "{e}");
    let e = plane_patch([0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], f64::NAN)
        .unwrap_err()
        .to_string();
    assert!(e.contains("edge_length"), "{e}");
}

#[test]
fn open_mesh_one_rings_run_counter_clockwise_about_the_normal() {
    // A patch with normal +z: every one-ring (closed inside, open on the boundary) turns counter-clockwise
    // about +z, and vertex_faces[v][k] is the face (v, ring[k], ring[k + 1]).
    let m = plane_patch([0.0; 3], [2.0, 0.0, 0.0], [0.0, 1.5, 0.0], 0.5).unwrap();
    let adj = m.adjacency().unwrap();
    let mut n_boundary = 0;
    for v in 0..m.n_vertices() {
        let ring = &adj.one_rings[v];
        let fans = &adj.vertex_faces[v];
        let closed = !adj.is_boundary_vertex(v);
        assert_eq!(ring.len(), fans.len() + usize::from(!closed));
        n_boundary += usize::from(!closed);
        for (k, &f) in fans.iter().enumerate() {
            let (a, b) = (ring[k], ring[(k + 1) % ring.len()]);
            let face = m.faces[f];
            let r = face.iter().position(|&i| i == v).unwrap();
            assert_eq!([face[(r + 1) % 3], face[(r + 2) % 3]], [a, b]);
            let x = m.vertices[v];
            let (ea, eb) = (sub(m.vertices[a], x), sub(m.vertices[b], x));
            assert!(ea[0] * eb[1] - ea[1] * eb[0] > 0.0);
        }
    }
    // 4 x 3 cells: 2 (4 + 3) boundary vertices and edges.
    assert_eq!(n_boundary, 14);
    assert_eq!(adj.boundary_edges().len(), 14);
}

#[test]
fn pinched_vertex_is_non_manifold() {
    // Two triangles sharing only vertex 0 (a bow tie): vertex 0 has two separate fans.
    let m = TriMesh::new(
        vec![
            [0.0; 3],
            [1.0, 0.0, 0.0],
            [1.0, 1.0, 0.0],
            [-1.0, 0.0, 0.0],
            [-1.0, -1.0, 0.0],
        ],
        vec![[0, 1, 2], [0, 3, 4]],
    );
    let e = m.adjacency().unwrap_err().to_string();
    assert!(e.contains("vertex 0") && e.contains("non-manifold"), "{e}");
}
