//! How the vertices of an object's mesh move: with the fluid (material points), or with the normal velocity
//! of the fluid plus a tangential mesh relaxation.
//!
//! # Why
//!
//! The shape of an interface evolves only through the normal velocity `u.n`; the tangential velocity
//! reparametrises it. Elastic membranes (RBCs, capsules) are referenced to material points (the Skalak and
//! neo-Hookean laws compare each triangle with its stress-free one): by default their vertices move with the
//! full fluid velocity, or, with an ALE mesh (below), they carry the material point under them. Laws
//! without a reference state do not need material vertices:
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
//! # Elastic membranes: ALE reference tracking
//!
//! An elastic membrane may also use [`MeshMotion::NormalRelaxed`]; its vertices then do not tank-tread
//! with the material (validation/NOTES.md finding 3: with material vertices the shear carries the rim
//! material over the dimple and a triangle folds over its ridge edge). The elastic energy needs, for each
//! vertex, the material point `X_v` of the stress-free surface that currently sits under it. Since
//! `x(X_v(t), t) = x_v(t)` for the material map `x(X, t)`,
//!
//! ```text
//! F dX_v/dt + u_v = w_v,   i.e.   dX_v/dt = G (w_v - u_v),
//! ```
//!
//! with `u_v` the fluid (material) velocity, `w_v` the vertex velocity above and `G = F^-1` the map from a
//! current tangent vector to the reference tangent. At each vertex `G` is the least-squares map of its
//! one-ring edges, projected onto the current tangent plane, onto the reference ones, projected onto the
//! reference tangent plane ([`reference_velocity`]): exact for a rigid motion, so that a stress-free
//! membrane in solid-body rotation stays stress-free (tests/run_ale.rs). (A per-triangle map `e_a -> E_a`
//! averaged over the ring projects `w - u` onto the tilted face planes and shortens it by `O((h/R)^2)`:
//! in a rigid rotation at level 2 the reference then lags by 2 % of the radius per radian.) `w - u` is
//! tangential: `w` has the normal part of `u` plus a tangential relaxation. The `X_v` are integrated
//! with the positions at every stage ([`crate::scene::SceneState::references`]).
//!
//! **Staying on the stress-free surface.** `X_v` travels all the way round the cell in tank-treading, so it
//! must stay on the stress-free surface. The shapes a run generates are analytic images `P(s)` of the unit
//! sphere ([`ReferenceSurface`]): a sphere or ellipsoid, `P(s) = (a s_x, b s_y, c s_z)`, and the Evans-Fung
//! discocyte, `P(s) = (R s_x, R s_y, (R/2) s_z (c0 + c1 rho^2 + c2 rho^4))` with `rho^2 = s_x^2 + s_y^2`
//! (the profile `(R sin t, (R/2) cos t P(sin^2 t))` of [`crate::mesh::discocyte`] with `s` at polar angle
//! `t`). Both maps are polynomials, so they are smooth everywhere, the discocyte's rim included: there
//! `z(rho)` is vertical, but `dP/ds_z = (R/2) P(1) e_z != 0` and the map stays regular. Both have the
//! explicit inverse `s = (y_x/R, y_y/R, 2 y_z/(R P(rho^2)))` (`P > 0.2` on `[0, 1]`). [`ReferenceSurface::project`]
//! takes a point near the surface to `P(s/|s|)`: the identity on the surface, and a smooth retraction
//! near it. Every evaluation uses the projected points, and each accepted step stores them projected, so the
//! drift off the surface (second order in the step, since `dX/dt` is tangent) never accumulates. A
//! closest-point walk on the reference triangulation would also do, but needs the edge unfolding; the
//! analytic map is exact and short. Shapes read from a file have no such map, and ALE is refused for them
//! ([`ReferenceSurface::of_object`]).
//!
//! # The rate
//!
//! The umbrella operator `x -> xbar - x` has eigenvalues in `[-2, 0]`, so the relaxation has rates up to
//! `2 c`. The run takes `c = omega_max/4` ([`relaxation_rate`]), with `omega_max` the fastest relaxation
//! rate of the object's force laws on this mesh by the mode analysis of [`crate::scene::stability`]
//! (`omega_max = beta/dt_limit` at safety 1). The tangential rates then stay at half the normal ones and the
//! relaxation never sets the step, while it is still much faster than the flow: for a drop,
//! `c/gamma_dot = pi a/(16 h Ca)` at `lambda = 1`, about 20 at level 2 and Ca = 0.05.

use crate::config::{ObjectConfig, Shape};
use crate::mesh::TriMesh;
use crate::mesh::discocyte::{C0, C1, C2};
use crate::mesh::vec3::{add, add_scaled, dot, mat_vec, norm, scale, sub};

/// How an object's vertices move (module docs).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum MeshMotion {
    /// Vertices are material points: they move with the fluid velocity. The default for elastic membranes;
    /// required for rigid particles.
    #[default]
    Material,
    /// Vertices move with the normal fluid velocity `(u.n) n` plus a tangential mesh relaxation. The
    /// default for laws without a reference state (drops, vesicles, bubbles); for elastic membranes an ALE
    /// mesh whose vertices carry their material points (module docs).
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

