//! Global area and volume constraints: penalty energies with their exact forces, and a volume-drift
//! correction for time integrators (DESIGN.md section 6).
//!
//! Penalties (as in e.g. Krüger 2012, thesis, eqs. for the global area and volume constraints):
//!
//! ```text
//! W_A = (k_A/2) (A - A_0)^2 / A_0,   F_i = -k_A ((A - A_0)/A_0) dA/dx_i,
//! W_V = (k_V/2) (V - V_0)^2 / V_0,   F_i = -k_V ((V - V_0)/V_0) dV/dx_i,
//! ```
//!
//! with `k_A` a tension (force per length) and `k_V` a pressure (force per area), so that both energies
//! have the unit of energy. `A` and `V` are the discrete area and enclosed volume (see
//! [`crate::mechanics::discrete`]).

use crate::mechanics::discrete::{area_gradient, volume_gradient};
use crate::mechanics::elastic::reference::check_indices_and_coordinates;
use crate::mechanics::{ForceLaw, MechanicsError, Result, SurfaceForce};
use crate::mesh::TriMesh;
use crate::mesh::vec3::{add_scaled, dot};

/// Largest number of Newton iterations in [`correct_volume`].
pub const VOLUME_CORRECTION_MAX_ITERATIONS: usize = 50;

fn positive(name: &'static str, value: f64) -> Result<f64> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(MechanicsError::InvalidParameter {
            name,
            value,
            allowed: "must be finite and > 0",
        })
    }
}

/// Global area penalty `W_A = (k_A/2) (A - A_0)^2 / A_0` (module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AreaPenalty {
    modulus: f64,
    target_area: f64,
}

impl AreaPenalty {
    /// A penalty with modulus `k_A > 0` (force per length) and target area `A_0 > 0` (length^2).
    pub fn new(modulus: f64, target_area: f64) -> Result<Self> {
        Ok(Self {
            modulus: positive("area_penalty_modulus (k_A)", modulus)?,
            target_area: positive("target_area (A_0)", target_area)?,
        })
    }

    /// A penalty whose target is the current area of `mesh`.
    pub fn from_mesh(modulus: f64, mesh: &TriMesh) -> Result<Self> {
        check_indices_and_coordinates(mesh)?;
        Self::new(modulus, area_gradient(mesh).0)
    }

    /// The target area `A_0`.
    pub fn target_area(&self) -> f64 {
        self.target_area
    }
}

impl ForceLaw for AreaPenalty {
    fn forces(&self, mesh: &TriMesh) -> Result<SurfaceForce> {
        check_indices_and_coordinates(mesh)?;
        let (area, grad) = area_gradient(mesh);
        let strain = (area - self.target_area) / self.target_area;
        let nodal = grad
            .iter()
            .map(|&g| add_scaled([0.0; 3], -self.modulus * strain, g))
            .collect();
        let energy = 0.5 * self.modulus * strain * strain * self.target_area;
        Ok(SurfaceForce {
            nodal,
            energy: Some(energy),
        })
    }
}

/// Global volume penalty `W_V = (k_V/2) (V - V_0)^2 / V_0` (module docs); for closed meshes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VolumePenalty {
    modulus: f64,
    target_volume: f64,
}

impl VolumePenalty {
    /// A penalty with modulus `k_V > 0` (force per area) and target volume `V_0 > 0` (length^3).
    pub fn new(modulus: f64, target_volume: f64) -> Result<Self> {
        Ok(Self {
            modulus: positive("volume_penalty_modulus (k_V)", modulus)?,
            target_volume: positive("target_volume (V_0)", target_volume)?,
        })
    }

    /// A penalty whose target is the current enclosed volume of `mesh`.
    pub fn from_mesh(modulus: f64, mesh: &TriMesh) -> Result<Self> {
        check_indices_and_coordinates(mesh)?;
        Self::new(modulus, volume_gradient(mesh).0)
    }

    /// The target volume `V_0`.
    pub fn target_volume(&self) -> f64 {
        self.target_volume
    }
}

impl ForceLaw for VolumePenalty {
    fn forces(&self, mesh: &TriMesh) -> Result<SurfaceForce> {
        check_indices_and_coordinates(mesh)?;
        let (volume, grad) = volume_gradient(mesh);
        let strain = (volume - self.target_volume) / self.target_volume;
        let nodal = grad
            .iter()
            .map(|&g| add_scaled([0.0; 3], -self.modulus * strain, g))
            .collect();
        let energy = 0.5 * self.modulus * strain * strain * self.target_volume;
        Ok(SurfaceForce {
            nodal,
            energy: Some(energy),
        })
    }
}

/// Restores the enclosed volume of a closed mesh to `target_volume` by moving every vertex by the same
/// distance `delta` along its unit vertex normal `n_i` (angle-weighted, [`TriMesh::vertex_normals`]),
/// `x_i <- x_i + delta n_i`. The normals are taken once, before the move.
///
/// `V(delta)` is a cubic polynomial; `delta` is found by Newton's method with
/// `dV/d delta = sum_i n_i . dV/dx_i`, until `|V - V_0| <= tolerance V_0` (a relative tolerance of ~1e-13 is
/// reachable in f64). Returns `delta` (length). The mesh is left unchanged on error.
///
/// Errors: a non-positive target or tolerance, a non-positive current volume (open or inside-out mesh), a
/// vanishing `dV/d delta`, or no convergence in [`VOLUME_CORRECTION_MAX_ITERATIONS`] iterations.
pub fn correct_volume(mesh: &mut TriMesh, target_volume: f64, tolerance: f64) -> Result<f64> {
    positive("target_volume", target_volume)?;
    positive("tolerance", tolerance)?;
    check_indices_and_coordinates(mesh)?;
    let normals = mesh.vertex_normals();
    let original = mesh.vertices.clone();
    let (v_start, _) = volume_gradient(mesh);
    if v_start.is_nan() || v_start <= 0.0 {
        return Err(MechanicsError::Mesh(format!(
            "volume correction needs a closed, outward-oriented mesh; its volume is {v_start:e}"
        )));
    }
    let mut delta = 0.0;
    let mut residual = f64::INFINITY;
    for _ in 0..VOLUME_CORRECTION_MAX_ITERATIONS {
        for (x, (x0, n)) in mesh.vertices.iter_mut().zip(original.iter().zip(&normals)) {
            *x = add_scaled(*x0, delta, *n);
        }
        let (v, grad) = volume_gradient(mesh);
        residual = (v - target_volume) / target_volume;
        if residual.abs() <= tolerance {
            return Ok(delta);
        }
        let slope: f64 = grad.iter().zip(&normals).map(|(g, n)| dot(*g, *n)).sum();
        if !(slope.is_finite() && slope > 0.0) {
            mesh.vertices = original;
            return Err(MechanicsError::Mesh(format!(
                "volume correction: dV/d(delta) = {slope:e} is not positive"
            )));
        }
        delta -= (v - target_volume) / slope;
    }
    mesh.vertices = original;
    Err(MechanicsError::NotConverged {
        what: "volume correction (Newton on the normal displacement)",
        iterations: VOLUME_CORRECTION_MAX_ITERATIONS,
        residual,
    })
}
