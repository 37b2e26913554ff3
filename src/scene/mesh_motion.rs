//! How the vertices of an object's mesh move: with the fluid (material points), or with the normal velocity
//! of the fluid plus a tangential mesh relaxation.
//!
//! # Why
//!
//! The shape of an interface evolves only through the normal velocity `u.n`; the tangential velocity
//! reparametrises it. Elastic membranes (RBCs, capsules) must move their vertices with the full fluid
//! velocity, because their energy is referenced to material points (the Skalak and neo-Hookean laws compare
//! each triangle with its stress-free one). Laws without a reference state do not need material vertices:
//! the surface tension of a drop, the Marmottant shell of a bubble (a function of the total area), and the
//! Helfrich bending with the global area and volume penalties of a vesicle (functions of the curvature, the
//! total area and the volume; [`crate::mechanics::constraints`]). For those, tangential advection only harms:
//! tank-treading carries the vertices around the interface and the mesh degrades (at level 2 a drop in shear
//! at Ca = 0.05 reaches an edge ratio of 3.5 after 12 ms, and its Taylor deformation drifts away from the
//! converged value; validation/NOTES.md finding 1).
//!
//! # The velocity
//!
//! [`MeshMotion::NormalRelaxed`] moves vertex `i` with (Loewenberg and Hinch 1996, J. Fluid Mech. 321, 395,
//! section 2.3: "the points move with the normal velocity plus a tangential velocity chosen to keep the mesh
//! regular"; here the tangential part is the tangential Laplacian smoothing of e.g. Zinchenko, Rother and
//! Davis 1997, Phys. Fluids 9, 1493, in its simplest, umbrella form)
//!
//! ```text
//! v_i = (u_i . n_i) n_i + c (I - n_i n_i) (xbar_i - x_i),   xbar_i = (1/|N(i)|) sum_{j in N(i)} x_j,
//! ```
//!
//! with `n_i` the angle-weighted unit vertex normal, `N(i)` the one-ring of vertex `i` and `c` a
//! relaxation rate (1/time). The tangential term moves each vertex towards the centre of its neighbours
//! within its tangent plane, which evens out edge lengths without changing the shape to leading order (a
//! tangential displacement `delta` moves a vertex off the surface by `~ kappa delta^2/2`, of the order of the
//! discretisation error `kappa h^2`). The discrete volume rate keeps its normal part; the run's volume
//! correction removes what is left.
//!
//! # The rate
//!
//! The umbrella operator `x -> xbar - x` has eigenvalues in `[-2, 0]`, so the relaxation has rates up to
//! `2 c`. The run takes `c = omega_max/4` ([`relaxation_rate`]), with `omega_max` the fastest relaxation
//! rate of the object's force laws on this mesh by the mode analysis of [`crate::scene::stability`]
//! (`omega_max = beta/dt_limit` at safety 1). The tangential rates then stay at half the normal ones and the
//! relaxation never sets the step, while it is still much faster than the flow: for a drop,
//! `c/gamma_dot = pi a/(16 h Ca)` at `lambda = 1`, about 20 at level 2 and Ca = 0.05.

use crate::mesh::TriMesh;
use crate::mesh::vec3::{add_scaled, dot, scale, sub};

/// How an object's vertices move (module docs).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum MeshMotion {
    /// Vertices are material points: they move with the fluid velocity. Required for elastic membranes and
    /// rigid particles.
    #[default]
    Material,
    /// Vertices move with the normal fluid velocity `(u.n) n` plus a tangential mesh relaxation. For laws
    /// without a reference state: drops, vesicles, bubbles.
    NormalRelaxed,
}

impl MeshMotion {
    /// The name as the scene schema spells it (`mesh_motion = "material"` or `"normal_relaxed"`).
    pub fn name(self) -> &'static str {
        match self {
            MeshMotion::Material => "material",
            MeshMotion::NormalRelaxed => "normal_relaxed",
        }
    }
}

/// The one-ring neighbours of every vertex of a triangle mesh with `n_vertices` vertices and `faces`,
/// sorted and without duplicates.
pub fn one_rings(n_vertices: usize, faces: &[[usize; 3]]) -> Vec<Vec<usize>> {
    let mut rings = vec![Vec::new(); n_vertices];
    for f in faces {
        for k in 0..3 {
            let (a, b) = (f[k], f[(k + 1) % 3]);
            rings[a].push(b);
            rings[b].push(a);
        }
    }
    for r in &mut rings {
        r.sort_unstable();
        r.dedup();
    }
    rings
}

/// The relaxation rate `c = omega_max/4` (1/time) from the fastest force-law rate `omega_max` of the mesh
/// (module docs); 0 when no law relaxes the mesh (`omega_max` zero or not finite).
pub fn relaxation_rate(omega_max: f64) -> f64 {
    if omega_max.is_finite() && omega_max > 0.0 {
        0.25 * omega_max
    } else {
        0.0
    }
}

/// The vertex velocities `v_i = (u_i . n_i) n_i + c (I - n_i n_i)(xbar_i - x_i)` of
/// [`MeshMotion::NormalRelaxed`] (module docs) for the fluid velocity `fluid` at the vertices of `mesh`, the
/// one-rings `rings` ([`one_rings`]) and the relaxation rate `c >= 0` (1/time). Units: those of `fluid`.
pub fn normal_relaxed_velocity(
    mesh: &TriMesh,
    fluid: &[[f64; 3]],
    rings: &[Vec<usize>],
    c: f64,
) -> Vec<[f64; 3]> {
    let normals = mesh.vertex_normals();
    mesh.vertices
        .iter()
        .enumerate()
        .map(|(i, x)| {
            let n = normals[i];
            let mut v = scale(n, dot(fluid[i], n));
            let ring = &rings[i];
            if c > 0.0 && !ring.is_empty() {
                let mut d = [0.0; 3];
                let w = 1.0 / ring.len() as f64;
                for &j in ring {
                    d = add_scaled(d, w, sub(mesh.vertices[j], *x));
                }
                let tangential = add_scaled(d, -dot(d, n), n);
                v = add_scaled(v, c, tangential);
            }
            v
        })
        .collect()
}