/// The analytic shape of a [`ReferenceSurface`] in its body frame (centred at the origin, symmetry axis z),
/// as the image `P(s)` of the unit sphere (module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SurfaceShape {
    /// Ellipsoid (a sphere when the semi-axes agree): `P(s) = (a s_x, b s_y, c s_z)`.
    Ellipsoid {
        /// Semi-axes `[a, b, c]` (length).
        semi_axes: [f64; 3],
    },
    /// Evans-Fung discocyte of rim radius `R`: `P(s) = (R s_x, R s_y, (R/2) s_z (c0 + c1 rho^2 + c2 rho^4))`.
    Discocyte {
        /// The rim radius `R` (length).
        radius: f64,
    },
}

/// The stress-free surface of an elastic membrane with an ALE mesh, placed as the object was at `t = 0`:
/// `x = position + R (scale P(s))`, `|s| = 1` (module docs). Lengths in internal units.
#[derive(Clone, Debug, PartialEq)]
pub struct ReferenceSurface {
    /// The shape in the body frame.
    pub shape: SurfaceShape,
    /// Rotation (row-major, `x = R y`).
    pub rotation: [[f64; 3]; 3],
    /// Position of the centre.
    pub position: [f64; 3],
    /// Uniform scale factor.
    pub scale: f64,
}

/// Evans-Fung polynomial `c0 + c1 q + c2 q^2` at `q = rho^2/R^2`.
fn evans_fung(q: f64) -> f64 {
    C0 + C1 * q + C2 * q * q
}

impl ReferenceSurface {
    /// The stress-free surface of object `o`, from its shape and placement. Errors (with the message that
    /// names what is allowed) for a shape without an analytic parametrisation (an OFF file).
    pub fn of_object(o: &ObjectConfig) -> std::result::Result<Self, String> {
        let shape = match &o.shape {
            Shape::Sphere { radius } => SurfaceShape::Ellipsoid {
                semi_axes: [*radius; 3],
            },
            Shape::Ellipsoid { semi_axes } => SurfaceShape::Ellipsoid {
                semi_axes: *semi_axes,
            },
            Shape::Spheroid { equatorial, polar } => SurfaceShape::Ellipsoid {
                semi_axes: [*equatorial, *equatorial, *polar],
            },
            Shape::Discocyte { radius } => SurfaceShape::Discocyte { radius: *radius },
            Shape::OffFile { path } => {
                return Err(format!(
                    "shape kind = \"off\" ({}) has no analytic stress-free surface to keep the reference \
                     points of an ALE mesh on; mesh_motion = \"normal_relaxed\" of an elastic membrane needs \
                     shape kind \"sphere\", \"ellipsoid\", \"spheroid\" or \"discocyte\" (or use \
                     mesh_motion = \"material\")",
                    path.display()
                ));
            }
        };
        Ok(Self {
            shape,
            rotation: o.rotation,
            position: o.position,
            scale: o.scale,
        })
    }

    /// The body-frame point `y = R^T (x - position)/scale` of `x`.
    fn unplace(&self, x: [f64; 3]) -> [f64; 3] {
        let d = sub(x, self.position);
        let r = &self.rotation;
        let y = [0, 1, 2].map(|j| r[0][j] * d[0] + r[1][j] * d[1] + r[2][j] * d[2]);
        scale(y, 1.0 / self.scale)
    }

    /// The point `position + R (scale y)` of the body-frame point `y`.
    fn place(&self, y: [f64; 3]) -> [f64; 3] {
        add(self.position, mat_vec(self.rotation, scale(y, self.scale)))
    }

    /// The unit-sphere parameter `s/|s|` of a body-frame point near the surface (module docs); `None` when
    /// it is not finite or at the centre.
    fn parameter(&self, y: [f64; 3]) -> Option<[f64; 3]> {
        let s = match self.shape {
            SurfaceShape::Ellipsoid { semi_axes: a } => [y[0] / a[0], y[1] / a[1], y[2] / a[2]],
            SurfaceShape::Discocyte { radius: r } => {
                let (sx, sy) = (y[0] / r, y[1] / r);
                // On the surface q <= 1; off it (a stage point outside the rim) q is clamped so that
                // P stays > 0.2 (its roots are at q = 1.88 and below 0).
                let q = (sx * sx + sy * sy).min(1.0);
                [sx, sy, 2.0 * y[2] / (r * evans_fung(q))]
            }
        };
        let l = norm(s);
        (l.is_finite() && l > 0.0).then(|| scale(s, 1.0 / l))
    }

    /// The body-frame surface point `P(s)` of the unit vector `s`.
    fn surface(&self, s: [f64; 3]) -> [f64; 3] {
        match self.shape {
            SurfaceShape::Ellipsoid { semi_axes: a } => [a[0] * s[0], a[1] * s[1], a[2] * s[2]],
            SurfaceShape::Discocyte { radius: r } => {
                let q = s[0] * s[0] + s[1] * s[1];
                [r * s[0], r * s[1], 0.5 * r * s[2] * evans_fung(q)]
            }
        }
    }

