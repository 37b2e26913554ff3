//! Helfrich bending forces by five methods (seed thesis chapter 4.3; Guckenberger, Schraml, Chen, Leonetti
//! and Gekle 2016, "On the bending algorithms for soft objects in flows", Comput. Phys. Commun. 207, 1-23,
//! here \[Pub1\]; Guckenberger and Gekle 2017, J. Phys.: Condens. Matter 29, 203001, here \[Pub2\]).
//!
//! The Helfrich energy is `E = 2 kappa_B int (H - H0)^2 dA` (the Gaussian term is a topological constant on
//! a closed surface and is dropped). Its force density on the fluid (DESIGN.md section 3) is
//!
//! `f_m = 2 kappa_B [Lap_S H + 2 (H - H0)(H^2 - K + H H0)] n`,
//!
//! with `n` the outward normal, `H = (1/2) div_S n` (positive on a sphere), `K` the Gaussian curvature and
//! `Lap_S` the Laplace-Beltrami operator. On a sphere of radius `R` this gives
//! `f_n = 4 kappa_B H0 (1 - H0 R) / R^2`, which equals `-(dE/dR) / (4 pi R^2)`: the sign is that of the
//! force the membrane exerts on the fluid, `F = -dE/dx`.
//!
//! The methods, each a type implementing [`BendingLaw`] (and [`crate::mechanics::ForceLaw`]):
//! - A [`DihedralBending`]: energy from the dihedral angles, nodal force `-dE/dx` exactly;
//! - B [`CotangentEnergyBending`]: energy from the cotangent mean-curvature normal, `-dE/dx` exactly;
//! - C [`CotangentStrongBending`]: strong form with the cotangent Laplace-Beltrami operator (the default);
//! - D [`BelkinBending`]: strong form with Belkin's heat-kernel Laplace-Beltrami operator;
//! - E [`FittingBending`]: strong form with local least-squares surface fits.
//!
//! Nodal force and force density are tied by the Meyer mixed area `A_i`: the strong-form methods return
//! `F_i = f_m(x_i) A_i`, and for every method [`CurvatureFields::force_density`] is `F_i / A_i`, so that the
//! traction jump of [`crate::mechanics::traction_jump`] is `Delta f_i = -F_i / A_i = -f_m(x_i)`.
//!
//! # Example
//!
//! The production method C on a sphere of radius 1 with `H0 = 0.5`, whose exact force density is
//! `f_n = 4 kappa_B H0 (1 - H0 R) / R^2 = 1`, and the traction jump `Delta f = -f_m` for the flow solver:
//!
//! ```
//! use hemobim::mechanics::bending::{BendingMethod, HelfrichParams};
//! use hemobim::mesh::icosphere;
//!
//! let mesh = icosphere(3, 1.0).unwrap();
//! let params = HelfrichParams::new(1.0, 0.5).unwrap();
//! let result = BendingMethod::CotangentStrongC.law(params).evaluate(&mesh).unwrap();
//! let delta_f = result.force.traction_jump(&result.fields.vertex_areas).unwrap();
//! for (x, df) in mesh.vertices.iter().zip(&delta_f) {
//!     let f_n = -(df[0] * x[0] + df[1] * x[1] + df[2] * x[2]); // x is the unit normal here
//!     assert!((f_n - 1.0).abs() < 0.05);
//! }
//! ```
//!
//! Units: lengths are those of the mesh, `kappa_B` is an energy and `H0` an inverse length; nodal forces are
//! energy/length, force densities energy/length^3 and energies energy.

pub mod analytic;
pub mod belkin;
pub mod cotangent_energy;
pub mod cotangent_strong;
pub mod dihedral;
pub mod fitting;
pub mod scalar;
pub mod stencil;

pub use belkin::BelkinBending;
pub use cotangent_energy::CotangentEnergyBending;
pub use cotangent_strong::CotangentStrongBending;
pub use dihedral::DihedralBending;
pub use fitting::FittingBending;

