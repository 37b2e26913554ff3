//! Method C: the strong form of the Helfrich force density with Meyer's cotangent Laplace-Beltrami operator
//! (\[Pub1\]; Meyer, Desbrun, Schroeder and Barr 2003). The production default.
//!
//! At every vertex: the mean-curvature normal `Lap_S x = -2 H n` from the cotangent operator gives `H` and
//! `n` (eq. 4.4 of the seed thesis), `K` is the angle deficit over the mixed area, and `Lap_S H` is the same
//! cotangent operator applied to the vertex values of `H`. Then
//! `f_m = 2 kappa_B [Lap_S H + 2 (H - H0)(H^2 - K + H H0)] n` and the nodal force is `F_i = f_m A_i`.

use super::stencil::{CotanLaplacian, angle_deficit_curvature};
use super::{
    BendingLaw, BendingMethod, BendingResult, HelfrichParams, assemble_strong_form, balance_result,
    impl_force_law, validate_closed_mesh,
};
use crate::mechanics::Result;
use crate::mesh::TriMesh;
use crate::mesh::vec3::{dot, norm};

/// Below this value of `|Lap_S x| sqrt(A_i)` (a curvature radius of a million local mesh lengths) the
/// vertex counts as flat: the mean-curvature normal has no direction, and the angle-weighted vertex normal is
/// used instead.
pub const FLAT_THRESHOLD: f64 = 1e-6;

/// Method C: strong form with the cotangent Laplace-Beltrami operator.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CotangentStrongBending {
    /// Helfrich parameters.
    pub params: HelfrichParams,
    /// Remove the (discretisation-error sized) net force and torque after assembly with
    /// [`super::remove_net_force_and_torque`]. Default `true`; `false` gives the raw method.
    pub balance_net_load: bool,
}

impl CotangentStrongBending {
    /// Method C with the given parameters.
    pub fn new(params: HelfrichParams) -> Self {
        Self {
            params,
            balance_net_load: true,
        }
    }
}

/// Mean curvature and normal from the mean-curvature normal `lx = Lap_S x = -2 H n`: `H = s |lx| / 2` and
/// `n = -s lx / |lx|`, with the sign `s` that puts `n` on the side of the geometric normal `ng`. At a flat
/// vertex (see [`FLAT_THRESHOLD`]) `n = ng` and `H = -(lx . ng)/2`.
pub fn curvature_from_mean_curvature_normal(
    lx: [f64; 3],
    ng: [f64; 3],
    area: f64,
) -> (f64, [f64; 3]) {
    let l = norm(lx);
    if l * area.sqrt() < FLAT_THRESHOLD {
        return (-0.5 * dot(lx, ng), ng);
    }
    let s = if dot(lx, ng) <= 0.0 { 1.0 } else { -1.0 };
    (0.5 * s * l, lx.map(|c| -s * c / l))
}

impl BendingLaw for CotangentStrongBending {
    fn method(&self) -> BendingMethod {
        BendingMethod::CotangentStrongC
    }

    fn params(&self) -> HelfrichParams {
        self.params
    }

    fn evaluate(&self, mesh: &TriMesh) -> Result<BendingResult> {
        validate_closed_mesh(mesh)?;
        let lap = CotanLaplacian::new(mesh);
        let areas = lap.mixed_areas.clone();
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

impl_force_law!(CotangentStrongBending);
