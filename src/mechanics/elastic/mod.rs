//! In-plane elasticity of a membrane on flat triangles with linear displacements (DESIGN.md section 6).
//!
//! Each triangle carries a homogeneous deformation from its reference (stress-free) shape to its deformed
//! shape. With reference edge vectors `E_1 = X_1 - X_0`, `E_2 = X_2 - X_0` and deformed ones `e_1`, `e_2`, the
//! reference metric is `G_ab = E_a . E_b` and the deformed metric `g_ab = e_a . e_b`. The right Cauchy-Green
//! tensor `C = F^T F` of the in-plane deformation gradient `F` has the invariants (Skalak et al. 1973)
//!
//! ```text
//! lambda_1^2 + lambda_2^2 = tr(G^-1 g) = G^ab g_ab,      lambda_1^2 lambda_2^2 = det g / det G,
//! I_1 = lambda_1^2 + lambda_2^2 - 2,                      I_2 = lambda_1^2 lambda_2^2 - 1,
//! ```
//!
//! which need no local coordinate frame and are invariant under rigid motions of either shape. The discrete
//! energy is `W = sum_T A_T^0 w(I_1, I_2)` with `A_T^0` the reference area and `w` a strain-energy density per
//! reference area ([`StrainEnergy`]). The nodal force on the fluid is its exact derivative,
//! `F_i = -dW/dx_i` (principle of virtual work, seed eq. 4.1), from
//!
//! ```text
//! d tr / d e_a = 2 G^ab e_b,
//! d (det g / det G) / d e_1 = 2 (g_22 e_1 - g_12 e_2) / det G,   d (...) / d e_2 = 2 (g_11 e_2 - g_12 e_1) / det G,
//! ```
//!
//! and `F_1 = -dW/de_1`, `F_2 = -dW/de_2`, `F_0 = -(F_1 + F_2)`. The forces of each triangle thus sum to zero
//! and, since `W` is rotation invariant, exert no torque. The traction jump follows with the Meyer mixed area
//! ([`crate::mechanics::traction_jump`], seed eq. 4.2).

pub mod neo_hookean;
pub mod reference;
pub mod skalak;

pub use neo_hookean::NeoHookean;
pub use reference::ReferenceState;
pub use skalak::Skalak;

use rayon::prelude::*;

use crate::mechanics::{ForceLaw, MechanicsError, Result, SurfaceForce};
use crate::mesh::TriMesh;
use crate::mesh::vec3::{add, add_scaled, cross, dot, sub};

/// Smallest accepted ratio `J = A / A^0` of deformed to reference triangle area; below it the deformed
/// triangle counts as degenerate (a collapsed triangle has no meaningful stress).
pub const MIN_AREA_RATIO: f64 = 1e-6;

/// An isotropic hyperelastic membrane law: the strain-energy density `w(I_1, I_2)` per reference area in the
/// Skalak invariants `I_1 = lambda_1^2 + lambda_2^2 - 2`, `I_2 = lambda_1^2 lambda_2^2 - 1`.
///
/// Units: `w` is energy per area (the modulus' unit, force per length).
pub trait StrainEnergy: Sync {
    /// The energy density `w(I_1, I_2)` per reference area.
    fn density(&self, i1: f64, i2: f64) -> f64;
    /// The partial derivatives `[dw/dI_1, dw/dI_2]`.
    fn density_gradient(&self, i1: f64, i2: f64) -> [f64; 2];
}

/// An elastic membrane: a strain-energy law on a reference (stress-free) triangulation.
///
/// It implements [`ForceLaw`]: for a deformed mesh with the reference connectivity it returns the nodal force
/// `F_i = -dW/dx_i` on the fluid and the energy `W` (see the module docs for the formulas).
#[derive(Clone, Debug)]
pub struct ElasticMembrane<L: StrainEnergy> {
    reference: ReferenceState,
    law: L,
}

impl<L: StrainEnergy> ElasticMembrane<L> {
    /// A membrane whose stress-free shape is `reference` (the initial mesh or a given stress-free mesh).
    ///
    /// Errors if the reference mesh has out-of-range indices, non-finite coordinates or degenerate triangles.
    pub fn new(reference: &TriMesh, law: L) -> Result<Self> {
        Ok(Self {
            reference: ReferenceState::new(reference)?,
            law,
        })
    }

