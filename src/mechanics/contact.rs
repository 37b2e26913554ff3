//! Short-range contact repulsion between objects, and between objects and walls (DESIGN.md section 6).
//!
//! The energy is a sum over vertex-triangle pairs of different surfaces,
//!
//! ```text
//! E = sum_{a in objects} sum_{b in objects + walls, b != a} sum_{v in a} sum_{T in b} phi(d(x_v, T)),
//! phi(d) = eps (r_c/d - 1)^2 for d < r_c, else 0,
//! ```
//!
//! with `d(x, T)` the Euclidean distance from the vertex to the closest point `p = sum_k w_k x_k` of the
//! triangle (barycentric weights `w_k`). `phi` and `phi'` vanish at the cut-off `r_c`, and `phi -> infinity`
//! as `d -> 0`, so surfaces never touch in a stable time step. `r_c` is given in units of the mean edge length
//! ([`ContactRepulsion::from_edge_length`]); `eps` is an energy. The vertices `v` are those of the objects
//! (cells, capsules, bubbles) and the triangles `T` those of the other objects and of the walls: walls do not
//! move, so wall-wall pairs are skipped, and wall vertices are not used (a periodic channel carries duplicate
//! vertices on its seam, which would count twice). A surface does not repel itself.
//!
//! A vertex within `r_c` of several triangles of a surface (near their common edge or corner) counts each,
//! so the repulsion of a flat wall varies somewhat along it, and the total repulsion grows with the number
//! of vertices in range: `eps` is per vertex-triangle pair and should be chosen with the mesh resolution.
//!
//! The force on the fluid is the exact `F = -dE/dx`. With `u = (x_v - p)/d`, the envelope theorem (the
//! closest point minimises the distance) gives `dd/dx_v = u` and `dd/dx_k = -w_k u` for the triangle
//! corners, so `F_v = -phi'(d) u` and `F_k = phi'(d) w_k u`. Each pair's forces sum to zero and, being
//! parallel to `x_v - p`, exert no torque.
//!
//! Candidate pairs come from a spatial hash of the triangles with cells of side `>= r_c` (and at least the
//! mean triangle size): the closest point
//! lies in the triangle's bounding box, so a vertex within `r_c` of a triangle is at most one cell away from
//! a cell the triangle covers. In a periodic box (minimum image) each triangle is made contiguous about its
//! first corner and a vertex is taken at its minimum image relative to that corner; this is exact when
//! `r_c` plus the largest triangle diameter is below half the shortest box side, which is checked.

use rayon::prelude::*;

use crate::mechanics::elastic::reference::check_indices_and_coordinates;
use crate::mechanics::spatial::{
    CellGrid, PeriodicBox, SurfaceId, TriangleHash, bounding_box, closest_point_on_triangle,
    face_corners, mean_edge_length, mean_face_extent,
};
use crate::mechanics::{MechanicsError, Result};
use crate::mesh::TriMesh;
use crate::mesh::vec3::{add, add_scaled, dist, scale, sub};

/// The contact repulsion law (module docs): strength `eps` (energy), cut-off range `r_c` (length), optional
/// periodic box.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactRepulsion {
    strength: f64,
    range: f64,
    periodic: Option<PeriodicBox>,
}

/// Forces and diagnostics of a contact evaluation.
#[derive(Clone, Debug, PartialEq)]
pub struct ContactForces {
    /// Nodal force on the fluid at each vertex of each object (same order as the input).
    pub objects: Vec<Vec<[f64; 3]>>,
    /// Nodal force on each wall's vertices (the reaction; walls do not move, but the total balances).
    pub walls: Vec<Vec<[f64; 3]>>,
    /// Total contact energy `E`.
    pub energy: f64,
    /// Number of vertex-triangle pairs within range.
    pub pairs: usize,
    /// Smallest vertex-triangle distance among pairs within range (`+inf` if none).
    pub min_distance: f64,
}

/// One vertex-triangle pair within range: vertex `v` of object `a`, triangle `t` of surface `b`, distance
/// `d`, barycentric weights `w` of the closest point and unit direction `u` from it to the vertex.
struct PairHit {
    a: usize,
    v: usize,
    b: usize,
    t: usize,
    d: f64,
    w: [f64; 3],
    u: [f64; 3],
}

impl ContactRepulsion {
    /// A repulsion of strength `eps > 0` (energy) and cut-off `range > 0` (length), in free space.
    pub fn new(strength: f64, range: f64) -> Result<Self> {
        if !(strength.is_finite() && strength > 0.0) {
            return Err(MechanicsError::InvalidParameter {
                name: "contact strength (eps)",
                value: strength,
                allowed: "must be finite and > 0",
            });
        }
        if !(range.is_finite() && range > 0.0) {
            return Err(MechanicsError::InvalidParameter {
                name: "contact range (r_c)",
                value: range,
                allowed: "must be finite and > 0",
            });
        }
        Ok(Self {
            strength,
            range,
            periodic: None,
        })
    }

