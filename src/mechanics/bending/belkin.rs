//! Method D: the strong form with Belkin's heat-kernel Laplace-Beltrami operator (\[Pub1\]; Belkin,
//! Sun and Wang 2008, "Discrete Laplace operator on meshed surfaces", Proc. SoCG).
//!
//! The mesh Laplacian of a vertex field `f` at vertex `i` is
//!
//! `(L f)_i = 1/(4 pi t_i^2) sum_j Abar_j exp(-|x_j - x_i|^2 / (4 t_i)) (f_j - f_i)`,
//!
//! a quadrature over the whole surface (each triangle's area split equally among its corners gives the
//! barycentric vertex area `Abar_j`) of the heat kernel at time `t_i`. The time parameter is local, set from
//! the vertex's Meyer mixed area: `t_i = c A_i` with the factor `c` (default 1: a kernel width `sqrt(2 t_i)`
//! of about 1.3 edge lengths). The sum is cut where the kernel falls below `1e-14` of its peak.
//!
//! `L x = -2 H n` gives `H` and `n` as in method C, `L H` gives `Lap_S H`, and `K` is the angle deficit.
//! The nodal force is `F_i = f_m A_i` with the Meyer mixed area.

use std::collections::HashMap;
use std::f64::consts::PI;

use rayon::prelude::{IntoParallelIterator, ParallelIterator};

use super::cotangent_strong::curvature_from_mean_curvature_normal;
use super::stencil::{CotanLaplacian, angle_deficit_curvature, barycentric_areas};
use super::{
    BendingLaw, BendingMethod, BendingResult, HelfrichParams, assemble_strong_form, balance_result,
    impl_force_law, validate_closed_mesh,
};
use crate::mechanics::{MechanicsError, Result};
use crate::mesh::TriMesh;
use crate::mesh::vec3::norm2;

/// `ln(1/1e-14)`: the kernel cut-off in units of `4 t`.
const CUTOFF_LOG: f64 = 32.236_191_301_916_64;

/// Method D: strong form with Belkin's heat-kernel Laplace-Beltrami operator.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BelkinBending {
    /// Helfrich parameters.
    pub params: HelfrichParams,
    /// Remove the (discretisation-error sized) net force and torque after assembly with
    /// [`super::remove_net_force_and_torque`]. Default `true`; `false` gives the raw method.
    pub balance_net_load: bool,
    /// The factor `c` of the local time parameter `t_i = c A_i` (dimensionless, > 0).
    pub time_factor: f64,
}

impl BelkinBending {
    /// Method D with the default time factor `c = 1`.
    pub fn new(params: HelfrichParams) -> Self {
        Self {
            params,
            time_factor: 1.0,
            balance_net_load: true,
        }
    }

    /// Method D with the time factor `c` of `t_i = c A_i`; `c` must be finite and > 0.
    pub fn with_time_factor(params: HelfrichParams, time_factor: f64) -> Result<Self> {
        if !(time_factor.is_finite() && time_factor > 0.0) {
            return Err(MechanicsError::InvalidParameter {
                name: "time_factor",
                value: time_factor,
                allowed: "Belkin time factor c (t_i = c A_i) must be finite and > 0",
            });
        }
        Ok(Self {
            params,
            time_factor,
            balance_net_load: true,
        })
    }
}

/// Belkin's heat-kernel Laplace-Beltrami operator of a mesh with per-vertex times `t_i` (length^2).
#[derive(Clone, Debug)]
pub struct BelkinLaplacian {
    /// Row `i`: the pairs `(j, Abar_j exp(-|x_j - x_i|^2/(4 t_i)) / (4 pi t_i^2))` within the cut-off.
    rows: Vec<Vec<(usize, f64)>>,
}

impl BelkinLaplacian {
    /// The operator of `mesh` with local times `times` (one per vertex, > 0). Neighbours are found with a
    /// uniform cell grid of the largest cut-off radius.
    pub fn new(mesh: &TriMesh, times: &[f64]) -> Self {
        let abar = barycentric_areas(mesh);
        let tmax = times.iter().copied().fold(0.0, f64::max);
        let rc = (4.0 * tmax * CUTOFF_LOG).sqrt();
        let cell = |x: &[f64; 3]| -> [i64; 3] { x.map(|c| (c / rc).floor() as i64) };
        let mut grid: HashMap<[i64; 3], Vec<usize>> = HashMap::new();
        for (j, x) in mesh.vertices.iter().enumerate() {
            grid.entry(cell(x)).or_default().push(j);
        }
        let rows = (0..mesh.vertices.len())
            .into_par_iter()
            .map(|i| {
                let xi = mesh.vertices[i];
                let t = times[i];
                let r2max = 4.0 * t * CUTOFF_LOG;
                let norm = 1.0 / (4.0 * PI * t * t);
                let c = cell(&xi);
                let mut row = Vec::new();
                for dx in -1..=1 {
                    for dy in -1..=1 {
                        for dz in -1..=1 {
                            if let Some(list) = grid.get(&[c[0] + dx, c[1] + dy, c[2] + dz]) {
                                for &j in list {
                                    if j == i {
                                        continue;
                                    }
                                    let d = mesh.vertices[j];
                                    let r2 = norm2([d[0] - xi[0], d[1] - xi[1], d[2] - xi[2]]);
                                    if r2 <= r2max {
                                        row.push((j, norm * abar[j] * (-r2 / (4.0 * t)).exp()));
                                    }
                                }
                            }
                        }
                    }
                }
                row
            })
            .collect();
        Self { rows }
    }

    /// `L f` for a scalar vertex field.
    pub fn apply_scalar(&self, f: &[f64]) -> Vec<f64> {
        self.rows
            .iter()
            .enumerate()
            .map(|(i, row)| row.iter().map(|&(j, w)| w * (f[j] - f[i])).sum())
            .collect()
    }

    /// `L x` for a vector vertex field.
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
                acc
            })
            .collect()
    }
}

impl BendingLaw for BelkinBending {
    fn method(&self) -> BendingMethod {
        BendingMethod::BelkinD
    }

    fn params(&self) -> HelfrichParams {
        self.params
    }

    fn evaluate(&self, mesh: &TriMesh) -> Result<BendingResult> {
        validate_closed_mesh(mesh)?;
        if !(self.time_factor.is_finite() && self.time_factor > 0.0) {
            return Err(MechanicsError::InvalidParameter {
                name: "time_factor",
                value: self.time_factor,
                allowed: "Belkin time factor c (t_i = c A_i) must be finite and > 0",
            });
        }
        let areas = CotanLaplacian::new(mesh).mixed_areas;
        let times: Vec<f64> = areas.iter().map(|a| self.time_factor * a).collect();
        let lap = BelkinLaplacian::new(mesh, &times);
        let lx = lap.apply_vector(&mesh.vertices);
        let ng = mesh.vertex_normals();
        let (h, normal): (Vec<f64>, Vec<[f64; 3]>) = (0..mesh.vertices.len())
            .map(|i| curvature_from_mean_curvature_normal(lx[i], ng[i], areas[i]))
            .unzip();
        let k = angle_deficit_curvature(mesh, &areas);
        let lap_h = lap.apply_scalar(&h);
        let mut result = assemble_strong_form(&self.params, normal, h, k, lap_h, areas)?;
        if self.balance_net_load {
            balance_result(mesh, &mut result)?;
        }
        Ok(result)
    }
}

impl_force_law!(BelkinBending);