    /// The precomputed reference state.
    pub fn reference(&self) -> &ReferenceState {
        &self.reference
    }

    /// The constitutive law.
    pub fn law(&self) -> &L {
        &self.law
    }

    /// Per-triangle invariants `[I_1, I_2]` of the deformed mesh (for output and diagnostics).
    pub fn invariants(&self, mesh: &TriMesh) -> Result<Vec<[f64; 2]>> {
        self.reference.check_deformed(mesh)?;
        (0..mesh.faces.len())
            .map(|t| self.triangle(mesh, t).map(|k| [k.i1, k.i2]))
            .collect()
    }

    /// Per-triangle strain energy `A_T^0 w(I_1, I_2)` of the deformed mesh (energy; their sum is `W`).
    pub fn face_energies(&self, mesh: &TriMesh) -> Result<Vec<f64>> {
        self.reference.check_deformed(mesh)?;
        (0..mesh.faces.len())
            .map(|t| {
                self.triangle(mesh, t)
                    .map(|k| self.reference.faces_data()[t].area * self.law.density(k.i1, k.i2))
            })
            .collect()
    }

    fn triangle(&self, mesh: &TriMesh, t: usize) -> Result<TriangleKinematics> {
        let [a, b, c] = mesh.faces[t];
        let x0 = mesh.vertices[a];
        let e1 = sub(mesh.vertices[b], x0);
        let e2 = sub(mesh.vertices[c], x0);
        let g11 = dot(e1, e1);
        let g12 = dot(e1, e2);
        let g22 = dot(e2, e2);
        let r = &self.reference.faces_data()[t];
        let [h11, h12, h22] = r.inverse_metric;
        let trace = h11 * g11 + 2.0 * h12 * g12 + h22 * g22;
        let det_g = g11 * g22 - g12 * g12;
        let j2 = det_g / r.det_metric;
        if !(j2.is_finite() && j2 >= MIN_AREA_RATIO * MIN_AREA_RATIO) {
            return Err(MechanicsError::DegenerateTriangle {
                which: "deformed",
                face: t,
                area: 0.5 * det_g.max(0.0).sqrt(),
                min_area: MIN_AREA_RATIO * r.area,
            });
        }
        Ok(TriangleKinematics {
            e1,
            e2,
            g11,
            g12,
            g22,
            i1: trace - 2.0,
            i2: j2 - 1.0,
        })
    }
}

/// Deformed edge vectors, metric and invariants of one triangle.
struct TriangleKinematics {
    e1: [f64; 3],
    e2: [f64; 3],
    g11: f64,
    g12: f64,
    g22: f64,
    i1: f64,
    i2: f64,
}

impl<L: StrainEnergy> ForceLaw for ElasticMembrane<L> {
    /// Per-triangle work runs on rayon threads; the scatter to vertices is serial in face order, so the
    /// result does not depend on the number of threads.
    fn forces(&self, mesh: &TriMesh) -> Result<SurfaceForce> {
        self.reference.check_deformed(mesh)?;
        let per_face: Vec<Result<TriangleForce>> = (0..mesh.faces.len())
            .into_par_iter()
            .map(|t| self.triangle(mesh, t).map(|k| self.triangle_force(t, &k)))
            .collect();
        let per_face = per_face.into_iter().collect::<Result<Vec<_>>>()?;
        self.reference.check_not_inverted(mesh)?;
        let mut nodal = vec![[0.0; 3]; mesh.vertices.len()];
        let mut energy = 0.0;
        for (face, tf) in mesh.faces.iter().zip(&per_face) {
            energy += tf.energy;
            nodal[face[0]] = add(nodal[face[0]], add(tf.d1, tf.d2));
            nodal[face[1]] = sub(nodal[face[1]], tf.d1);
            nodal[face[2]] = sub(nodal[face[2]], tf.d2);
        }
        if !energy.is_finite() || nodal.iter().flatten().any(|v| !v.is_finite()) {
            return Err(MechanicsError::Mesh(
                "elastic force is not finite; the deformation is too large for f64".into(),
            ));
        }
        Ok(SurfaceForce {
            nodal,
            energy: Some(energy),
        })
    }

