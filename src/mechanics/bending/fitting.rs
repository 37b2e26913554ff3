//! Method E: the strong form with local least-squares surface fitting (\[Pub1\]; the idea of
//! Farutin, Biben and Misbah 2014, J. Comput. Phys. 275, 539, and of osculating jets, Cazals and Pouget
//! 2005, Comput. Aided Geom. Des. 22, 121).
//!
//! At every vertex `x_i`, in a local frame `(t1, t2, n)` with `n` the current normal estimate, the two-ring
//! neighbours `x_j` give tangent coordinates `(u_j, v_j)` and heights `w_j`. A cubic height function
//! `w = h(u, v)` through the vertex (9 coefficients; a quadric, 5 coefficients, when the two-ring has fewer
//! than 12 vertices) is fitted by least squares. The frame is re-aligned with the fitted normal
//! `(n - h_u t1 - h_v t2)/sqrt(1 + h_u^2 + h_v^2)` and the fit repeated ([`FIT_ITERATIONS`] times, starting
//! from the angle-weighted vertex normal), so that the gradient at the vertex vanishes. The fundamental
//! forms of the graph at the vertex give the normal, `H` and `K`.
//!
//! `Lap_S H` takes a second fit: in the same frame, a quadratic `H(u, v) = p0 + p1 u + p2 v + p3 u^2 + p4 u v
//! + p5 v^2` is fitted by least squares to the values `H_j` over the vertex and its two-ring, and since the
//! frame's gradient vanishes at the vertex (so do the Christoffel symbols of the graph metric there),
//! `Lap_S H = H_uu + H_vv = 2 (p3 + p5)`. The nodal force is `F_i = f_m A_i` with the Meyer mixed area.

use nalgebra::{DMatrix, DVector};
use rayon::prelude::{IntoParallelIterator, ParallelIterator};

use super::stencil::CotanLaplacian;
use super::{
    BendingLaw, BendingMethod, BendingResult, HelfrichParams, assemble_strong_form, balance_result,
    impl_force_law, validate_closed_mesh,
};
use crate::mechanics::{MechanicsError, Result};
use crate::mesh::vec3::{cross, dot, norm, normalize, sub};
use crate::mesh::{Adjacency, TriMesh};

/// Number of fit-and-realign iterations of the local frame.
pub const FIT_ITERATIONS: usize = 4;

/// Method E: strong form with local least-squares fitting.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FittingBending {
    /// Helfrich parameters.
    pub params: HelfrichParams,
    /// Remove the (discretisation-error sized) net force and torque after assembly with
    /// [`super::remove_net_force_and_torque`]. Default `true`; `false` gives the raw method.
    pub balance_net_load: bool,
}

impl FittingBending {
    /// Method E with the given parameters.
    pub fn new(params: HelfrichParams) -> Self {
        Self {
            params,
            balance_net_load: true,
        }
    }
}

/// The local fit at one vertex.
struct LocalFit {
    /// Frame `(t1, t2, n)`, `n` the fitted unit normal.
    frame: [[f64; 3]; 3],
    /// Length scale of the tangent coordinates (mean neighbour distance).
    scale: f64,
    /// Mean curvature.
    h: f64,
    /// Gaussian curvature.
    k: f64,
}

/// The vertex and its two-ring neighbours (without the vertex).
fn two_ring(adj: &Adjacency, i: usize) -> Vec<usize> {
    let mut out: Vec<usize> = adj.one_rings[i].clone();
    for &j in &adj.one_rings[i] {
        for &m in &adj.one_rings[j] {
            if m != i && !out.contains(&m) {
                out.push(m);
            }
        }
    }
    out
}

/// An orthonormal tangent pair `(t1, t2)` with `t1 x t2 = n`.
fn tangent_frame(n: [f64; 3]) -> [[f64; 3]; 3] {
    let a = if n[0].abs() < 0.6 {
        [1.0, 0.0, 0.0]
    } else if n[1].abs() < 0.6 {
        [0.0, 1.0, 0.0]
    } else {
        [0.0, 0.0, 1.0]
    };
    let t1 = normalize(cross(a, n)).unwrap_or([1.0, 0.0, 0.0]);
    let t2 = cross(n, t1);
    [t1, t2, n]
}

/// Least-squares solution of `rows . c = rhs` (SVD, relative singular-value cut `1e-12`).
fn least_squares(rows: &[Vec<f64>], rhs: &[f64]) -> Option<DVector<f64>> {
    let m = rows.len();
    let ncol = rows.first()?.len();
    let a = DMatrix::from_fn(m, ncol, |r, c| rows[r][c]);
    let b = DVector::from_column_slice(rhs);
    let svd = a.svd(true, true);
    let smax = svd.singular_values.max();
    svd.solve(&b, 1e-12 * smax).ok()
}