    /// The point `P(s/|s|)` of the surface that `x` (a point near it) projects to (module docs); `None` when
    /// `x` is not finite or at the centre.
    pub fn project(&self, x: [f64; 3]) -> Option<[f64; 3]> {
        let s = self.parameter(self.unplace(x))?;
        Some(self.place(self.surface(s)))
    }

    /// A length scale of the surface: its largest body-frame semi-axis times the scale.
    pub fn size(&self) -> f64 {
        let body = match self.shape {
            SurfaceShape::Ellipsoid { semi_axes: a } => a[0].max(a[1]).max(a[2]),
            SurfaceShape::Discocyte { radius } => radius,
        };
        body * self.scale
    }
}

/// The rates `dX_v/dt = G_v (w_v - u_v)` of the reference points `reference` of an ALE mesh (module
/// docs): `mesh` is the current mesh, `rings` its one-rings ([`one_rings`]), `mesh_velocity` the vertex
/// velocities `w`, `fluid` the fluid velocities `u` at the vertices. `G_v` is the least-squares map of the
/// one-ring edges projected onto the current vertex tangent plane, `t_j = (I - n n) (x_j - x_v)`, onto
/// the reference edges projected onto the reference tangent plane, `T_j = (I - N N) (X_j - X_v)` (`n`, `N`
/// the angle-weighted vertex normals): `G_v = (sum_j T_j t_j^T) B^+`, `B = sum_j t_j t_j^T` (rank 2, inverted
/// in the tangent plane), and the normal `n` goes to `N`. It is exact for a rigid motion of the reference
/// (then `T_j = Q t_j`, `N = Q n` and `G_v = Q`) and a first-order approximation of `F^-1` otherwise.
/// `w - u` lies in the tangent plane for [`normal_relaxed_velocity`], so the normal part matters only for
/// other vertex velocities (e.g. fixed vertices, `w = 0`). A vertex whose ring spans no plane gets rate 0
/// (the elastic law reports the degenerate triangles). Units: those of the velocities.
pub fn reference_velocity(
    mesh: &TriMesh,
    reference: &[[f64; 3]],
    rings: &[Vec<usize>],
    mesh_velocity: &[[f64; 3]],
    fluid: &[[f64; 3]],
) -> Vec<[f64; 3]> {
    let normals = mesh.vertex_normals();
    let ref_normals = TriMesh::new(reference.to_vec(), mesh.faces.clone()).vertex_normals();
    let tangent = |e: [f64; 3], n: [f64; 3]| add_scaled(e, -dot(e, n), n);
    (0..mesh.vertices.len())
        .map(|v| {
            let (n, big_n) = (normals[v], ref_normals[v]);
            let full = sub(mesh_velocity[v], fluid[v]);
            let d = tangent(full, n);
            let edges: Vec<([f64; 3], [f64; 3])> = rings[v]
                .iter()
                .map(|&j| {
                    (
                        tangent(sub(mesh.vertices[j], mesh.vertices[v]), n),
                        tangent(sub(reference[j], reference[v]), big_n),
                    )
                })
                .collect();
            // B + s n n^T with s = tr(B)/2 (the scale of B's tangential eigenvalues): invertible, and its
            // inverse acts on tangent vectors as the pseudo-inverse B^+.
            let mut b = [[0.0; 3]; 3];
            for (t, _) in &edges {
                for r in 0..3 {
                    for c in 0..3 {
                        b[r][c] += t[r] * t[c];
                    }
                }
            }
            let s = 0.5 * (b[0][0] + b[1][1] + b[2][2]);
            for r in 0..3 {
                for c in 0..3 {
                    b[r][c] += s * n[r] * n[c];
                }
            }
            let Some(y) = solve3(b, d) else {
                return [0.0; 3];
            };
            let normal = scale(big_n, dot(full, n));
            edges.iter().fold(normal, |acc, (t, big_t)| {
                add_scaled(acc, dot(*t, y), *big_t)
            })
        })
        .collect()
}

/// The solution of the 3 x 3 system `a y = d` by Cramer's rule; `None` when `a` is singular to round-off
/// (`|det a|` below `1e-12` of the product of its row norms) or the result is not finite.
fn solve3(a: [[f64; 3]; 3], d: [f64; 3]) -> Option<[f64; 3]> {
    let det3 = |m: [[f64; 3]; 3]| {
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    };
    let det = det3(a);
    let scale_rows: f64 = a.iter().map(|r| norm(*r)).product();
    if !(det.is_finite() && det.abs() > 1e-12 * scale_rows) {
        return None;
    }
    let mut y = [0.0; 3];
    for (k, yk) in y.iter_mut().enumerate() {
        let mut m = a;
        for r in 0..3 {
            m[r][k] = d[r];
        }
        *yk = det3(m) / det;
    }
    y.iter().all(|c| c.is_finite()).then_some(y)
}