    /// Each triangle's strain energy ([`ElasticMembrane::face_energies`]) split equally over its three
    /// vertices, so that `sum_i W_i = W`.
    fn vertex_energies(&self, mesh: &TriMesh) -> Result<Option<Vec<f64>>> {
        let faces = self.face_energies(mesh)?;
        let mut out = vec![0.0; mesh.vertices.len()];
        for (face, w) in mesh.faces.iter().zip(faces) {
            for &v in face {
                out[v] += w / 3.0;
            }
        }
        Ok(Some(out))
    }
}

/// An elastic law whose stress-free state can be moved: the same constitutive law evaluated against another
/// reference triangulation with the same connectivity.
///
/// This is what an ALE (arbitrary Lagrangian-Eulerian) mesh needs ([`crate::scene::mesh_motion`]): when the
/// vertices are not material points, each vertex `v` carries the material point `X_v` of the stress-free
/// surface that sits under it, and every triangle's energy is evaluated between the reference triangle
/// `(X_a, X_b, X_c)` and the current one (the formulas of the module docs with `E_a` from the `X`).
pub trait ReferenceElastic: ForceLaw {
    /// The same law with the stress-free shape `reference` (same faces as the law's own reference, in the
    /// same order). Errors like [`ElasticMembrane::new`] (degenerate or non-finite reference), and on a
    /// connectivity that differs from the law's own.
    fn with_reference(&self, reference: &TriMesh) -> Result<Box<dyn ForceLaw>>;
}

impl<L: StrainEnergy + Clone + 'static> ReferenceElastic for ElasticMembrane<L> {
    fn with_reference(&self, reference: &TriMesh) -> Result<Box<dyn ForceLaw>> {
        self.reference.check_deformed(reference)?;
        Ok(Box::new(ElasticMembrane::new(reference, self.law.clone())?))
    }
}

/// Energy `A^0 w` of one triangle and the derivatives `dW/de_1`, `dW/de_2` of its energy.
struct TriangleForce {
    energy: f64,
    d1: [f64; 3],
    d2: [f64; 3],
}

impl<L: StrainEnergy> ElasticMembrane<L> {
    fn triangle_force(&self, t: usize, k: &TriangleKinematics) -> TriangleForce {
        let r = &self.reference.faces_data()[t];
        let [h11, h12, h22] = r.inverse_metric;
        let [w1, w2] = self.law.density_gradient(k.i1, k.i2);
        // dW/de_a = A^0 [w1 d(tr)/de_a + w2 d(J^2)/de_a]
        let s1 = 2.0 * r.area * w1;
        let s2 = 2.0 * r.area * w2 / r.det_metric;
        let mut d1 = add_scaled([0.0; 3], s1 * h11 + s2 * k.g22, k.e1);
        d1 = add_scaled(d1, s1 * h12 - s2 * k.g12, k.e2);
        let mut d2 = add_scaled([0.0; 3], s1 * h12 - s2 * k.g12, k.e1);
        d2 = add_scaled(d2, s1 * h22 + s2 * k.g11, k.e2);
        TriangleForce {
            energy: r.area * self.law.density(k.i1, k.i2),
            d1,
            d2,
        }
    }
}

/// Twice the area vector `(x_1 - x_0) x (x_2 - x_0)` of face `t`.
pub(crate) fn doubled_area_vector(mesh: &TriMesh, t: usize) -> [f64; 3] {
    let [a, b, c] = mesh.faces[t];
    let x0 = mesh.vertices[a];
    cross(sub(mesh.vertices[b], x0), sub(mesh.vertices[c], x0))
}

/// A Skalak membrane ([`Skalak`] on a reference mesh).
pub type SkalakMembrane = ElasticMembrane<Skalak>;
/// A neo-Hookean membrane ([`NeoHookean`] on a reference mesh).
pub type NeoHookeanMembrane = ElasticMembrane<NeoHookean>;

impl ElasticMembrane<Skalak> {
    /// A Skalak membrane with shear modulus `kappa_S` and area ratio `C` on the stress-free mesh `reference`.
    pub fn skalak(reference: &TriMesh, shear_modulus: f64, area_ratio: f64) -> Result<Self> {
        Self::new(reference, Skalak::new(shear_modulus, area_ratio)?)
    }
}

impl ElasticMembrane<NeoHookean> {
    /// A neo-Hookean membrane with surface shear modulus `G_s` on the stress-free mesh `reference`.
    pub fn neo_hookean(reference: &TriMesh, shear_modulus: f64) -> Result<Self> {
        Self::new(reference, NeoHookean::new(shear_modulus)?)
    }
}