    /// A repulsion whose range is `range_in_edge_lengths` times the mean edge length of `surfaces` (objects
    /// and walls as they are now; the range is then fixed, so that the energy has an exact gradient).
    pub fn from_edge_length(
        strength: f64,
        range_in_edge_lengths: f64,
        surfaces: &[&TriMesh],
        periodic: Option<PeriodicBox>,
    ) -> Result<Self> {
        if !(range_in_edge_lengths.is_finite() && range_in_edge_lengths > 0.0) {
            return Err(MechanicsError::InvalidParameter {
                name: "contact range in edge lengths",
                value: range_in_edge_lengths,
                allowed: "must be finite and > 0",
            });
        }
        for m in surfaces {
            check_indices_and_coordinates(m)?;
        }
        let h = mean_edge_length(surfaces, periodic.as_ref());
        if h.is_nan() || h <= 0.0 {
            return Err(MechanicsError::Mesh(
                "contact range: the surfaces have no edges".into(),
            ));
        }
        let mut law = Self::new(strength, range_in_edge_lengths * h)?;
        law.periodic = periodic;
        Ok(law)
    }

    /// The same law with minimum-image distances in the periodic box `periodic`.
    pub fn with_periodic_box(mut self, periodic: PeriodicBox) -> Self {
        self.periodic = Some(periodic);
        self
    }

    /// The cut-off range `r_c` (length).
    pub fn range(&self) -> f64 {
        self.range
    }

    /// The strength `eps` (energy).
    pub fn strength(&self) -> f64 {
        self.strength
    }

    /// The pair stiffness `phi''(d) = 2 eps r_c^2/d^4 + 4 eps (r_c/d - 1) r_c/d^3` (force per length) at
    /// distance `d > 0`; zero beyond the range. It is `2 eps/r_c^2` at the cut-off and grows as `d^-4`.
    pub fn stiffness(&self, d: f64) -> f64 {
        if d >= self.range {
            return 0.0;
        }
        let rc = self.range;
        2.0 * self.strength * rc * rc / d.powi(4)
            + 4.0 * self.strength * (rc / d - 1.0) * rc / d.powi(3)
    }

    /// The pair potential `phi(d)` and its derivative `phi'(d)` (module docs); zero beyond the range.
    pub fn potential(&self, d: f64) -> (f64, f64) {
        if d >= self.range {
            return (0.0, 0.0);
        }
        let s = self.range / d - 1.0;
        (
            self.strength * s * s,
            -2.0 * self.strength * s * self.range / (d * d),
        )
    }

    /// Contact forces between all `objects` (pairwise) and between objects and `walls`.
    ///
    /// Errors on bad meshes, a vertex lying on a triangle of another surface (zero distance: the surfaces
    /// touch or intersect), and, in a periodic box, a range or triangle too large for the minimum image.
    pub fn forces(&self, objects: &[&TriMesh], walls: &[&TriMesh]) -> Result<ContactForces> {
        self.forces_filtered(objects, walls, None)
    }

    /// The contact force on object `k` alone: the nodal forces on the fluid at its vertices from every pair
    /// that involves it (its vertices near other surfaces, and other objects' vertices near its triangles),
    /// equal to `forces(objects, walls).objects[k]` up to the order of the additions. This lets the owner of
    /// object `k` compute its traction jump by itself; `energy`, `pairs` and `min_distance` count those pairs,
    /// and only `objects[k]` is filled (the other force lists are zero).
    pub fn forces_on(
        &self,
        k: usize,
        objects: &[&TriMesh],
        walls: &[&TriMesh],
    ) -> Result<ContactForces> {
        if k >= objects.len() {
            return Err(MechanicsError::InvalidParameter {
                name: "contact object index",
                value: k as f64,
                allowed: "must be below the number of objects",
            });
        }
        self.forces_filtered(objects, walls, Some(k))
    }