use super::{MechanicsError, Result, SurfaceForce};
use crate::mesh::{Adjacency, TriMesh};

/// The Helfrich parameters: bending modulus `kappa_B` (energy) and spontaneous curvature `H0` (1/length,
/// in the convention `H = 1/R` on a sphere).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HelfrichParams {
    /// Bending modulus `kappa_B` (energy), finite and > 0.
    pub kappa_b: f64,
    /// Spontaneous mean curvature `H0` (1/length), finite.
    pub h0: f64,
}

impl HelfrichParams {
    /// Checked parameters: `kappa_b` must be finite and > 0, `h0` finite.
    pub fn new(kappa_b: f64, h0: f64) -> Result<Self> {
        if !(kappa_b.is_finite() && kappa_b > 0.0) {
            return Err(MechanicsError::InvalidParameter {
                name: "kappa_b",
                value: kappa_b,
                allowed: "bending modulus must be finite and > 0",
            });
        }
        if !h0.is_finite() {
            return Err(MechanicsError::InvalidParameter {
                name: "h0",
                value: h0,
                allowed: "spontaneous curvature must be finite",
            });
        }
        Ok(Self { kappa_b, h0 })
    }

    /// The strong-form force density `f_m = 2 kappa_B [Lap_S H + 2 (H - H0)(H^2 - K + H H0)]` along `n`
    /// (DESIGN.md section 3), from the mean curvature `h`, Gaussian curvature `k` and `lap_h = Lap_S H`.
    #[inline]
    pub fn normal_force_density(&self, h: f64, k: f64, lap_h: f64) -> f64 {
        let h0 = self.h0;
        2.0 * self.kappa_b * (lap_h + 2.0 * (h - h0) * (h * h - k + h * h0))
    }
}

/// The per-vertex fields a bending method computes, for output and for the bending study.
#[derive(Clone, Debug, PartialEq)]
pub struct CurvatureFields {
    /// Unit outward normal `n_i` the method uses.
    pub normal: Vec<[f64; 3]>,
    /// Mean curvature `H_i` (1/length; `1/R` on a sphere).
    pub mean_curvature: Vec<f64>,
    /// Gaussian curvature `K_i` (1/length^2).
    pub gaussian_curvature: Vec<f64>,
    /// `Lap_S H` at each vertex (1/length^3).
    pub laplacian_mean_curvature: Vec<f64>,
    /// Meyer mixed area `A_i` (length^2) used to convert between nodal force and force density.
    pub vertex_areas: Vec<f64>,
    /// Force density on the fluid `f_m(x_i) = F_i / A_i` (energy/length^3).
    pub force_density: Vec<[f64; 3]>,
}

/// The result of a bending evaluation: nodal force (and energy, for methods A and B) plus the fields.
#[derive(Clone, Debug, PartialEq)]
pub struct BendingResult {
    /// Nodal force on the fluid, `F_i` (energy/length), and the discrete energy for A and B.
    pub force: SurfaceForce,
    /// The per-vertex fields.
    pub fields: CurvatureFields,
}

/// The five bending methods of \[Pub1\] (letters as in the seed thesis, chapter 4.3).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum BendingMethod {
    /// A: dihedral angles, force formulation.
    DihedralA,
    /// B: cotangent discretisation of the energy, differentiated exactly.
    CotangentEnergyB,
    /// C: strong form with the cotangent Laplace-Beltrami operator (production default).
    CotangentStrongC,
    /// D: strong form with Belkin's heat-kernel Laplace-Beltrami operator.
    BelkinD,
    /// E: strong form with local least-squares surface fitting.
    FittingE,
}

impl BendingMethod {
    /// All five methods in the order A to E.
    pub const ALL: [BendingMethod; 5] = [
        BendingMethod::DihedralA,
        BendingMethod::CotangentEnergyB,
        BendingMethod::CotangentStrongC,
        BendingMethod::BelkinD,
        BendingMethod::FittingE,
    ];

