//! Discrete differential geometry on flat triangles shared by the bending methods: per-triangle cotangents,
//! Meyer mixed areas and mean-curvature-normal contributions (generic over [`Real`] so that methods A and B
//! can differentiate them exactly), the cotangent Laplace-Beltrami operator and the angle-deficit Gaussian
//! curvature.
//!
//! References: Meyer, Desbrun, Schroeder and Barr 2003, "Discrete differential-geometry operators for
//! triangulated 2-manifolds": eq. 7 and Fig. 4 for the Voronoi and mixed areas, eq. 8 for the
//! mean-curvature normal, and their angle-deficit Gaussian curvature.

use std::f64::consts::PI;

use super::scalar::{Real, V3, cross3, dot3, norm3, scale3, sub3};
use crate::mesh::TriMesh;

/// Cotangents, area and Meyer mixed-area shares of one flat triangle with corners `p[0], p[1], p[2]`
/// (counter-clockwise seen from outside).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Triangle<T> {
    /// `(p1 - p0) x (p2 - p0)`: outward normal times twice the area.
    pub area_vector: V3<T>,
    /// The triangle's area.
    pub area: T,
    /// Cotangent of the interior angle at each corner.
    pub cot: [T; 3],
    /// The Meyer mixed area share of each corner: Voronoi part `(|PR|^2 cot Q + |PQ|^2 cot R)/8` for a
    /// non-obtuse triangle, else half the area to the obtuse corner and a quarter to the others.
    pub mixed: [T; 3],
}

impl<T: Real> Triangle<T> {
    /// The geometry of the triangle `p`.
    #[inline]
    pub fn new(p: [V3<T>; 3]) -> Self {
        let area_vector = cross3(sub3(p[1], p[0]), sub3(p[2], p[0]));
        let twice = norm3(area_vector);
        let area = twice * 0.5;
        let mut cot = [T::cst(0.0); 3];
        let mut obtuse = None;
        for k in 0..3 {
            let e1 = sub3(p[(k + 1) % 3], p[k]);
            let e2 = sub3(p[(k + 2) % 3], p[k]);
            let d = dot3(e1, e2);
            cot[k] = d / twice;
            if d.val() < 0.0 {
                obtuse = Some(k);
            }
        }
        let mixed = match obtuse {
            None => {
                let mut m = [T::cst(0.0); 3];
                for k in 0..3 {
                    let q = (k + 1) % 3;
                    let r = (k + 2) % 3;
                    let pr = sub3(p[r], p[k]);
                    let pq = sub3(p[q], p[k]);
                    m[k] = (dot3(pr, pr) * cot[q] + dot3(pq, pq) * cot[r]) * 0.125;
                }
                m
            }
            Some(o) => {
                let mut m = [area * 0.25; 3];
                m[o] = area * 0.5;
                m
            }
        };
        Self {
            area_vector,
            area,
            cot,
            mixed,
        }
    }

