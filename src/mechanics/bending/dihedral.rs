//! Method A: dihedral angles, force formulation (\[Pub1\]; Gompper and Kroll 1996, J. Phys. I
//! France 6, 1305; the dihedral form used by Fedosov et al. and many others, seed thesis chapter 4.3.2.1).
//!
//! The discrete energy is
//!
//! `E_A = kt sum_e (1 - cos theta_e) - 2 kappa_B H0 sum_e l_e theta_e + 2 kappa_B H0^2 sum_f A_f`,
//!
//! summed over the edges `e` (length `l_e`, signed dihedral angle `theta_e` between the normals of its two
//! triangles, positive where the surface is convex) and the faces `f` (area `A_f`).
//!
//! Calibration (derived here, not taken from a paper): on a lattice of equilateral triangles of edge `a` with
//! principal curvatures `c1, c2`, the dihedral angle of an edge is `theta = (a/sqrt 3) d.II.d` with `d` the
//! in-plane direction across the edge, and the three edge directions average `theta^2` exactly to
//! `(a^2/3)[(3/8)(2H)^2 - K/2]`. With `2 sqrt(3)/a^2` edges per unit area the first sum has the density
//! `(sqrt(3)/2) kt H^2 - kt K/(2 sqrt 3)`. Matching `2 kappa_B H^2` gives `kt = 4 kappa_B/sqrt(3)`; the `K`
//! term integrates to a topological constant and exerts no force on a closed surface. (With `kt = 4
//! kappa_B/sqrt 3` a sphere therefore has `E_A -> 16 pi kappa_B/3`, not the Helfrich `8 pi kappa_B`; the
//! forces are those of Helfrich.) The spontaneous-curvature terms are the exact polyhedral integrals
//! `int H dA = (1/2) sum_e l_e theta_e` (Steiner) and `int dA = sum_f A_f`, which reproduce the linear and
//! constant parts of `2 kappa_B (H - H0)^2`; the common alternative `1 - cos(theta_e - theta_0)` with a
//! preferred angle `theta_0 ~ l_e H0` gets the constant part `H0^2 A` wrong by a mesh-dependent factor (an
//! area-dependent tension), so it is not used.
//!
//! The nodal force `F = -dE_A/dx` is exact: each edge term depends on the four vertices of its two
//! triangles and is differentiated by forward-mode automatic differentiation ([`super::scalar::Dual`]).

use rayon::prelude::{IntoParallelIterator, ParallelIterator};

use super::cotangent_energy::stencil_gradient;
use super::scalar::{Real, V3, cross3, dot3, norm3, scale3, sub3};
use super::stencil::{CotanLaplacian, angle_deficit_curvature};
use super::{
    BendingLaw, BendingMethod, BendingResult, CurvatureFields, HelfrichParams, check_finite_forces,
    impl_force_law, validate_closed_mesh,
};
use crate::mechanics::{Result, SurfaceForce};
use crate::mesh::{Adjacency, TriMesh};

/// Method A: dihedral-angle energy, exact gradient.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DihedralBending {
    /// Helfrich parameters.
    pub params: HelfrichParams,
}

impl DihedralBending {
    /// Method A with the given parameters.
    pub fn new(params: HelfrichParams) -> Self {
        Self { params }
    }

    /// The dihedral modulus `kt = 4 kappa_B / sqrt(3)` (energy), see the module documentation.
    pub fn dihedral_modulus(&self) -> f64 {
        4.0 * self.params.kappa_b / 3.0_f64.sqrt()
    }
}

/// The four vertices of an interior edge: `[i, j, k, l]` with the first face `(i, j, k)` running `i -> j`
/// and the second `(j, i, l)` running `j -> i`.
fn edge_quad(mesh: &TriMesh, adj: &Adjacency, e: usize) -> [usize; 4] {
    let edge = &adj.edges[e];
    let [i, j] = edge.vertices;
    let third = |f: Option<usize>| -> usize {
        let face = mesh.faces[f.unwrap_or(0)];
        *face.iter().find(|&&v| v != i && v != j).unwrap_or(&face[0])
    };
    [i, j, third(edge.faces[0]), third(edge.faces[1])]
}

/// `(theta_e, 1 - cos theta_e, l_e)` for the quad `x = [x_i, x_j, x_k, x_l]` (see [`edge_quad`]).
fn edge_angle<T: Real>(x: &[V3<T>]) -> (T, T, T) {
    let eij = sub3(x[1], x[0]);
    let n1 = cross3(eij, sub3(x[2], x[0]));
    let n2 = cross3(sub3(x[0], x[1]), sub3(x[3], x[1]));
    let n1 = scale3(n1, T::cst(1.0) / norm3(n1));
    let n2 = scale3(n2, T::cst(1.0) / norm3(n2));
    let l = norm3(eij);
    let c = dot3(n1, n2);
    let s = dot3(cross3(n1, n2), eij) / l;
    (s.atan2(c), T::cst(1.0) - c, l)
}