    /// The letter of the method, "A" to "E".
    pub fn letter(self) -> &'static str {
        match self {
            BendingMethod::DihedralA => "A",
            BendingMethod::CotangentEnergyB => "B",
            BendingMethod::CotangentStrongC => "C",
            BendingMethod::BelkinD => "D",
            BendingMethod::FittingE => "E",
        }
    }

    /// The name of the method in a scene file (`membrane.bending_method`): `"dihedral"` (A),
    /// `"cotangent_energy"` (B), `"cotangent_strong"` (C), `"belkin"` (D) or `"fitting"` (E).
    pub fn name(self) -> &'static str {
        match self {
            BendingMethod::DihedralA => "dihedral",
            BendingMethod::CotangentEnergyB => "cotangent_energy",
            BendingMethod::CotangentStrongC => "cotangent_strong",
            BendingMethod::BelkinD => "belkin",
            BendingMethod::FittingE => "fitting",
        }
    }

    /// The method of scene-file name `name` (see [`BendingMethod::name`]), `None` for any other string.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|m| m.name() == name)
    }

    /// A short description of the method.
    pub fn description(self) -> &'static str {
        match self {
            BendingMethod::DihedralA => "dihedral angles, force formulation",
            BendingMethod::CotangentEnergyB => "cotangent energy, exact gradient",
            BendingMethod::CotangentStrongC => "strong form, cotangent Laplace-Beltrami",
            BendingMethod::BelkinD => "strong form, Belkin heat-kernel Laplace-Beltrami",
            BendingMethod::FittingE => "strong form, local least-squares fitting",
        }
    }

    /// The law of this method with default settings for the given parameters.
    pub fn law(self, params: HelfrichParams) -> Box<dyn BendingLaw> {
        match self {
            BendingMethod::DihedralA => Box::new(DihedralBending::new(params)),
            BendingMethod::CotangentEnergyB => Box::new(CotangentEnergyBending::new(params)),
            BendingMethod::CotangentStrongC => Box::new(CotangentStrongBending::new(params)),
            BendingMethod::BelkinD => Box::new(BelkinBending::new(params)),
            BendingMethod::FittingE => Box::new(FittingBending::new(params)),
        }
    }
}

/// A Helfrich bending method: nodal forces, energy (if the method has one) and per-vertex fields.
pub trait BendingLaw: Send + Sync {
    /// Which of the five methods this is.
    fn method(&self) -> BendingMethod;
    /// The Helfrich parameters.
    fn params(&self) -> HelfrichParams;
    /// Evaluates the method on the closed, outward-oriented mesh `mesh`. Errors on an open, non-manifold
    /// or degenerate mesh, or non-finite vertices, naming the offending item.
    fn evaluate(&self, mesh: &TriMesh) -> Result<BendingResult>;
}

macro_rules! impl_force_law {
    ($t:ty) => {
        impl $crate::mechanics::ForceLaw for $t {
            fn forces(
                &self,
                mesh: &$crate::mesh::TriMesh,
            ) -> $crate::mechanics::Result<$crate::mechanics::SurfaceForce> {
                Ok($crate::mechanics::bending::BendingLaw::evaluate(self, mesh)?.force)
            }
        }
    };
}
pub(crate) use impl_force_law;

/// The relative area below which a triangle counts as degenerate: `2 A / l_max^2 <= DEGENERATE_RATIO`
/// (`2 A / l_max^2` is at most `sqrt(3)/2`, for an equilateral triangle).
pub const DEGENERATE_RATIO: f64 = 1e-10;

