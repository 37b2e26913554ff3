//! Geometry of a triangle mesh: face normals and areas, angle-weighted vertex normals, Meyer mixed areas,
//! surface area, enclosed volume, volume centroid, principal axes and edge lengths.
//!
//! All quantities follow from the flat triangles exactly (no curvature correction). Faces are
//! counter-clockwise seen from outside, so `(x1 - x0) x (x2 - x0)` is the outward normal times twice the area.

use nalgebra::{Matrix3, SymmetricEigen};

use super::TriMesh;
use super::adjacency::unique_edges;
use super::error::{MeshError, Result};
use super::vec3::{add, angle_between, cross, dist, dot, norm, norm2, scale, sub};

impl TriMesh {
    /// The three corner positions of face `f`.
    #[inline]
    pub fn face_points(&self, f: usize) -> [[f64; 3]; 3] {
        let [a, b, c] = self.faces[f];
        [self.vertices[a], self.vertices[b], self.vertices[c]]
    }

    /// The centroid `(x0 + x1 + x2)/3` of every face.
    pub fn face_centroids(&self) -> Vec<[f64; 3]> {
        (0..self.faces.len())
            .map(|f| {
                let [p0, p1, p2] = self.face_points(f);
                scale(add(add(p0, p1), p2), 1.0 / 3.0)
            })
            .collect()
    }

    /// `(x1 - x0) x (x2 - x0)` for every face: the outward normal scaled by twice the face area.
    pub fn face_area_vectors(&self) -> Vec<[f64; 3]> {
        (0..self.faces.len())
            .map(|f| {
                let [p0, p1, p2] = self.face_points(f);
                cross(sub(p1, p0), sub(p2, p0))
            })
            .collect()
    }

    /// Unit outward normal of every face, `(x1 - x0) x (x2 - x0) / |...|`. A degenerate (zero-area) face
    /// gets the zero vector; `check_nondegenerate` reports such faces.
    pub fn face_normals(&self) -> Vec<[f64; 3]> {
        self.face_area_vectors()
            .into_iter()
            .map(|n| {
                let l = norm(n);
                if l > 0.0 { scale(n, 1.0 / l) } else { [0.0; 3] }
            })
            .collect()
    }

    /// Area of every face, `|(x1 - x0) x (x2 - x0)| / 2` (length^2).
    pub fn face_areas(&self) -> Vec<f64> {
        self.face_area_vectors()
            .into_iter()
            .map(|n| 0.5 * norm(n))
            .collect()
    }

    /// Total surface area (length^2), the sum of the face areas.
    pub fn area(&self) -> f64 {
        self.face_areas().iter().sum()
    }

    /// Interior angles (radians) of every face at its corners 0, 1, 2.
    pub fn face_angles(&self) -> Vec<[f64; 3]> {
        (0..self.faces.len())
            .map(|f| {
                let [p0, p1, p2] = self.face_points(f);
                [
                    angle_between(sub(p1, p0), sub(p2, p0)),
                    angle_between(sub(p2, p1), sub(p0, p1)),
                    angle_between(sub(p0, p2), sub(p1, p2)),
                ]
            })
            .collect()
    }

    /// Angle-weighted unit vertex normals (Thurmer and Wuthrich 1998): the sum over incident faces of the
    /// face's interior angle at the vertex times its unit normal, normalised. A vertex with no face (or
    /// whose weighted sum vanishes) gets the zero vector.
    pub fn vertex_normals(&self) -> Vec<[f64; 3]> {
        let normals = self.face_normals();
        let angles = self.face_angles();
        let mut acc = vec![[0.0; 3]; self.vertices.len()];
        for (f, face) in self.faces.iter().enumerate() {
            for k in 0..3 {
                acc[face[k]] = add(acc[face[k]], scale(normals[f], angles[f][k]));
            }
        }
        acc.into_iter()
            .map(|n| {
                let l = norm(n);
                if l > 0.0 { scale(n, 1.0 / l) } else { [0.0; 3] }
            })
            .collect()
    }

