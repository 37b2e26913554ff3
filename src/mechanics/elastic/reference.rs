//! The reference (stress-free) state of an elastic membrane: per-triangle metric data and the connectivity
//! that every deformed mesh must share.

use std::collections::HashMap;

use super::doubled_area_vector;
use crate::mechanics::{MechanicsError, Result};
use crate::mesh::TriMesh;
use crate::mesh::vec3::{dot, sub};

/// Reference triangles with an area below this fraction of the mean reference area are degenerate.
pub const MIN_REFERENCE_AREA_FRACTION: f64 = 1e-10;

/// Reference data of one triangle.
#[derive(Clone, Debug)]
pub(crate) struct ReferenceTriangle {
    /// `[G^11, G^12, G^22]`, the inverse of the reference metric `G_ab = E_a . E_b`.
    pub inverse_metric: [f64; 3],
    /// `det G = 4 (A^0)^2`.
    pub det_metric: f64,
    /// Reference area `A^0`.
    pub area: f64,
}

/// The stress-free shape of a membrane: connectivity, per-triangle inverse metric and area, and the
/// edge-neighbour faces used to detect inverted (folded-over) triangles.
#[derive(Clone, Debug)]
pub struct ReferenceState {
    n_vertices: usize,
    faces: Vec<[usize; 3]>,
    data: Vec<ReferenceTriangle>,
    /// Pairs of edge-adjacent faces `(t, g)`, `t < g`, whose normals agree in the reference
    /// (`n_t . n_g > 0`, dihedral fold below 90 degrees); a sign change in the deformed mesh is a fold-over.
    folds: Vec<(usize, usize)>,
}

impl ReferenceState {
    /// Precomputes the reference state of `reference`.
    ///
    /// Errors on an empty mesh, out-of-range vertex indices, non-finite coordinates, and triangles with an
    /// area below [`MIN_REFERENCE_AREA_FRACTION`] of the mean (degenerate).
    pub fn new(reference: &TriMesh) -> Result<Self> {
        check_indices_and_coordinates(reference)?;
        if reference.faces.is_empty() {
            return Err(MechanicsError::Mesh(
                "reference mesh has no triangles".into(),
            ));
        }
        let mut data = Vec::with_capacity(reference.faces.len());
        for face in &reference.faces {
            let x0 = reference.vertices[face[0]];
            let e1 = sub(reference.vertices[face[1]], x0);
            let e2 = sub(reference.vertices[face[2]], x0);
            let (g11, g12, g22) = (dot(e1, e1), dot(e1, e2), dot(e2, e2));
            let det = g11 * g22 - g12 * g12;
            data.push(ReferenceTriangle {
                inverse_metric: [g22 / det, -g12 / det, g11 / det],
                det_metric: det,
                area: 0.5 * det.max(0.0).sqrt(),
            });
        }
        let mean_area = data.iter().map(|d| d.area).sum::<f64>() / data.len() as f64;
        let min_area = MIN_REFERENCE_AREA_FRACTION * mean_area;
        for (t, d) in data.iter().enumerate() {
            if !(d.det_metric.is_finite() && d.area > min_area) {
                return Err(MechanicsError::DegenerateTriangle {
                    which: "reference",
                    face: t,
                    area: d.area,
                    min_area,
                });
            }
        }
        let area_vectors: Vec<[f64; 3]> = (0..reference.faces.len())
            .map(|t| doubled_area_vector(reference, t))
            .collect();
        let folds = edge_neighbours(&reference.faces)
            .into_iter()
            .filter(|&(t, g)| dot(area_vectors[t], area_vectors[g]) > 0.0)
            .collect();
        Ok(Self {
            n_vertices: reference.vertices.len(),
            faces: reference.faces.clone(),
            data,
            folds,
        })
    }

    /// Number of vertices of the reference mesh.
    pub fn n_vertices(&self) -> usize {
        self.n_vertices
    }

    /// The reference connectivity.
    pub fn faces(&self) -> &[[usize; 3]] {
        &self.faces
    }