/// Fits the height function at vertex `i` over `ring`, starting from normal `n0`.
fn fit_vertex(mesh: &TriMesh, i: usize, ring: &[usize], n0: [f64; 3]) -> Option<LocalFit> {
    let xi = mesh.vertices[i];
    let d: Vec<[f64; 3]> = ring.iter().map(|&j| sub(mesh.vertices[j], xi)).collect();
    let scale = d.iter().map(|v| norm(*v)).sum::<f64>() / d.len() as f64;
    let cubic = ring.len() >= 12;
    let mut n = n0;
    let mut coef = DVector::zeros(if cubic { 9 } else { 5 });
    let mut frame = tangent_frame(n);
    for _ in 0..FIT_ITERATIONS {
        frame = tangent_frame(n);
        let mut rows = Vec::with_capacity(d.len());
        let mut rhs = Vec::with_capacity(d.len());
        for v in &d {
            let u = dot(*v, frame[0]) / scale;
            let w = dot(*v, frame[1]) / scale;
            let z = dot(*v, frame[2]) / scale;
            let mut row = vec![u, w, u * u, u * w, w * w];
            if cubic {
                row.extend_from_slice(&[u * u * u, u * u * w, u * w * w, w * w * w]);
            }
            rows.push(row);
            rhs.push(z);
        }
        coef = least_squares(&rows, &rhs)?;
        let (a, b) = (coef[0], coef[1]);
        let m = [0, 1, 2].map(|c| frame[2][c] - a * frame[0][c] - b * frame[1][c]);
        n = normalize(m)?;
    }
    // Fundamental forms of the last fit (whose frame normal is frame[2]).
    let (a, b) = (coef[0], coef[1]);
    let (huu, huv, hvv) = (
        2.0 * coef[2] / scale,
        coef[3] / scale,
        2.0 * coef[4] / scale,
    );
    let (e, f, g) = (1.0 + a * a, a * b, 1.0 + b * b);
    let wn = (1.0 + a * a + b * b).sqrt();
    let (l, m, nn) = (huu / wn, huv / wn, hvv / wn);
    let det = e * g - f * f;
    let h = -(e * nn - 2.0 * f * m + g * l) / (2.0 * det);
    let k = (l * nn - m * m) / det;
    let normal = normalize([0, 1, 2].map(|c| frame[2][c] - a * frame[0][c] - b * frame[1][c]))?;
    Some(LocalFit {
        frame: [frame[0], frame[1], normal],
        scale,
        h,
        k,
    })
}

/// `Lap_S H` at vertex `i` from a quadratic least-squares fit of `h` over the vertex and `ring`.
fn fit_laplacian(
    mesh: &TriMesh,
    i: usize,
    ring: &[usize],
    fit: &LocalFit,
    h: &[f64],
) -> Option<f64> {
    let xi = mesh.vertices[i];
    let mut rows = vec![vec![1.0, 0.0, 0.0, 0.0, 0.0, 0.0]];
    let mut rhs = vec![h[i]];
    for &j in ring {
        let v = sub(mesh.vertices[j], xi);
        let u = dot(v, fit.frame[0]) / fit.scale;
        let w = dot(v, fit.frame[1]) / fit.scale;
        rows.push(vec![1.0, u, w, u * u, u * w, w * w]);
        rhs.push(h[j]);
    }
    let p = least_squares(&rows, &rhs)?;
    Some(2.0 * (p[3] + p[5]) / (fit.scale * fit.scale))
}

impl BendingLaw for FittingBending {
    fn method(&self) -> BendingMethod {
        BendingMethod::FittingE
    }

    fn params(&self) -> HelfrichParams {
        self.params
    }

    fn evaluate(&self, mesh: &TriMesh) -> Result<BendingResult> {
        let adj = validate_closed_mesh(mesh)?;
        let n = mesh.vertices.len();
        let ng = mesh.vertex_normals();
        let rings: Vec<Vec<usize>> = (0..n).map(|i| two_ring(&adj, i)).collect();
        let fits: Vec<Option<LocalFit>> = (0..n)
            .into_par_iter()
            .map(|i| fit_vertex(mesh, i, &rings[i], ng[i]))
            .collect();
        let mut local = Vec::with_capacity(n);
        for (i, f) in fits.into_iter().enumerate() {
            local.push(f.ok_or_else(|| {
                MechanicsError::Mesh(format!(
                    "method E: the local surface fit at vertex {i} failed ({} two-ring neighbours; needs at \
                     least 5 not on one conic)",
                    rings[i].len()
                ))
            })?);
        }
        let h: Vec<f64> = local.iter().map(|f| f.h).collect();
        let lap_h: Vec<Option<f64>> = (0..n)
            .into_par_iter()
            .map(|i| fit_laplacian(mesh, i, &rings[i], &local[i], &h))
            .collect();
        let lap_h = lap_h
            .into_iter()
            .enumerate()
            .map(|(i, l)| {
                l.ok_or_else(|| {
                    MechanicsError::Mesh(format!("method E: the fit of H around vertex {i} failed"))
                })
            })
            .collect::<Result<Vec<f64>>>()?;
        let areas = CotanLaplacian::new(mesh).mixed_areas;
        let k: Vec<f64> = local.iter().map(|f| f.k).collect();
        let normal: Vec<[f64; 3]> = local.iter().map(|f| f.frame[2]).collect();
        let mut result = assemble_strong_form(&self.params, normal, h, k, lap_h, areas)?;
        if self.balance_net_load {
            balance_result(mesh, &mut result)?;
        }
        Ok(result)
    }
}

impl_force_law!(FittingBending);