    /// [`Self::forces`] over all pairs (`only = None`) or the pairs involving object `only`.
    fn forces_filtered(
        &self,
        objects: &[&TriMesh],
        walls: &[&TriMesh],
        only: Option<usize>,
    ) -> Result<ContactForces> {
        let surfaces: Vec<&TriMesh> = objects.iter().chain(walls).copied().collect();
        for m in &surfaces {
            check_indices_and_coordinates(m)?;
        }
        let periodic = self.periodic.as_ref();
        if let Some(pb) = periodic {
            self.check_minimum_image(&surfaces, pb)?;
        }
        // Cells of at least r_c (so that one ring of neighbour cells suffices) and at least the mean triangle
        // size (so that a triangle covers few cells even when r_c is small).
        let cell = self.range.max(mean_face_extent(&surfaces, periodic));
        let grid = CellGrid::new(cell, periodic);
        let hash = TriangleHash::new(&surfaces, grid, periodic)?;
        let id = |i: usize| {
            if i < objects.len() {
                SurfaceId::Object(i)
            } else {
                SurfaceId::Wall(i - objects.len())
            }
        };
        // Pairs per object vertex, found on rayon threads and applied serially in vertex order, so that
        // the result does not depend on the number of threads.
        let mut hits_per_vertex: Vec<Result<Vec<PairHit>>> = Vec::new();
        for (a, mesh) in objects.iter().enumerate() {
            // With `only = Some(k)`: all triangles for k's own vertices, else only k's triangles.
            let keep = move |b: usize| b != a && only.is_none_or(|k| a == k || b == k);
            let found: Vec<Result<Vec<PairHit>>> = mesh
                .vertices
                .par_iter()
                .enumerate()
                .map_init(
                    || (hash.scratch(), Vec::new()),
                    |(scratch, candidates), (v, &x)| {
                        hash.grid().check_box(x, x, 1, || format!("vertex {v} of {}", id(a)))?;
                        hash.candidates_into(x, x, 1, keep, scratch, candidates);
                        let mut hits = Vec::new();
                        for &(b, t) in candidates.iter() {
                            let corners = face_corners(surfaces[b], t, periodic);
                            let xv = match periodic {
                                Some(pb) => add(corners[0], pb.minimum_image(sub(x, corners[0]))),
                                None => x,
                            };
                            let (p, w) =
                                closest_point_on_triangle(xv, corners[0], corners[1], corners[2]);
                            let d = dist(xv, p);
                            if d >= self.range {
                                continue;
                            }
                            if d.is_nan() || d <= 0.0 {
                                return Err(MechanicsError::Mesh(format!(
                                    "contact: vertex {v} of {} lies on triangle {t} of {} (distance {d:e}); \
                                     the surfaces touch or intersect",
                                    id(a),
                                    id(b)
                                )));
                            }
                            hits.push(PairHit { a, v, b, t, d, w, u: scale(sub(xv, p), 1.0 / d) });
                        }
                        Ok(hits)
                    },
                )
                .collect();
            hits_per_vertex.extend(found);
        }
        let mut nodal: Vec<Vec<[f64; 3]>> = surfaces
            .iter()
            .map(|m| vec![[0.0; 3]; m.vertices.len()])
            .collect();
        let (mut energy, mut pairs, mut min_distance) = (0.0, 0usize, f64::INFINITY);
        for hits in hits_per_vertex {
            for h in hits? {
                let (phi, dphi) = self.potential(h.d);
                energy += phi;
                pairs += 1;
                min_distance = min_distance.min(h.d);
                nodal[h.a][h.v] = add_scaled(nodal[h.a][h.v], -dphi, h.u);
                let face = surfaces[h.b].faces[h.t];
                for k in 0..3 {
                    nodal[h.b][face[k]] = add_scaled(nodal[h.b][face[k]], dphi * h.w[k], h.u);
                }
            }
        }
        if !energy.is_finite() || nodal.iter().flatten().flatten().any(|f| !f.is_finite()) {
            return Err(MechanicsError::Mesh(format!(
                "contact force overflowed at a vertex-triangle distance of {min_distance:e}; the surfaces \
                 have (nearly) touched"
            )));
        }
        if let Some(k) = only {
            for (i, list) in nodal.iter_mut().enumerate() {
                if i != k {
                    list.fill([0.0; 3]);
                }
            }
        }
        let walls_out = nodal.split_off(objects.len());
        Ok(ContactForces {
            objects: nodal,
            walls: walls_out,
            energy,
            pairs,
            min_distance,
        })
    }

    /// In a periodic box, `r_c + max triangle diameter < min(L)/2` makes the minimum image about a triangle's
    /// first corner the right image.
    fn check_minimum_image(&self, surfaces: &[&TriMesh], pb: &PeriodicBox) -> Result<()> {
        let half = 0.5 * pb.lengths().iter().fold(f64::INFINITY, |a, &l| a.min(l));
        for m in surfaces {
            for f in 0..m.faces.len() {
                let c = face_corners(m, f, Some(pb));
                let (lo, hi) = bounding_box(&c);
                let diameter = dist(lo, hi);
                if self.range + diameter >= half {
                    return Err(MechanicsError::InvalidParameter {
                        name: "contact range (r_c) plus triangle diameter",
                        value: self.range + diameter,
                        allowed: "must be below half the shortest periodic box side",
                    });
                }
            }
        }
        Ok(())
    }
}
