//! Bad input to the bending methods gives a clear error naming the parameter or mesh item, never a NaN
//! (issue 4 acceptance).

use hemobim::mechanics::MechanicsError;
use hemobim::mechanics::bending::{BelkinBending, BendingMethod, HelfrichParams};
use hemobim::mesh::{TriMesh, icosphere};

#[test]
fn bad_parameters_are_refused() {
    for k in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        match HelfrichParams::new(k, 0.0) {
            Err(MechanicsError::InvalidParameter { name, .. }) => assert_eq!(name, "kappa_b"),
            other => panic!("kappa_b = {k}: {other:?}"),
        }
    }
    for h0 in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        match HelfrichParams::new(1.0, h0) {
            Err(MechanicsError::InvalidParameter { name, .. }) => assert_eq!(name, "h0"),
            other => panic!("h0 = {h0}: {other:?}"),
        }
    }
    let p = HelfrichParams::new(1.0, 0.0).unwrap();
    let e = BelkinBending::with_time_factor(p, 0.0).unwrap_err();
    assert!(e.to_string().contains("time_factor"), "{e}");
}

fn all_methods_fail(mesh: &TriMesh, expect: &dyn Fn(&MechanicsError) -> bool) {
    let p = HelfrichParams::new(1.0, 0.2).unwrap();
    for m in BendingMethod::ALL {
        match m.law(p).evaluate(mesh) {
            Err(e) => assert!(expect(&e), "method {}: unexpected error {e}", m.letter()),
            Ok(r) => panic!(
                "method {} accepted a bad mesh (first force {:?})",
                m.letter(),
                r.force.nodal.first()
            ),
        }
    }
}

#[test]
fn degenerate_triangle_is_refused() {
    let mut mesh = icosphere(2, 1.0).unwrap();
    // Collapse vertex a of face 0 onto vertex b: the face has zero area.
    let [a, b, _] = mesh.faces[0];
    mesh.vertices[a] = mesh.vertices[b];
    all_methods_fail(&mesh, &|e| {
        matches!(e, MechanicsError::DegenerateTriangle { .. })
            && e.to_string().contains("degenerate")
    });
}

#[test]
fn non_finite_vertex_is_refused() {
    let mut mesh = icosphere(2, 1.0).unwrap();
    mesh.vertices[5][1] = f64::NAN;
    all_methods_fail(&mesh, &|e| {
        matches!(e, MechanicsError::NonFiniteVertex { vertex: 5, .. })
    });
}

#[test]
fn open_and_broken_meshes_are_refused() {
    let mut open = icosphere(2, 1.0).unwrap();
    open.faces.pop();
    all_methods_fail(&open, &|e| e.to_string().contains("closed surface"));
    let mut bad = icosphere(2, 1.0).unwrap();
    bad.faces[3][1] = 10_000;
    all_methods_fail(&bad, &|e| {
        matches!(
            e,
            MechanicsError::VertexIndexOutOfRange { vertex: 10_000, .. }
        )
    });
}

#[test]
fn inverted_triangles_are_refused() {
    // One face flipped: the orientation is inconsistent across its edges.
    let mut one = icosphere(2, 1.0).unwrap();
    one.faces[7].swap(1, 2);
    all_methods_fail(&one, &|e| e.to_string().contains("orient"));
    // All faces flipped: consistent but inward (negative volume).
    let mut all = icosphere(2, 1.0).unwrap();
    for f in &mut all.faces {
        f.swap(1, 2);
    }
    all_methods_fail(&all, &|e| e.to_string().contains("outward"));
}

/// A flat-faced closed mesh (a cube split into triangles) has zero mean curvature on its faces: every
/// method must return finite forces, no NaN from normalising a zero mean-curvature normal.
#[test]
fn flat_regions_give_finite_forces() {
    let v = vec![
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [1.0, 1.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, 0.0, 1.0],
        [1.0, 0.0, 1.0],
        [1.0, 1.0, 1.0],
        [0.0, 1.0, 1.0],
    ];
    let quads = [
        [0, 3, 2, 1],
        [4, 5, 6, 7],
        [0, 1, 5, 4],
        [1, 2, 6, 5],
        [2, 3, 7, 6],
        [3, 0, 4, 7],
    ];
    // Subdivide each quad into 4 triangles around its centre so every face has interior flat vertices.
    let mut vertices = v.clone();
    let mut faces = Vec::new();
    for q in quads {
        let c = [0, 1, 2].map(|k| q.iter().map(|&i| v[i][k]).sum::<f64>() / 4.0);
        vertices.push(c);
        let ci = vertices.len() - 1;
        for k in 0..4 {
            faces.push([q[k], q[(k + 1) % 4], ci]);
        }
    }
    let mesh = TriMesh::new(vertices, faces);
    mesh.adjacency().unwrap();
    let p = HelfrichParams::new(1.0, 0.5).unwrap();
    for m in BendingMethod::ALL {
        let r = m.law(p).evaluate(&mesh);
        match r {
            Ok(r) => assert!(
                r.force.nodal.iter().flatten().all(|c| c.is_finite()),
                "method {}",
                m.letter()
            ),
            // Method E may refuse a stencil too small for a fit; that must be a clear error.
            Err(e) => assert!(
                e.to_string().contains("method E"),
                "method {}: {e}",
                m.letter()
            ),
        }
    }
}
