//! Method B: the cotangent discretisation of the Helfrich energy, differentiated exactly (\[Pub1\];
//! the mean-curvature normal of Meyer et al. 2003).
//!
//! The discrete energy is `E_B = sum_i 2 kappa_B (H_i - H0)^2 A_i`, with `A_i` the Meyer mixed area and the
//! signed mean curvature `H_i = -(1/2) (Lap_S x)_i . nhat_i` from the cotangent mean-curvature normal
//! `(Lap_S x)_i = (1/(2 A_i)) sum_j (cot a_ij + cot b_ij)(x_j - x_i)` projected on the area-weighted vertex
//! normal `nhat_i = N_i/|N_i|`, `N_i = sum_{f ni i} (x_1 - x_0) x (x_2 - x_0)`. The projection keeps the
//! energy smooth where `H_i` changes sign (the variant `|Lap_S x|/2` has a kink at `Lap_S x = 0` as soon as
//! `H0 != 0`). The nodal force is `F = -dE_B/dx`, computed exactly: each vertex term depends only on the
//! vertex and its one-ring, and its gradient is taken by forward-mode automatic differentiation
//! ([`super::scalar::Dual`]) over the coordinates of that stencil, which is the chain rule applied exactly.

use rayon::prelude::{IntoParallelIterator, ParallelIterator};

use super::scalar::{Dual, Real, V3, add3, dot3, norm3, scale3};
use super::stencil::{CotanLaplacian, Triangle, angle_deficit_curvature};
use super::{
    BendingLaw, BendingMethod, BendingResult, CurvatureFields, HelfrichParams, check_finite_forces,
    impl_force_law, validate_closed_mesh,
};
use crate::mechanics::{Result, SurfaceForce};
use crate::mesh::TriMesh;

/// Number of coordinates differentiated per forward-mode pass.
const LANES: usize = 12;

/// Method B: cotangent energy, exact gradient.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CotangentEnergyBending {
    /// Helfrich parameters.
    pub params: HelfrichParams,
}

impl CotangentEnergyBending {
    /// Method B with the given parameters.
    pub fn new(params: HelfrichParams) -> Self {
        Self { params }
    }
}

/// The vertex term of `E_B` for the stencil `xs` (`xs[0]` the vertex, the rest its ring) and the stencil's
/// faces rotated so that local vertex 0 comes first. Returns `(E_i, H_i, A_i, nhat_i)`.
fn vertex_term<T: Real>(
    xs: &[V3<T>],
    faces: &[[usize; 3]],
    params: &HelfrichParams,
) -> (T, T, T, V3<T>) {
    let zero = T::cst(0.0);
    let mut area = zero;
    let mut lap2a = [zero; 3];
    let mut nsum = [zero; 3];
    for f in faces {
        let p = [xs[f[0]], xs[f[1]], xs[f[2]]];
        let t = Triangle::new(p);
        area = area + t.mixed[0];
        lap2a = add3(lap2a, t.laplacian_share(&p, 0));
        nsum = add3(nsum, t.area_vector);
    }
    let nhat = scale3(nsum, T::cst(1.0) / norm3(nsum));
    // H = -(1/2) Lap x . n, Lap x = lap2a / (2 A)
    let h = -dot3(lap2a, nhat) / (area * 4.0);
    let dh = h - T::cst(params.h0);
    let e = dh * dh * area * (2.0 * params.kappa_b);
    (e, h, area, nhat)
}

/// The stencil of vertex `i`: local vertex list (vertex first) and faces in local indices, rotated so that
/// the vertex is corner 0.
pub(crate) fn vertex_stencil(
    mesh: &TriMesh,
    i: usize,
    vertex_faces: &[usize],
) -> (Vec<usize>, Vec<[usize; 3]>) {
    let mut verts = vec![i];
    let local = |g: usize, verts: &mut Vec<usize>| -> usize {
        match verts.iter().position(|&v| v == g) {
            Some(p) => p,
            None => {
                verts.push(g);
                verts.len() - 1
            }
        }
    };
    let mut faces = Vec::with_capacity(vertex_faces.len());
    for &f in vertex_faces {
        let face = mesh.faces[f];
        let k = face.iter().position(|&v| v == i).unwrap_or(0);
        let rot = [face[k], face[(k + 1) % 3], face[(k + 2) % 3]];
        faces.push(rot.map(|g| local(g, &mut verts)));
    }
    (verts, faces)
}