/// Checks that `mesh` is usable by a bending method and returns its adjacency: finite vertices, a closed
/// consistently oriented 2-manifold (every edge has two faces), outward orientation (positive enclosed
/// volume) and no degenerate triangle (see [`DEGENERATE_RATIO`]).
pub fn validate_closed_mesh(mesh: &TriMesh) -> Result<Adjacency> {
    if mesh.faces.len() < 4 {
        return Err(MechanicsError::Mesh(format!(
            "a closed mesh needs at least 4 faces, got {}",
            mesh.faces.len()
        )));
    }
    for (i, v) in mesh.vertices.iter().enumerate() {
        if !v.iter().all(|c| c.is_finite()) {
            return Err(MechanicsError::NonFiniteVertex {
                vertex: i,
                position: *v,
            });
        }
    }
    for (f, face) in mesh.faces.iter().enumerate() {
        for &v in face {
            if v >= mesh.vertices.len() {
                return Err(MechanicsError::VertexIndexOutOfRange {
                    face: f,
                    vertex: v,
                    n_vertices: mesh.vertices.len(),
                });
            }
        }
    }
    let adjacency = Adjacency::new(mesh).map_err(|e| MechanicsError::Mesh(e.to_string()))?;
    if let Some(e) = adjacency.edges.iter().find(|e| e.is_boundary()) {
        return Err(MechanicsError::Mesh(format!(
            "bending needs a closed surface, but edge ({}, {}) has only one face",
            e.vertices[0], e.vertices[1]
        )));
    }
    let volume = mesh.volume();
    if volume.is_nan() || volume <= 0.0 {
        return Err(MechanicsError::Mesh(format!(
            "bending needs outward-oriented faces, but the enclosed volume is {volume:e} (must be > 0; \
             reverse the face orientation of an inward mesh)"
        )));
    }
    for (f, face) in mesh.faces.iter().enumerate() {
        let p = face.map(|v| mesh.vertices[v]);
        let t = stencil::Triangle::<f64>::new(p);
        let lmax2 = (0..3)
            .map(|k| {
                let d = scalar::sub3(p[(k + 1) % 3], p[k]);
                scalar::dot3(d, d)
            })
            .fold(0.0, f64::max);
        let min_area = 0.5 * DEGENERATE_RATIO * lmax2;
        if t.area.is_nan() || t.area <= min_area {
            return Err(MechanicsError::DegenerateTriangle {
                which: "deformed",
                face: f,
                area: t.area,
                min_area,
            });
        }
    }
    Ok(adjacency)
}

/// Builds the nodal force `F_i = f_i A_i n_i` and the fields of a strong-form method from its normal `n_i`,
/// `H_i`, `K_i`, `Lap_S H_i` and vertex areas `A_i`, with `f_i` from
/// [`HelfrichParams::normal_force_density`]. Errors if a result is not finite (naming the vertex).
pub(crate) fn assemble_strong_form(
    params: &HelfrichParams,
    normal: Vec<[f64; 3]>,
    mean_curvature: Vec<f64>,
    gaussian_curvature: Vec<f64>,
    laplacian_mean_curvature: Vec<f64>,
    vertex_areas: Vec<f64>,
) -> Result<BendingResult> {
    let n = normal.len();
    let mut nodal = Vec::with_capacity(n);
    let mut density = Vec::with_capacity(n);
    for i in 0..n {
        let f = params.normal_force_density(
            mean_curvature[i],
            gaussian_curvature[i],
            laplacian_mean_curvature[i],
        );
        if !f.is_finite() {
            return Err(MechanicsError::Mesh(format!(
                "bending force density at vertex {i} is not finite (H = {}, K = {}, Lap_S H = {})",
                mean_curvature[i], gaussian_curvature[i], laplacian_mean_curvature[i]
            )));
        }
        let d = normal[i].map(|c| c * f);
        density.push(d);
        nodal.push(d.map(|c| c * vertex_areas[i]));
    }
    Ok(BendingResult {
        force: SurfaceForce {
            nodal,
            energy: None,
        },
        fields: CurvatureFields {
            normal,
            mean_curvature,
            gaussian_curvature,
            laplacian_mean_curvature,
            vertex_areas,
            force_density: density,
        },
    })
}

/// Checks that every nodal force is finite (energy-based methods), naming the first bad vertex.
pub(crate) fn check_finite_forces(nodal: &[[f64; 3]]) -> Result<()> {
    match nodal.iter().position(|f| !f.iter().all(|c| c.is_finite())) {
        None => Ok(()),
        Some(i) => Err(MechanicsError::Mesh(format!(
            "bending nodal force at vertex {i} is not finite: {:?}",
            nodal[i]
        ))),
    }
}

