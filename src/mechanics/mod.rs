//! Membrane mechanics (DESIGN.md section 6): surface force laws that map a deformed mesh, its reference state
//! and parameters to nodal forces and a traction jump `Delta f`.
//!
//! Sign convention (DESIGN.md section 3): a law returns the nodal force `F_i` that the membrane exerts on the
//! fluid at vertex `i` (for an energy `W`, `F_i = -dW/dx_i`), and the traction jump is
//! `Delta f_i = -F_i / A_i` with `A_i` the Meyer mixed area of vertex `i`.
//!
//! Units: the laws work in any consistent unit system and do no conversion themselves. Inside hemobim they
//! get the internal units of `crate::config::units` (DESIGN.md section 3): lengths in `L0`, moduli and
//! tensions (kappa_S, G_s, C kappa_S, k_A, chi, sigma) in `mu0 L0/T0`, the volume-penalty modulus in
//! `mu0/T0` (a pressure), energies (and the contact strength) in `mu0 L0^3/T0`, the shell viscosity kappa_s
//! in `mu0 L0`. A nodal force then comes out in `mu0 L0^2/T0` and a traction jump in `mu0/T0`. With SI input
//! (m, N/m, J, kg/s) the output is SI (N, J, Pa).
//!
//! # Example
//!
//! A Skalak capsule stretched by 10 % along x, with a volume penalty, and its traction jump:
//!
//! ```
//! use hemobim::mechanics::constraints::VolumePenalty;
//! use hemobim::mechanics::elastic::ElasticMembrane;
//! use hemobim::mechanics::{ForceLaw, traction_jump};
//! use hemobim::mesh::{TriMesh, icosphere};
//!
//! let reference = icosphere(3, 3.91).unwrap();
//! let membrane = ElasticMembrane::skalak(&reference, 5.0, 100.0).unwrap();
//! let volume = VolumePenalty::from_mesh(1e3, &reference).unwrap();
//! let deformed = TriMesh::new(
//!     reference.vertices.iter().map(|x| [1.1 * x[0], x[1], x[2]]).collect(),
//!     reference.faces.clone(),
//! );
//! let mut force = membrane.forces(&deformed).unwrap();
//! force.add(&volume.forces(&deformed).unwrap()).unwrap();
//! let delta_f = traction_jump(&force.nodal, &deformed.mixed_areas()).unwrap();
//! assert_eq!(delta_f.len(), deformed.vertices.len());
//! assert!(force.energy.unwrap() > 0.0);
//! ```
//!
//! Modules: [`elastic`] (Skalak, neo-Hookean), [`constraints`] (area and volume penalties, volume-drift
//! correction), [`contact`] (short-range repulsion), [`intersection`] (surface-intersection check),
//! [`shell`] (Young-Laplace with constant tension or the Marmottant lipid shell), [`discrete`] (exact area
//! and volume gradients) and [`spatial`] (periodic box, spatial hash, closest point on a triangle).

pub mod bending;
pub mod constraints;
pub mod contact;
pub mod discrete;
pub mod elastic;
pub mod error;
pub mod intersection;
pub mod shell;
pub mod spatial;

pub use error::{MechanicsError, Result};

use crate::mesh::TriMesh;

/// Output of a surface force law: the nodal force on the fluid and, for energy-based laws, the energy.
#[derive(Clone, Debug, PartialEq)]
pub struct SurfaceForce {
    /// Nodal force `F_i` the membrane exerts on the fluid at each vertex (`F_i = -dW/dx_i` for an energy `W`).
    pub nodal: Vec<[f64; 3]>,
    /// The discrete energy `W` whose negative gradient is `nodal`, if the law derives from one.
    pub energy: Option<f64>,
}

impl SurfaceForce {
    /// A zero force on `n` vertices with zero energy.
    pub fn zeros(n: usize) -> Self {
        Self {
            nodal: vec![[0.0; 3]; n],
            energy: Some(0.0),
        }
    }

    /// Adds another law's output vertex by vertex; the energy stays `Some` only if both are `Some`.
    pub fn add(&mut self, other: &SurfaceForce) -> Result<()> {
        if other.nodal.len() != self.nodal.len() {
            return Err(MechanicsError::LengthMismatch {
                name: "nodal",
                got: other.nodal.len(),
                expected: self.nodal.len(),
            });
        }
        for (a, b) in self.nodal.iter_mut().zip(&other.nodal) {
            for k in 0..3 {
                a[k] += b[k];
            }
        }
        self.energy = match (self.energy, other.energy) {
            (Some(a), Some(b)) => Some(a + b),
            _ => None,
        };
        Ok(())
    }

    /// The traction jump `Delta f_i = -F_i / A_i` (see [`traction_jump`]).
    pub fn traction_jump(&self, mixed_areas: &[f64]) -> Result<Vec<[f64; 3]>> {
        traction_jump(&self.nodal, mixed_areas)
    }
}

/// The traction jump `Delta f_i = -F_i / A_i` at each vertex from the nodal force `F_i` on the fluid and the
/// vertex area `A_i` (Meyer et al. 2003 mixed Voronoi area), DESIGN.md section 3 (`f_m = -Delta f`).
///
/// Unit: force per area. Errors if the lengths differ or an area is not finite and positive.
pub fn traction_jump(nodal: &[[f64; 3]], mixed_areas: &[f64]) -> Result<Vec<[f64; 3]>> {
    if mixed_areas.len() != nodal.len() {
        return Err(MechanicsError::LengthMismatch {
            name: "mixed_areas",
            got: mixed_areas.len(),
            expected: nodal.len(),
        });
    }
    nodal
        .iter()
        .zip(mixed_areas)
        .enumerate()
        .map(|(i, (f, &a))| {
            if !(a.is_finite() && a > 0.0) {
                return Err(MechanicsError::NonPositiveVertexArea { vertex: i, area: a });
            }
            Ok([-f[0] / a, -f[1] / a, -f[2] / a])
        })
        .collect()
}

/// A surface force law: maps a deformed mesh to the nodal force on the fluid (and its energy, if any).
///
/// Parameters and reference state live in the implementing type; [`ForceLaw::forces`] sees only the current
/// configuration.
pub trait ForceLaw {
    /// Nodal force `F_i` on the fluid (and energy) for the deformed mesh `mesh`.
    fn forces(&self, mesh: &TriMesh) -> Result<SurfaceForce>;

    /// The law's energy split over the vertices, `W_i` with `sum_i W_i = W` (for output), if the law has
    /// a local energy; `None` (the default) for laws without one.
    fn vertex_energies(&self, mesh: &TriMesh) -> Result<Option<Vec<f64>>> {
        let _ = mesh;
        Ok(None)
    }
}