/// Exact gradient of a stencil function `term` with respect to the coordinates of `verts`, by passes of
/// `LANES` seeded coordinates. Returns the value and the gradient per stencil vertex.
pub(crate) fn stencil_gradient<F>(mesh: &TriMesh, verts: &[usize], term: F) -> (f64, Vec<[f64; 3]>)
where
    F: Fn(&[V3<Dual<LANES>>]) -> Dual<LANES>,
{
    let nvar = 3 * verts.len();
    let mut grad = vec![[0.0; 3]; verts.len()];
    let mut value = 0.0;
    let mut start = 0;
    while start < nvar {
        let xs: Vec<V3<Dual<LANES>>> = verts
            .iter()
            .enumerate()
            .map(|(l, &g)| {
                let x = mesh.vertices[g];
                [0, 1, 2].map(|c| {
                    let idx = 3 * l + c;
                    if idx >= start && idx < start + LANES {
                        Dual::var(x[c], idx - start)
                    } else {
                        Dual::cst(x[c])
                    }
                })
            })
            .collect();
        let e = term(&xs);
        value = e.v;
        for (lane, d) in e.d.iter().enumerate() {
            let idx = start + lane;
            if idx < nvar {
                grad[idx / 3][idx % 3] = *d;
            }
        }
        start += LANES;
    }
    (value, grad)
}

impl CotangentEnergyBending {
    /// The discrete energy `E_B` alone (energy units), without forces. Used for finite-difference checks.
    pub fn energy(&self, mesh: &TriMesh) -> Result<f64> {
        let adj = validate_closed_mesh(mesh)?;
        Ok((0..mesh.vertices.len())
            .map(|i| {
                let (verts, faces) = vertex_stencil(mesh, i, &adj.vertex_faces[i]);
                let xs: Vec<V3<f64>> = verts.iter().map(|&g| mesh.vertices[g]).collect();
                vertex_term(&xs, &faces, &self.params).0
            })
            .sum())
    }
}

impl BendingLaw for CotangentEnergyBending {
    fn method(&self) -> BendingMethod {
        BendingMethod::CotangentEnergyB
    }

    fn params(&self) -> HelfrichParams {
        self.params
    }

    fn evaluate(&self, mesh: &TriMesh) -> Result<BendingResult> {
        let adj = validate_closed_mesh(mesh)?;
        let n = mesh.vertices.len();
        let params = self.params;
        let terms: Vec<_> = (0..n)
            .into_par_iter()
            .map(|i| {
                let (verts, faces) = vertex_stencil(mesh, i, &adj.vertex_faces[i]);
                let xs: Vec<V3<f64>> = verts.iter().map(|&g| mesh.vertices[g]).collect();
                let (_, h, a, nhat) = vertex_term(&xs, &faces, &params);
                let (e, grad) =
                    stencil_gradient(mesh, &verts, |x| vertex_term(x, &faces, &params).0);
                (e, h, a, nhat, verts, grad)
            })
            .collect();
        let mut nodal = vec![[0.0; 3]; n];
        let mut energy = 0.0;
        let mut h = Vec::with_capacity(n);
        let mut normal = Vec::with_capacity(n);
        for (e, hi, _, nhat, verts, grad) in &terms {
            energy += e;
            h.push(*hi);
            normal.push(*nhat);
            for (g, d) in verts.iter().zip(grad) {
                for c in 0..3 {
                    nodal[*g][c] -= d[c];
                }
            }
        }
        check_finite_forces(&nodal)?;
        let lap = CotanLaplacian::new(mesh);
        let areas = lap.mixed_areas.clone();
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
                normal,
                mean_curvature: h,
                gaussian_curvature: k,
                laplacian_mean_curvature: lap_h,
                vertex_areas: areas,
                force_density,
            },
        })
    }
}

impl_force_law!(CotangentEnergyBending);