impl DihedralBending {
    /// Energy of one edge quad (without the face-area term).
    fn edge_term<T: Real>(&self, x: &[V3<T>]) -> T {
        let (theta, one_minus_cos, l) = edge_angle(x);
        let kt = self.dihedral_modulus();
        one_minus_cos * kt - l * theta * (2.0 * self.params.kappa_b * self.params.h0)
    }

    /// Energy of one face (the `2 kappa_B H0^2 A_f` term).
    fn face_term<T: Real>(&self, x: &[V3<T>]) -> T {
        let a = norm3(cross3(sub3(x[1], x[0]), sub3(x[2], x[0]))) * 0.5;
        a * (2.0 * self.params.kappa_b * self.params.h0 * self.params.h0)
    }

    /// The discrete energy `E_A` alone (energy units). Used for finite-difference checks.
    pub fn energy(&self, mesh: &TriMesh) -> Result<f64> {
        let adj = validate_closed_mesh(mesh)?;
        let edges: f64 = (0..adj.edges.len())
            .map(|e| {
                let q = edge_quad(mesh, &adj, e);
                let x: Vec<V3<f64>> = q.iter().map(|&v| mesh.vertices[v]).collect();
                self.edge_term(&x)
            })
            .sum();
        let faces: f64 = mesh
            .faces
            .iter()
            .map(|f| {
                let x: Vec<V3<f64>> = f.iter().map(|&v| mesh.vertices[v]).collect();
                self.face_term(&x)
            })
            .sum();
        Ok(edges + faces)
    }
}

impl BendingLaw for DihedralBending {
    fn method(&self) -> BendingMethod {
        BendingMethod::DihedralA
    }

    fn params(&self) -> HelfrichParams {
        self.params
    }

    fn evaluate(&self, mesh: &TriMesh) -> Result<BendingResult> {
        let adj = validate_closed_mesh(mesh)?;
        let n = mesh.vertices.len();
        let edge_terms: Vec<_> = (0..adj.edges.len())
            .into_par_iter()
            .map(|e| {
                let q = edge_quad(mesh, &adj, e);
                let x: Vec<V3<f64>> = q.iter().map(|&v| mesh.vertices[v]).collect();
                let (theta, _, l) = edge_angle(&x);
                let (energy, grad) = stencil_gradient(mesh, &q, |x| self.edge_term(x));
                (q, energy, grad, l * theta)
            })
            .collect();
        let with_area = self.params.h0 != 0.0;
        let face_terms: Vec<_> = if with_area {
            mesh.faces
                .clone()
                .into_par_iter()
                .map(|f| {
                    let (energy, grad) = stencil_gradient(mesh, &f, |x| self.face_term(x));
                    (f, energy, grad)
                })
                .collect()
        } else {
            Vec::new()
        };
        let mut nodal = vec![[0.0; 3]; n];
        let mut energy = 0.0;
        // (1/4) sum over the edges at a vertex of l_e theta_e: each edge's integrated mean curvature
        // (1/2) l_e theta_e split between its two end vertices.
        let mut int_h = vec![0.0; n];
        for (q, e, grad, lt) in &edge_terms {
            energy += e;
            int_h[q[0]] += 0.25 * lt;
            int_h[q[1]] += 0.25 * lt;
            for (g, d) in q.iter().zip(grad) {
                for c in 0..3 {
                    nodal[*g][c] -= d[c];
                }
            }
        }
        for (f, e, grad) in &face_terms {
            energy += e;
            for (g, d) in f.iter().zip(grad) {
                for c in 0..3 {
                    nodal[*g][c] -= d[c];
                }
            }
        }
        check_finite_forces(&nodal)?;
        let lap = CotanLaplacian::new(mesh);
        let areas = lap.mixed_areas.clone();
        let h: Vec<f64> = int_h.iter().zip(&areas).map(|(ih, a)| ih / a).collect();
        let k = angle_deficit_curvature(mesh, &areas);
        let lap_h = lap.apply_scalar(&h);
        let force_density = nodal
            .iter()
            .zip(&areas)
            .map(|(f, a)| f.map(|c| c / a))
            .collect();
        Ok(BendingResult {
            force: SurfaceForce {
                nodal,
                energy: Some(energy),
            },
            fields: CurvatureFields {
                normal: mesh.vertex_normals(),
                mean_curvature: h,
                gaussian_curvature: k,
                laplacian_mean_curvature: lap_h,
                vertex_areas: areas,
                force_density,
            },
        })
    }
}

impl_force_law!(DihedralBending);