/// Removes the net force and the net torque from nodal forces by the smallest area-weighted rigid
/// correction: `F_i <- F_i - A_i (c + omega x (x_i - xbar))`, with `xbar` the `A`-weighted centroid,
/// `c = sum F / sum A` and `omega = I^-1 sum (x_i - xbar) x F_i`, `I = sum A_i (|r_i|^2 1 - r_i r_i^T)`.
/// Afterwards `sum F_i = 0` and `sum x_i x F_i = 0` to round-off. The correction of the force density is
/// the rigid field `c + omega x r`, which minimises `sum |dF_i|^2 / A_i`.
///
/// The continuous Helfrich force has zero resultant and zero moment on a closed surface (translation and
/// rotation invariance of the energy); the strong-form discretisations (C, D, E) keep this only up to their
/// discretisation error, which in a periodic Stokes solver would make an object drift. Errors if the
/// weights are not positive or the area-weighted inertia tensor is singular.
pub fn remove_net_force_and_torque(
    vertices: &[[f64; 3]],
    weights: &[f64],
    nodal: &mut [[f64; 3]],
) -> Result<()> {
    if weights.len() != vertices.len() || nodal.len() != vertices.len() {
        return Err(MechanicsError::LengthMismatch {
            name: "weights/nodal",
            got: weights.len().min(nodal.len()),
            expected: vertices.len(),
        });
    }
    if let Some(i) = weights.iter().position(|w| !(w.is_finite() && *w > 0.0)) {
        return Err(MechanicsError::NonPositiveVertexArea {
            vertex: i,
            area: weights[i],
        });
    }
    let wsum: f64 = weights.iter().sum();
    let mut xbar = [0.0; 3];
    let mut fsum = [0.0; 3];
    for ((x, w), f) in vertices.iter().zip(weights).zip(nodal.iter()) {
        for c in 0..3 {
            xbar[c] += w * x[c] / wsum;
            fsum[c] += f[c];
        }
    }
    let cvec = fsum.map(|f| f / wsum);
    let mut inertia = nalgebra::Matrix3::<f64>::zeros();
    let mut torque = nalgebra::Vector3::<f64>::zeros();
    for ((x, w), f) in vertices.iter().zip(weights).zip(nodal.iter()) {
        let r = nalgebra::Vector3::new(x[0] - xbar[0], x[1] - xbar[1], x[2] - xbar[2]);
        inertia += (nalgebra::Matrix3::identity() * r.norm_squared() - r * r.transpose()) * *w;
        torque += r.cross(&nalgebra::Vector3::new(f[0], f[1], f[2]));
    }
    let inv = inertia.try_inverse().ok_or_else(|| {
        MechanicsError::Mesh(
            "cannot balance net torque: the area-weighted inertia tensor is singular".into(),
        )
    })?;
    let omega = inv * torque;
    for ((x, w), f) in vertices.iter().zip(weights).zip(nodal.iter_mut()) {
        let r = nalgebra::Vector3::new(x[0] - xbar[0], x[1] - xbar[1], x[2] - xbar[2]);
        let rot = omega.cross(&r);
        for c in 0..3 {
            f[c] -= w * (cvec[c] + rot[c]);
        }
    }
    Ok(())
}

/// Applies [`remove_net_force_and_torque`] to a strong-form result and refreshes its force density.
pub(crate) fn balance_result(mesh: &TriMesh, result: &mut BendingResult) -> Result<()> {
    remove_net_force_and_torque(
        &mesh.vertices,
        &result.fields.vertex_areas,
        &mut result.force.nodal,
    )?;
    for ((d, f), a) in result
        .fields
        .force_density
        .iter_mut()
        .zip(&result.force.nodal)
        .zip(&result.fields.vertex_areas)
    {
        *d = f.map(|c| c / a);
    }
    Ok(())
}