    /// Mixed Voronoi area of every vertex (Meyer, Desbrun, Schroeder and Barr 2003, "Discrete
    /// differential-geometry operators for triangulated 2-manifolds", section 3.3 and Fig. 4).
    ///
    /// For a non-obtuse triangle each corner P receives its Voronoi part
    /// `(|PR|^2 cot Q + |PQ|^2 cot R) / 8` (eq. 7); for an obtuse triangle the obtuse corner receives half the
    /// triangle's area and the two others a quarter each. The areas therefore sum exactly to the surface area.
    pub fn mixed_areas(&self) -> Vec<f64> {
        let mut out = vec![0.0; self.vertices.len()];
        for (f, face) in self.faces.iter().enumerate() {
            let p = self.face_points(f);
            let n = cross(sub(p[1], p[0]), sub(p[2], p[0]));
            let twice_area = norm(n);
            let area = 0.5 * twice_area;
            if twice_area == 0.0 {
                continue;
            }
            // cot at corner k = (e1 . e2) / |e1 x e2| with e1, e2 the edges leaving corner k.
            let mut cot = [0.0; 3];
            let mut obtuse = None;
            for k in 0..3 {
                let e1 = sub(p[(k + 1) % 3], p[k]);
                let e2 = sub(p[(k + 2) % 3], p[k]);
                let d = dot(e1, e2);
                cot[k] = d / twice_area;
                if d < 0.0 {
                    obtuse = Some(k);
                }
            }
            match obtuse {
                None => {
                    for k in 0..3 {
                        let q = (k + 1) % 3;
                        let r = (k + 2) % 3;
                        // |PR|^2 cot Q + |PQ|^2 cot R
                        out[face[k]] += (norm2(sub(p[r], p[k])) * cot[q]
                            + norm2(sub(p[q], p[k])) * cot[r])
                            / 8.0;
                    }
                }
                Some(o) => {
                    for k in 0..3 {
                        out[face[k]] += if k == o { 0.5 * area } else { 0.25 * area };
                    }
                }
            }
        }
        out
    }

    /// Enclosed volume (length^3) by the divergence theorem, `sum_f x0 . (x1 x x2) / 6`, with positions taken
    /// relative to the vertex mean to limit cancellation. Positive for a closed, outward-oriented mesh;
    /// meaningless for an open one.
    pub fn volume(&self) -> f64 {
        let o = self.vertex_mean();
        self.faces
            .iter()
            .map(|&[a, b, c]| {
                let p0 = sub(self.vertices[a], o);
                let p1 = sub(self.vertices[b], o);
                let p2 = sub(self.vertices[c], o);
                dot(p0, cross(p1, p2))
            })
            .sum::<f64>()
            / 6.0
    }

    /// The arithmetic mean of the vertex positions (not a physical centroid; see [`TriMesh::centroid`]).
    pub fn vertex_mean(&self) -> [f64; 3] {
        if self.vertices.is_empty() {
            return [0.0; 3];
        }
        let s = self.vertices.iter().fold([0.0; 3], |acc, &v| add(acc, v));
        scale(s, 1.0 / self.vertices.len() as f64)
    }

    /// Volume centroid of a closed mesh: the solid is split into tetrahedra (o, x0, x1, x2) with o the vertex
    /// mean, each weighted by its signed volume, centroid `(o + x0 + x1 + x2)/4`. For a zero-volume (or
    /// open, cancelling) mesh it falls back to the vertex mean; use [`TriMesh::try_centroid`] to get an error.
    pub fn centroid(&self) -> [f64; 3] {
        self.try_centroid().unwrap_or_else(|_| self.vertex_mean())
    }