    /// This triangle's contribution to `2 A_k (Lap_S x)_k` at corner `k` of the cotangent formula
    /// `(Lap_S x)_i = (1/(2 A_i)) sum_j (cot a_ij + cot b_ij)(x_j - x_i)`:
    /// `cot_r (p_q - p_k) + cot_q (p_r - p_k)` with `q = k+1`, `r = k+2`.
    #[inline]
    pub fn laplacian_share(&self, p: &[V3<T>; 3], k: usize) -> V3<T> {
        let q = (k + 1) % 3;
        let r = (k + 2) % 3;
        let a = scale3(sub3(p[q], p[k]), self.cot[r]);
        let b = scale3(sub3(p[r], p[k]), self.cot[q]);
        [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
    }
}

/// The cotangent Laplace-Beltrami operator of a closed triangle mesh (Meyer et al. 2003, eq. 8):
/// `(Lap_S f)_i = (1/A_i) sum_j w_ij (f_j - f_i)` with `w_ij = (cot a_ij + cot b_ij)/2` and `A_i` the mixed
/// area. Unit: 1/length^2 times the unit of `f`.
#[derive(Clone, Debug)]
pub struct CotanLaplacian {
    /// Meyer mixed area `A_i` of every vertex (length^2).
    pub mixed_areas: Vec<f64>,
    /// Row `i`: the pairs `(j, w_ij)`, one per incident face side (a neighbour appears once per face).
    rows: Vec<Vec<(usize, f64)>>,
}

impl CotanLaplacian {
    /// Builds the operator of `mesh` (faces must be valid; the caller checks non-degeneracy).
    pub fn new(mesh: &TriMesh) -> Self {
        let n = mesh.vertices.len();
        let mut mixed_areas = vec![0.0; n];
        let mut rows: Vec<Vec<(usize, f64)>> = vec![Vec::with_capacity(12); n];
        for face in &mesh.faces {
            let p = face.map(|v| mesh.vertices[v]);
            let t = Triangle::<f64>::new(p);
            for k in 0..3 {
                let q = (k + 1) % 3;
                let r = (k + 2) % 3;
                mixed_areas[face[k]] += t.mixed[k];
                rows[face[k]].push((face[q], 0.5 * t.cot[r]));
                rows[face[k]].push((face[r], 0.5 * t.cot[q]));
            }
        }
        Self { mixed_areas, rows }
    }

    /// `Lap_S f` at every vertex for a scalar vertex field `f`.
    pub fn apply_scalar(&self, f: &[f64]) -> Vec<f64> {
        self.rows
            .iter()
            .enumerate()
            .map(|(i, row)| {
                row.iter().map(|&(j, w)| w * (f[j] - f[i])).sum::<f64>() / self.mixed_areas[i]
            })
            .collect()
    }

    /// `Lap_S x` at every vertex for a vector vertex field `x` (for the positions: `-2 H n`).
    pub fn apply_vector(&self, x: &[[f64; 3]]) -> Vec<[f64; 3]> {
        self.rows
            .iter()
            .enumerate()
            .map(|(i, row)| {
                let mut acc = [0.0; 3];
                for &(j, w) in row {
                    for c in 0..3 {
                        acc[c] += w * (x[j][c] - x[i][c]);
                    }
                }
                acc.map(|a| a / self.mixed_areas[i])
            })
            .collect()
    }
}

/// Gaussian curvature by the angle deficit, `K_i = (2 pi - sum_f theta_f,i) / A_i` (Meyer et al. 2003,
/// the angle-deficit formula), with `A_i` the given vertex areas. Unit: 1/length^2. For a closed mesh
/// `sum_i K_i A_i = 2 pi chi` exactly (discrete Gauss-Bonnet).
pub fn angle_deficit_curvature(mesh: &TriMesh, areas: &[f64]) -> Vec<f64> {
    let mut deficit = vec![2.0 * PI; mesh.vertices.len()];
    for face in &mesh.faces {
        let p = face.map(|v| mesh.vertices[v]);
        for k in 0..3 {
            let e1 = sub3(p[(k + 1) % 3], p[k]);
            let e2 = sub3(p[(k + 2) % 3], p[k]);
            deficit[face[k]] -= norm3(cross3(e1, e2)).atan2(dot3(e1, e2));
        }
    }
    deficit.iter().zip(areas).map(|(d, a)| d / a).collect()
}

/// The barycentric vertex area `sum_{f ni i} A_f / 3` of every vertex (length^2).
pub fn barycentric_areas(mesh: &TriMesh) -> Vec<f64> {
    let mut out = vec![0.0; mesh.vertices.len()];
    for face in &mesh.faces {
        let p = face.map(|v| mesh.vertices[v]);
        let a = 0.5 * norm3(cross3(sub3(p[1], p[0]), sub3(p[2], p[0])));
        for &v in face {
            out[v] += a / 3.0;
        }
    }
    out
}