    /// Reference triangle areas `A^0_T`.
    pub fn areas(&self) -> Vec<f64> {
        self.data.iter().map(|d| d.area).collect()
    }

    pub(crate) fn faces_data(&self) -> &[ReferenceTriangle] {
        &self.data
    }

    /// Checks that `mesh` has the reference connectivity (same vertex count, same faces in the same order)
    /// and finite coordinates.
    pub fn check_deformed(&self, mesh: &TriMesh) -> Result<()> {
        if mesh.vertices.len() != self.n_vertices {
            return Err(MechanicsError::ConnectivityMismatch {
                detail: format!(
                    "deformed mesh has {} vertices, reference has {}",
                    mesh.vertices.len(),
                    self.n_vertices
                ),
            });
        }
        if mesh.faces.len() != self.faces.len() {
            return Err(MechanicsError::ConnectivityMismatch {
                detail: format!(
                    "deformed mesh has {} faces, reference has {}",
                    mesh.faces.len(),
                    self.faces.len()
                ),
            });
        }
        if let Some(t) = (0..self.faces.len()).find(|&t| mesh.faces[t] != self.faces[t]) {
            return Err(MechanicsError::ConnectivityMismatch {
                detail: format!(
                    "face {t} is {:?} in the deformed mesh but {:?} in the reference",
                    mesh.faces[t], self.faces[t]
                ),
            });
        }
        check_indices_and_coordinates(mesh)
    }

    /// Checks that no triangle of `mesh` is folded over onto a neighbour: two edge-adjacent triangles whose
    /// normals agreed in the reference (`n_t . n_g > 0`) must still agree. A triangle pushed across the
    /// opposite edge, or a crease sharper than 90 degrees, fails this test.
    ///
    /// The elastic energy depends only on metrics, so it cannot see such an inversion itself.
    pub fn check_not_inverted(&self, mesh: &TriMesh) -> Result<()> {
        for &(t, g) in &self.folds {
            let s = dot(doubled_area_vector(mesh, t), doubled_area_vector(mesh, g));
            if s.is_nan() || s <= 0.0 {
                return Err(MechanicsError::InvertedTriangle {
                    face: t,
                    detail: format!(
                        "it folds over its edge-neighbour {g} (n_{t} . n_{g} = {s:e} <= 0; it was > 0 in the \
                         reference)"
                    ),
                });
            }
        }
        Ok(())
    }
}

/// Pairs `(t, g)`, `t < g`, of faces sharing an edge.
fn edge_neighbours(faces: &[[usize; 3]]) -> Vec<(usize, usize)> {
    let mut by_edge: HashMap<(usize, usize), Vec<usize>> = HashMap::new();
    for (t, f) in faces.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (f[k], f[(k + 1) % 3]);
            by_edge.entry((a.min(b), a.max(b))).or_default().push(t);
        }
    }
    let mut out = Vec::new();
    for ts in by_edge.values() {
        for (i, &t) in ts.iter().enumerate() {
            for &g in &ts[i + 1..] {
                out.push((t.min(g), t.max(g)));
            }
        }
    }
    out.sort_unstable();
    out.dedup();
    out
}

/// Errors on out-of-range face indices and non-finite vertex coordinates.
pub(crate) fn check_indices_and_coordinates(mesh: &TriMesh) -> Result<()> {
    let n = mesh.vertices.len();
    for (t, f) in mesh.faces.iter().enumerate() {
        if let Some(&v) = f.iter().find(|&&v| v >= n) {
            return Err(MechanicsError::VertexIndexOutOfRange {
                face: t,
                vertex: v,
                n_vertices: n,
            });
        }
    }
    if let Some((i, x)) = mesh
        .vertices
        .iter()
        .enumerate()
        .find(|(_, x)| x.iter().any(|c| !c.is_finite()))
    {
        return Err(MechanicsError::NonFiniteVertex {
            vertex: i,
            position: *x,
        });
    }
    Ok(())
}