    /// Volume centroid as [`TriMesh::centroid`], with an error when the enclosed volume is not positive.
    pub fn try_centroid(&self) -> Result<[f64; 3]> {
        let o = self.vertex_mean();
        let mut vol = 0.0;
        let mut m = [0.0; 3];
        for &[a, b, c] in &self.faces {
            let p0 = sub(self.vertices[a], o);
            let p1 = sub(self.vertices[b], o);
            let p2 = sub(self.vertices[c], o);
            let v = dot(p0, cross(p1, p2)) / 6.0;
            vol += v;
            m = add(m, scale(add(add(p0, p1), p2), v / 4.0));
        }
        if !(vol.is_finite() && vol > 0.0) {
            return Err(MeshError::ZeroVolume {
                volume: vol,
                needed: "the volume centroid",
            });
        }
        Ok(add(o, scale(m, 1.0 / vol)))
    }

    /// The second moment `int (x - c)(x - c)^T dV` of the enclosed solid about its centroid `c`
    /// (length^5), summed over the tetrahedra (c, x0, x1, x2): for a tetrahedron with corners `v_i` relative
    /// to c, `(V/20) (sum_i v_i v_i^T + (sum_i v_i)(sum_i v_i)^T)`.
    pub fn second_moment(&self) -> Result<[[f64; 3]; 3]> {
        let c = self.try_centroid()?;
        let mut s = [[0.0; 3]; 3];
        for &[a, b, cc] in &self.faces {
            let v = [
                sub(self.vertices[a], c),
                sub(self.vertices[b], c),
                sub(self.vertices[cc], c),
            ];
            let vol = dot(v[0], cross(v[1], v[2])) / 6.0;
            // The fourth corner is the centroid itself (zero vector).
            let sum = add(add(v[0], v[1]), v[2]);
            for i in 0..3 {
                for j in 0..3 {
                    let vv: f64 = v.iter().map(|p| p[i] * p[j]).sum();
                    s[i][j] += vol / 20.0 * (vv + sum[i] * sum[j]);
                }
            }
        }
        Ok(s)
    }

    /// Principal moments and axes of the enclosed solid with unit density: the eigenvalues (ascending,
    /// length^5) and unit eigenvectors of the inertia tensor `I = tr(S) 1 - S`, with S the
    /// [`TriMesh::second_moment`] about the volume centroid. `axes[k]` belongs to `moments[k]`; the axes form
    /// a right-handed orthonormal frame. For a prolate spheroid the symmetry axis comes first (smallest
    /// moment). An open or zero-volume mesh returns zeros and the identity frame; use
    /// [`TriMesh::try_principal_axes`] to get an error instead.
    pub fn principal_axes(&self) -> ([f64; 3], [[f64; 3]; 3]) {
        self.try_principal_axes().unwrap_or((
            [0.0; 3],
            [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        ))
    }

    /// [`TriMesh::principal_axes`] with an error when the mesh encloses no positive volume.
    pub fn try_principal_axes(&self) -> Result<([f64; 3], [[f64; 3]; 3])> {
        let s = self.second_moment()?;
        let tr = s[0][0] + s[1][1] + s[2][2];
        let inertia = Matrix3::from_fn(|i, j| if i == j { tr - s[i][j] } else { -s[i][j] });
        let eig = SymmetricEigen::new(inertia);
        let mut idx = [0usize, 1, 2];
        idx.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
        let moments = [
            eig.eigenvalues[idx[0]],
            eig.eigenvalues[idx[1]],
            eig.eigenvalues[idx[2]],
        ];
        let col = |k: usize| {
            let c = eig.eigenvectors.column(idx[k]);
            [c[0], c[1], c[2]]
        };
        let a0 = col(0);
        let a1 = col(1);
        let a2 = cross(a0, a1);
        Ok((moments, [a0, a1, a2]))
    }

    /// Length of every unique (undirected) edge, in the order of [`super::Adjacency::edges`]: edges sorted by
    /// (smaller vertex index, larger vertex index).
    pub fn edge_lengths(&self) -> Vec<f64> {
        unique_edges(&self.faces)
            .into_iter()
            .map(|[a, b]| dist(self.vertices[a], self.vertices[b]))
            .collect()
    }
}
