//! The boundary integral system of eq. (3.5) of the seed, its right-hand side and its solution.
//!
//! For `x0` on object `O_k` (DESIGN.md section 5; the seed's README gives the equation in order):
//!
//! ```text
//! u_j(x0) = 2/(1 + lb_k) [ <u>_j + u_inf_j(x0) - (1/(8 pi mu)) sum_q (N_q Delta f)_j(x0)
//!                          + (1/(8 pi)) sum_q (1 - lb_q) (K_q u)_j(x0) + (1/V) sum_bubbles Q_q chi_j(B_q) ]
//!           - (1 - lb_k)/(1 + lb_k) z_j^(k)(x0) [ oint_{O_k} u . n dS - Q_k ],   z^(k) = n/S_k.
//! ```
//!
//! `lb_k` is the viscosity ratio of a capsule-like object, 0 for a bubble and 1 for a wall. When the bubble
//! fluxes do not sum to zero in a periodic box, a uniform compensating sink of density `s` over fluid and
//! bubbles adds the known velocity `E(x0)` ([`sink_velocity`]) beside `<u>`, and `Q_q` in the last two terms
//! becomes the bubble's surface flux `Phi_q = Q_q - s V_q` ([`NetFlux`]; derivation in [`super::periodic`],
//! "A net flux"). With `sum Q = 0`, `s = 0` and `Phi_q = Q_q`. The objects:
//!
//! - **capsule-like** ([`ObjectKind::Capsule`]): `Delta f` given, `u` unknown, second kind.
//! - **bubble** ([`ObjectKind::Bubble`]): `lb = 0`, flux `Q` prescribed, `Delta f` given, `u` unknown. The last
//!   term (Wielandt deflation) fixes the otherwise undetermined volume change to `Q`.
//! - **wall or rigid particle** ([`ObjectKind::Wall`]): `lb = 1`, the velocity `U` prescribed (no-slip or a
//!   rigid motion), the traction `Delta f` unknown: the row becomes first kind,
//!   `(1/(8 pi mu)) N_k Delta f_k - (1/(8 pi)) sum_q (1 - lb_q) K_q u_q = <u> + u_inf - U - ...`. The double
//!   layer of the wall's own (rigid or zero) velocity drops out with `1 - lb = 0`: the interior of a closed
//!   rigid object moves rigidly, so the interior and exterior representations combine to the single layer.
//!   On a closed surface `N_k n = 0` (a uniform pressure exerts no flow), so `Delta f` is defined up to a
//!   multiple of `n`. The analogue of the Wielandt term, `+(L_k/mu) z^(k)(x0) oint Delta f . n dS` with
//!   `L_k = sqrt(S_k/(4 pi))`, removes this null space (the range of `N_k` carries no flux, so the added term
//!   selects `oint Delta f . n = 0` and leaves the velocity unchanged). `L_k/mu` matches the size of
//!   `N/(8 pi mu)` on a sphere (`2 a/(3 mu)` for a uniform density).
//!   A wall that closes up under the box lattice (a [`crate::mesh::channel`]) carries its seam vertices twice;
//!   the duplicate's row is replaced by traction continuity ([`System::with_periodic_seams`]), since two
//!   collocations at one point of the box would make the system rank-deficient.
//!
//! Skipped paths (logged with `tracing`): with no walls, no bubbles and every `lb = 1` the velocity is
//! explicit and no system is solved; without bubbles there are no flux terms; without walls no first-kind
//! block.

use super::error::{BimError, Result};
use super::flow::{BackgroundFlow, plus};
use super::geometry::Geometry;
use super::gmres::{GmresOptions, GmresReport, Relaxation, gmres_relaxed};
use super::operator::LayerOperator;
use crate::mesh::TriMesh;
use crate::mesh::vec3::{add_scaled, scale, sub};
use nalgebra::{DMatrix, DVector};
use std::f64::consts::PI;

/// What an object is, for eq. (3.5).
#[derive(Clone, Debug, PartialEq)]
pub enum ObjectKind {
    /// Capsule-like object (RBC, capsule, vesicle, drop) with viscosity ratio `lambda >= 0`; its traction jump
    /// is given, its velocity solved for.
    Capsule {
        /// Viscosity ratio inner/outer.
        viscosity_ratio: f64,
    },
    /// Volume-changing object (`lb = 0`) with prescribed volume flux `Q` (volume per time, positive when
    /// growing).
    Bubble {
        /// Volume flux out of the bubble into the fluid.
        flux: f64,
    },
    /// Wall or rigid particle (`lb = 1`) with prescribed velocity per vertex and unknown traction.
    Wall {
        /// Prescribed velocity at each vertex.
        velocity: Vec<[f64; 3]>,
    },
}

impl ObjectKind {
    /// The effective viscosity ratio `lb` of eq. (3.5).
    pub fn lambda_bar(&self) -> f64 {
        match self {
            Self::Capsule { viscosity_ratio } => *viscosity_ratio,
            Self::Bubble { .. } => 0.0,
            Self::Wall { .. } => 1.0,
        }
    }

    /// Whether the traction is the unknown (first kind).
    pub fn is_wall(&self) -> bool {
        matches!(self, Self::Wall { .. })
    }
}

/// One object of the scene: its mesh, its kind and (for capsules and bubbles) its traction jump.
#[derive(Clone, Debug)]
pub struct Object<'a> {
    /// Surface mesh, outward counter-clockwise triangles.
    pub mesh: &'a TriMesh,
    /// Kind of the object.
    pub kind: ObjectKind,
    /// Traction jump `Delta f = (sigma_out - sigma_in) . n` per vertex (force per area); ignored (may be empty)
    /// for walls, whose traction is solved for.
    pub traction_jump: Vec<[f64; 3]>,
}

/// Where the objects live.
#[derive(Clone, Debug, PartialEq)]
pub enum Domain {
    /// Unbounded fluid at rest at infinity (plus the scene's background flow).
    FreeSpace,
    /// Triply periodic box; `mean_velocity` is the imposed box average `<u>` of the velocity of fluid and
    /// objects together (see [`super::periodic`] for the `k = 0` convention).
    Periodic {
        /// The box.
        bx: hemobim_fmm::PeriodicBox,
        /// Imposed mean velocity `<u>`.
        mean_velocity: [f64; 3],
    },
}

/// A scene for the boundary integral solver.
#[derive(Clone, Debug)]
pub struct Scene<'a> {
    /// The objects.
    pub objects: Vec<Object<'a>>,
    /// Viscosity `mu` of the ambient fluid.
    pub viscosity: f64,
    /// Imposed background flow (free space only; must be `None` in a periodic box).
    pub background: BackgroundFlow,
    /// Free space or periodic box.
    pub domain: Domain,
}

impl Scene<'_> {
    /// The box volume in a periodic domain.
    pub fn box_volume(&self) -> Option<f64> {
        match &self.domain {
            Domain::FreeSpace => None,
            Domain::Periodic { bx, .. } => Some(bx.volume()),
        }
    }

    /// The velocity that the known terms contribute at `x`: `u_inf(x)` in free space, and
    /// `<u> + (1/V) sum_bubbles Phi_q chi(B_q)` in a periodic box (eq. (3.4), with the bubbles' surface fluxes
    /// `Phi_q` of [`NetFlux`]; `Phi_q = Q_q` when the fluxes sum to zero). The sink term of a net flux is
    /// not included: it needs the layer operators ([`sink_velocity`]).
    pub fn imposed_velocity(&self, geometry: &Geometry, x: [f64; 3]) -> [f64; 3] {
        match &self.domain {
            Domain::FreeSpace => self.background.velocity(x),
            Domain::Periodic { bx, mean_velocity } => {
                let mut u = *mean_velocity;
                if !self
                    .objects
                    .iter()
                    .any(|o| matches!(o.kind, ObjectKind::Bubble { .. }))
                {
                    return u;
                }
                let flux = NetFlux::new(self, geometry);
                for (k, o) in self.objects.iter().enumerate() {
                    if let ObjectKind::Bubble { .. } = o.kind {
                        u = add_scaled(u, flux.surface_flux[k] / bx.volume(), geometry.centroid(k));
                    }
                }
                u
            }
        }
    }
}

/// The sum of the prescribed fluxes, with its scale `sum |Q_k|`.
struct TotalFlux {
    total: f64,
    scale: f64,
}

impl TotalFlux {
    /// Whether the fluxes do not sum to zero (beyond `1e-12` of their scale).
    fn is_net(&self) -> bool {
        self.total.abs() > 1e-12 * self.scale.max(1e-300)
    }
}

fn total_flux(scene: &Scene<'_>) -> TotalFlux {
    let fluxes = scene.objects.iter().filter_map(|o| match o.kind {
        ObjectKind::Bubble { flux } => Some(flux),
        _ => None,
    });
    let (total, scale) = fluxes.fold((0.0, 0.0), |(t, s), q| (t + q, s + q.abs()));
    TotalFlux { total, scale }
}

/// The bubbles' net volume flux in a periodic box and its compensating sink (see [`super::periodic`],
/// "A net flux").
///
/// Each bubble `k` is a source of strength `Q_k` (its prescribed flux). A periodic box holds no net source,
/// so the total `Q = sum_k Q_k` is removed by a uniform sink of density `s = Q/(V - V_inc)` (1/time) over
/// the compressible part of the box: the fluid and the bubble interiors, all but the incompressible
/// capsule-like objects and rigid particles of total volume `V_inc`. The volume flux through the surface of
/// bubble `k` (its rate of volume change) is then `Phi_k = Q_k - s V_k`; for a single bubble without other
/// objects `Phi = Q (1 - phi_b)`, `phi_b = V_b/V`. When the fluxes sum to zero (or in free space, where the
/// sink is at infinity) `s = 0` and `Phi_k = Q_k`.
#[derive(Clone, Debug, PartialEq)]
pub struct NetFlux {
    /// `Q = sum_k Q_k` (volume/time).
    pub total: f64,
    /// Sink density `s` (1/time); 0 in free space or when the fluxes sum to zero (to `1e-12` of
    /// `sum |Q_k|`).
    pub sink: f64,
    /// Per object: the surface flux `Phi_k = oint u . n dS` (volume/time), `Q_k - s V_k` for bubbles, 0 for
    /// other objects.
    pub surface_flux: Vec<f64>,
}

impl NetFlux {
    /// The net flux of `scene` on `geometry` (validated: bubbles closed with positive volume).
    pub fn new(scene: &Scene<'_>, geometry: &Geometry) -> Self {
        let q = total_flux(scene);
        let sink = match &scene.domain {
            Domain::Periodic { bx, .. } if q.is_net() => {
                let inc: f64 = scene
                    .objects
                    .iter()
                    .enumerate()
                    .filter(|(k, o)| {
                        geometry.closed[*k] && !matches!(o.kind, ObjectKind::Bubble { .. })
                    })
                    .map(|(k, _)| geometry.volumes[k])
                    .sum();
                q.total / (bx.volume() - inc)
            }
            _ => 0.0,
        };
        let surface_flux = scene
            .objects
            .iter()
            .enumerate()
            .map(|(k, o)| match o.kind {
                ObjectKind::Bubble { flux } => flux - sink * geometry.volumes[k],
                _ => 0.0,
            })
            .collect();
        Self {
            total: q.total,
            sink,
            surface_flux,
        }
    }
}

/// Which objects' double layers the operators must provide for `scene`: those with `lb != 1` that are not
/// walls, and, when the bubble fluxes have a net sum in a periodic box, every object (for
/// [`sink_velocity`]).
pub fn needs_double_layer(scene: &Scene<'_>) -> Vec<bool> {
    let net = matches!(scene.domain, Domain::Periodic { .. }) && total_flux(scene).is_net();
    scene
        .objects
        .iter()
        .map(|o| net || (!o.kind.is_wall() && o.kind.lambda_bar() != 1.0))
        .collect()
}

/// Whether the solve applies the single layer inside GMRES (the first-kind rows of walls), so that the
/// Fast backend folds its Ewald real space into the correction rows ([`super::Fast::with_options`]);
/// otherwise it is applied once per solve, to the known tractions.
pub fn single_layer_in_gmres(scene: &Scene<'_>) -> bool {
    scene.objects.iter().any(|o| o.kind.is_wall())
}

/// The velocity `E(x0)` that the compensating sink of a net bubble flux adds to eq. (3.4)-(3.5) at every
/// vertex (module docs of [`super::periodic`], "A net flux"):
/// `E(x0) = (s/(24 pi)) sum_q [ (K_q (x - c_q))(x0) + 8 pi chi_q(x0) (x0 - c_q) ]` over all (closed)
/// objects `q` with volume centroids `c_q`, `chi_q = 1/2` on `q`'s own surface (principal-value double
/// layer) and 0 elsewhere; `s` is [`NetFlux::sink`]. Units of `s` times length. The operator must have the
/// double layer of every object (the reference solvers plan it when the fluxes do not sum to zero).
pub fn sink_velocity<O: LayerOperator>(
    operator: &O,
    geometry: &Geometry,
    sink: f64,
) -> Vec<[f64; 3]> {
    let n = geometry.n_vertices();
    let mut density = vec![[0.0; 3]; n];
    for k in 0..geometry.n_objects() {
        let c = geometry.centroid(k);
        for v in geometry.ranges[k].clone() {
            density[v] = sub(geometry.positions[v], c);
        }
    }
    let mut out = vec![[0.0; 3]; n];
    operator.double_layer(&density, &vec![1.0; geometry.n_objects()], &mut out);
    out.iter_mut()
        .zip(&density)
        .for_each(|(o, d)| *o = scale(add_scaled(*o, 4.0 * PI, *d), sink / (24.0 * PI)));
    out
}

/// The sink velocity `E(x0)` of [`sink_velocity`] at points `x0` in the ambient fluid (`chi_q = 0`), by the
/// off-surface quadrature of [`super::evaluate::layers_at`]; zeros when [`NetFlux::sink`] is 0. `green` is
/// the scene's periodic kernel.
pub fn sink_velocity_at_points<G: super::green::GreensFunction>(
    scene: &Scene<'_>,
    geometry: &Geometry,
    green: &G,
    near: &super::quadrature::NearField,
    points: &[[f64; 3]],
) -> Vec<[f64; 3]> {
    use rayon::prelude::*;
    let sink = NetFlux::new(scene, geometry).sink;
    if sink == 0.0 {
        return vec![[0.0; 3]; points.len()];
    }
    // Per object: the density x - c_q and a zero traction (local numbering).
    type Densities = Vec<(Vec<[f64; 3]>, Vec<[f64; 3]>)>;
    let densities: Densities = (0..geometry.n_objects())
        .map(|k| {
            let c = geometry.centroid(k);
            let r = geometry.ranges[k].clone();
            let d = geometry.positions[r.clone()]
                .iter()
                .map(|&x| sub(x, c))
                .collect();
            (d, vec![[0.0; 3]; r.len()])
        })
        .collect();
    points
        .par_iter()
        .map(|&x0| {
            let mut e = [0.0; 3];
            for (k, (d, zero)) in densities.iter().enumerate() {
                let (_, dl) =
                    super::evaluate::layers_at(geometry, green, near, k, zero, Some(d), x0);
                e = add_scaled(e, sink / (24.0 * PI), dl);
            }
            e
        })
        .collect()
}

/// Which path the solver took.
#[derive(Clone, Debug, PartialEq)]
pub enum SolvePath {
    /// All `lb = 1`, no walls, no bubbles: `u = u_inf - N Delta f/(8 pi mu)`, no solve.
    Explicit,
    /// GMRES on eq. (3.5).
    Gmres {
        /// Whether walls made part of the system first kind.
        first_kind: bool,
        /// Whether bubble flux terms are present.
        flux_terms: bool,
    },
}

/// The solution of eq. (3.5).
#[derive(Clone, Debug)]
pub struct Solution {
    /// Velocity at every vertex of each object.
    pub velocity: Vec<Vec<[f64; 3]>>,
    /// Traction jump at every vertex of each object (given, or solved for walls).
    pub traction_jump: Vec<Vec<[f64; 3]>>,
    /// The path taken.
    pub path: SolvePath,
    /// The GMRES report, when a system was solved.
    pub gmres: Option<GmresReport>,
}

/// GMRES stops at a relative residual of this fraction of [`SolverOptions::tolerance`] (but not below
/// 1e-13): the residual understates the error on the first-kind wall rows, see `solve_with`.
pub const GMRES_RESIDUAL_FRACTION: f64 = 0.1;

/// Loosest relative accuracy that relaxed GMRES asks of a product ([`SolverOptions::relaxation`]).
pub const MAX_RELAXED_ACCURACY: f64 = 1e-2;

/// Options of the solve.
#[derive(Clone, Copy, Debug)]
pub struct SolverOptions {
    /// Requested relative accuracy: quadrature and GMRES residual.
    pub tolerance: f64,
    /// GMRES restart length.
    pub restart: usize,
    /// GMRES iteration limit.
    pub max_iterations: usize,
    /// Largest wall block (unknowns) factorised by LU for the block-diagonal preconditioner; larger wall
    /// blocks get 3x3 vertex-block Jacobi.
    pub max_lu_block: usize,
    /// Inexact GMRES ([`super::gmres::gmres_relaxed`]): the products of later iterations are asked for a
    /// looser accuracy `min(1e-2, tol_gmres/|r|)`, which the Fast backend meets with cheaper Ewald plans;
    /// the reported residual is always a full-accuracy one. Backends without a cheaper far field (Dense)
    /// are unaffected.
    pub relaxation: bool,
}

impl Default for SolverOptions {
    fn default() -> Self {
        Self {
            tolerance: 1e-6,
            restart: 80,
            max_iterations: 2000,
            max_lu_block: 4000,
            relaxation: true,
        }
    }
}

impl SolverOptions {
    /// Check the options.
    pub fn validate(&self) -> Result<()> {
        if !(1e-12..=1e-2).contains(&self.tolerance) {
            return Err(BimError::invalid(
                "tolerance",
                self.tolerance,
                "a relative tolerance in [1e-12, 1e-2]",
            ));
        }
        if self.restart == 0 {
            return Err(BimError::invalid("restart", self.restart, "at least 1"));
        }
        if self.max_iterations == 0 {
            return Err(BimError::invalid(
                "max_iterations",
                self.max_iterations,
                "at least 1",
            ));
        }
        Ok(())
    }
}

/// Validate a scene against its geometry: fields, kinds, closedness, bubble volumes and overlaps.
pub fn validate_scene(scene: &Scene<'_>, geometry: &Geometry) -> Result<()> {
    if !(scene.viscosity > 0.0 && scene.viscosity.is_finite()) {
        return Err(BimError::invalid(
            "viscosity",
            scene.viscosity,
            "a positive finite viscosity",
        ));
    }
    scene.background.validate()?;
    if let Domain::Periodic { bx, mean_velocity } = &scene.domain {
        bx.validate()
            .map_err(|e| BimError::invalid("box", format!("{:?}", bx.lengths), e.to_string()))?;
        if mean_velocity.iter().any(|c| !c.is_finite()) {
            return Err(BimError::invalid(
                "mean_velocity",
                format!("{mean_velocity:?}"),
                "finite components",
            ));
        }
        if !scene.background.is_none() {
            return Err(BimError::Unsupported(
                "a background flow in a periodic box: impose the mean velocity <u> (Domain::Periodic) instead".into(),
            ));
        }
        check_box(geometry, bx)?;
        let q = total_flux(scene);
        if q.is_net()
            && let Some(k) = (0..scene.objects.len()).find(|&k| !geometry.closed[k])
        {
            return Err(BimError::Unsupported(format!(
                "bubble fluxes summing to {:e} in a periodic box with the open wall {k}: the compensating \
                 sink of a net flux is spread over the fluid and the bubbles, and the region beyond an open \
                 wall is neither; make the fluxes sum to zero or use closed objects only",
                q.total
            )));
        }
    }
    if scene.objects.is_empty() {
        return Err(BimError::invalid("objects", 0, "at least one object"));
    }
    for (k, obj) in scene.objects.iter().enumerate() {
        let nv = obj.mesh.vertices.len();
        let field = |field: &'static str, problem: String| BimError::InvalidField {
            object: k,
            field,
            problem,
        };
        let check = |name: &'static str, v: &[[f64; 3]]| -> Result<()> {
            if v.len() != nv {
                return Err(field(
                    name,
                    format!("has {} entries, the mesh has {nv} vertices", v.len()),
                ));
            }
            if let Some(i) = v.iter().position(|p| p.iter().any(|c| !c.is_finite())) {
                return Err(field(
                    name,
                    format!("is not finite at vertex {i}: {:?}", v[i]),
                ));
            }
            Ok(())
        };
        match &obj.kind {
            ObjectKind::Capsule { viscosity_ratio } => {
                if !(*viscosity_ratio >= 0.0 && viscosity_ratio.is_finite()) {
                    return Err(field(
                        "viscosity_ratio",
                        format!("= {viscosity_ratio}; allowed: a finite ratio >= 0"),
                    ));
                }
                check("traction_jump", &obj.traction_jump)?;
            }
            ObjectKind::Bubble { flux } => {
                if !flux.is_finite() {
                    return Err(field("flux", format!("= {flux}; allowed: finite")));
                }
                check("traction_jump", &obj.traction_jump)?;
                let scale = geometry.areas[k].powf(1.5);
                if !geometry.closed[k]
                    || geometry.volumes[k].is_nan()
                    || geometry.volumes[k] <= 1e-9 * scale
                {
                    return Err(BimError::BubbleWithoutVolume {
                        object: k,
                        flux: *flux,
                        volume: if geometry.closed[k] {
                            geometry.volumes[k]
                        } else {
                            0.0
                        },
                    });
                }
            }
            ObjectKind::Wall { velocity } => check("velocity", velocity)?,
        }
        if !obj.kind.is_wall() && !geometry.closed[k] {
            return Err(BimError::InvalidMesh {
                object: k,
                problem: "capsules and bubbles need a closed surface (every edge shared by two triangles)".into(),
            });
        }
        if geometry.closed[k] && (geometry.volumes[k].is_nan() || geometry.volumes[k] <= 0.0) {
            return Err(BimError::InvalidMesh {
                object: k,
                problem: format!(
                    "the enclosed volume {:.3e} is not positive: triangles must be counter-clockwise seen from outside",
                    geometry.volumes[k]
                ),
            });
        }
    }
    let bx = match &scene.domain {
        Domain::Periodic { bx, .. } => Some(bx),
        Domain::FreeSpace => None,
    };
    check_overlaps(geometry, bx)
}

/// In a periodic box: every object fits in the box (no overlap with its own images), triangles are small
/// against the box, and an open wall closes up under the lattice (each boundary vertex has a partner one
/// period away).
pub fn check_box(geometry: &Geometry, bx: &hemobim_fmm::PeriodicBox) -> Result<()> {
    let l = bx.lengths;
    for k in 0..geometry.n_objects() {
        let (lo, hi) = geometry.bounding_box(k);
        let max_r = geometry.faces[k]
            .iter()
            .map(|f| f.radius)
            .fold(0.0, f64::max);
        if max_r >= 0.25 * bx.min_length() {
            return Err(BimError::InvalidMesh {
                object: k,
                problem: format!(
                    "triangles of radius {max_r:.3e} are too large for the box {l:?} (at most a quarter side)"
                ),
            });
        }
        if geometry.closed[k] {
            if let Some(d) = (0..3).find(|&d| hi[d] - lo[d] >= l[d]) {
                return Err(BimError::InvalidMesh {
                    object: k,
                    problem: format!(
                        "extent {:.4} along axis {d} does not fit in the box side {}: it overlaps its own periodic image",
                        hi[d] - lo[d],
                        l[d]
                    ),
                });
            }
            continue;
        }
        // Open wall: boundary vertices (on edges with one triangle) must pair up by a lattice shift.
        let mut count: std::collections::HashMap<(usize, usize), usize> =
            std::collections::HashMap::new();
        for f in &geometry.faces[k] {
            for a in 0..3 {
                let (i, j) = (f.vertices[a], f.vertices[(a + 1) % 3]);
                *count.entry((i.min(j), i.max(j))).or_insert(0) += 1;
            }
        }
        let mut boundary: Vec<usize> = count
            .iter()
            .filter(|(_, c)| **c == 1)
            .flat_map(|((i, j), _)| [*i, *j])
            .collect();
        boundary.sort_unstable();
        boundary.dedup();
        let tol = 1e-8 * bx.min_length();
        for &v in &boundary {
            let p = geometry.positions[v];
            let matched = boundary.iter().any(|&w| {
                if w == v {
                    return false;
                }
                let d = sub(geometry.positions[w], p);
                let m = bx.min_image(d);
                crate::mesh::vec3::norm(m) < tol
                    && crate::mesh::vec3::norm(d) > 0.5 * bx.min_length()
            });
            if !matched {
                return Err(BimError::InvalidMesh {
                    object: k,
                    problem: format!(
                        "wall boundary vertex {} at {p:?} has no partner one box period {l:?} away: the wall does not match the box period",
                        v - geometry.ranges[k].start
                    ),
                });
            }
        }
    }
    Ok(())
}

/// Refuse scenes in which a vertex of one object lies inside (or on) a closed other object (or, in a
/// periodic box, one of its images).
pub fn check_overlaps(geometry: &Geometry, bx: Option<&hemobim_fmm::PeriodicBox>) -> Result<()> {
    let boxes: Vec<_> = (0..geometry.n_objects())
        .map(|k| geometry.bounding_box(k))
        .collect();
    for a in 0..geometry.n_objects() {
        for b in 0..geometry.n_objects() {
            if a == b || !geometry.closed[b] {
                continue;
            }
            let (lo, hi) = boxes[b];
            let mid = crate::mesh::vec3::scale(crate::mesh::vec3::add(lo, hi), 0.5);
            for v in geometry.ranges[a].clone() {
                let mut p = geometry.positions[v];
                if let Some(bx) = bx {
                    p = crate::mesh::vec3::add(mid, bx.min_image(sub(p, mid)));
                }
                if (0..3).any(|d| p[d] < lo[d] || p[d] > hi[d]) {
                    continue;
                }
                if geometry.winding_number(b, p) > 0.5 {
                    return Err(BimError::Overlap {
                        a,
                        b,
                        vertex: v - geometry.ranges[a].start,
                        position: p,
                    });
                }
            }
        }
    }
    Ok(())
}

/// The linear system of eq. (3.5) on top of a layer operator: coefficients per object and the
/// matrix-free application.
pub struct System<'o, O: LayerOperator> {
    operator: &'o O,
    geometry: &'o Geometry,
    viscosity: f64,
    lambda_bar: Vec<f64>,
    wall: Vec<bool>,
    dl_weight: Vec<f64>,
    wall_weight: Vec<f64>,
    known_weight: Vec<f64>,
    /// Per vertex `sum_{T ∋ v} A_T n_T/3`: the flux of a linear field is `sum_v u_v . flux_weight_v`.
    flux_weight: Vec<[f64; 3]>,
    /// Box volume in a periodic domain (enables the zero-mode term of [`super::periodic`]).
    box_volume: Option<f64>,
    /// Per vertex: the lower-numbered vertex of the same wall that is its periodic image, if any (see
    /// [`System::with_periodic_seams`]).
    seam_partner: Vec<Option<usize>>,
}

impl<'o, O: LayerOperator> System<'o, O> {
    /// The system for objects of the given kinds.
    pub fn new(
        operator: &'o O,
        geometry: &'o Geometry,
        kinds: &[&ObjectKind],
        viscosity: f64,
        box_volume: Option<f64>,
    ) -> Self {
        let lambda_bar: Vec<f64> = kinds.iter().map(|k| k.lambda_bar()).collect();
        let wall: Vec<bool> = kinds.iter().map(|k| k.is_wall()).collect();
        let dl_weight = lambda_bar
            .iter()
            .zip(&wall)
            .map(|(l, w)| if *w { 0.0 } else { 1.0 - l })
            .collect();
        let wall_weight = wall.iter().map(|w| if *w { 1.0 } else { 0.0 }).collect();
        let known_weight = wall.iter().map(|w| if *w { 0.0 } else { 1.0 }).collect();
        let mut flux_weight = vec![[0.0; 3]; geometry.n_vertices()];
        for faces in &geometry.faces {
            for f in faces {
                for &v in &f.vertices {
                    flux_weight[v] = add_scaled(flux_weight[v], f.area / 3.0, f.normal);
                }
            }
        }
        Self {
            operator,
            geometry,
            viscosity,
            lambda_bar,
            wall,
            dl_weight,
            wall_weight,
            known_weight,
            flux_weight,
            box_volume,
            seam_partner: vec![None; geometry.n_vertices()],
        }
    }

    /// Tie the duplicated seam vertices of periodic walls (e.g. the end rings of [`crate::mesh::channel`]).
    ///
    /// A wall that closes up under the lattice has vertices `b` that coincide with a lower-numbered vertex `a`
    /// of the same wall one box period away. Collocating the first-kind row at both gives two identical
    /// equations, so the system is rank-deficient and the traction split between the two half-hats is
    /// undetermined. The row of `b` is replaced by the continuity condition
    /// `s (Delta f_b - Delta f_a) = 0` (the traction is continuous across the seam, which is one surface), with
    /// `s = sqrt(S_k/(4 pi))/mu` the size of the wall block. Matching is by minimum image to `1e-8` of the
    /// shortest box side, as in the scene validation.
    pub fn with_periodic_seams(mut self, bx: &hemobim_fmm::PeriodicBox) -> Self {
        let g = self.geometry;
        let tol = 1e-8 * bx.min_length();
        for k in 0..g.n_objects() {
            if !self.wall[k] {
                continue;
            }
            let r = g.ranges[k].clone();
            for v in r.clone() {
                let p = g.positions[v];
                self.seam_partner[v] = (r.start..v).find(|&w| {
                    let d = sub(p, g.positions[w]);
                    crate::mesh::vec3::norm(bx.min_image(d)) < tol
                        && crate::mesh::vec3::norm(d) > 0.5 * bx.min_length()
                });
            }
        }
        let n = self.seam_partner.iter().filter(|p| p.is_some()).count();
        if n > 0 {
            tracing::info!(
                vertices = n,
                "bim: periodic wall seams, duplicate rows replaced by traction continuity"
            );
        }
        self
    }

    /// Scale `s` of the seam continuity rows of wall `k`.
    fn seam_scale(&self, k: usize) -> f64 {
        (self.geometry.areas[k] / (4.0 * PI)).sqrt() / self.viscosity
    }

    /// The periodic zero-mode term `(1/V) sum_q (1 - lb_q) oint_q x (u . n) dS` (exact for linear elements:
    /// `int_T x (u . n) dS = (A/12) [sum_a x_a (u_a . n) + (sum_a x_a)(sum_b u_b . n)]`), or 0 in free space.
    fn zero_mode(&self, x: &[[f64; 3]]) -> [f64; 3] {
        let Some(v) = self.box_volume else {
            return [0.0; 3];
        };
        let mut m = [0.0; 3];
        for (q, faces) in self.geometry.faces.iter().enumerate() {
            let w = self.dl_weight[q];
            if w == 0.0 {
                continue;
            }
            for f in faces {
                let un: [f64; 3] = f.vertices.map(|i| crate::mesh::vec3::dot(x[i], f.normal));
                let sx = crate::mesh::vec3::add(
                    crate::mesh::vec3::add(f.corners[0], f.corners[1]),
                    f.corners[2],
                );
                let su = un[0] + un[1] + un[2];
                let mut acc = scale(sx, su);
                for a in 0..3 {
                    acc = add_scaled(acc, un[a], f.corners[a]);
                }
                m = add_scaled(m, w * f.area / 12.0, acc);
            }
        }
        scale(m, 1.0 / v)
    }

    fn any_wall(&self) -> bool {
        self.wall.iter().any(|w| *w)
    }

    fn any_double_layer(&self) -> bool {
        self.dl_weight.iter().any(|w| *w != 0.0)
    }

    /// Length scale `L_k = sqrt(S_k/(4 pi))` of the wall deflation term, or 0 for open walls.
    fn wall_deflation(&self, k: usize) -> f64 {
        if self.geometry.closed[k] {
            (self.geometry.areas[k] / (4.0 * PI)).sqrt() / self.viscosity
        } else {
            0.0
        }
    }

    /// `y = A x` for the unknowns `x` (velocity on capsules and bubbles, traction on walls), per vertex.
    pub fn apply(&self, x: &[[f64; 3]], y: &mut [[f64; 3]], scratch: &mut [[f64; 3]]) {
        self.apply_relaxed(x, y, scratch, 0.0);
    }

    /// [`System::apply`] with the layer products asked for a relative accuracy `accuracy` (0: full; see
    /// [`LayerOperator::double_layer_relaxed`]).
    pub fn apply_relaxed(
        &self,
        x: &[[f64; 3]],
        y: &mut [[f64; 3]],
        scratch: &mut [[f64; 3]],
        accuracy: f64,
    ) {
        let g = self.geometry;
        let mu = self.viscosity;
        // y <- sum_q (1 - lb_q) K_q u ; scratch <- sum_walls N_q f.
        if self.any_double_layer() {
            self.operator
                .double_layer_relaxed(x, &self.dl_weight, y, accuracy);
        } else {
            y.iter_mut().for_each(|v| *v = [0.0; 3]);
        }
        if self.any_wall() {
            self.operator
                .single_layer_relaxed(x, &self.wall_weight, scratch, accuracy);
        } else {
            scratch.iter_mut().for_each(|v| *v = [0.0; 3]);
        }
        let zm = self.zero_mode(x);
        for k in 0..g.n_objects() {
            let lb = self.lambda_bar[k];
            let flux: f64 = g.ranges[k]
                .clone()
                .map(|v| crate::mesh::vec3::dot(x[v], self.flux_weight[v]))
                .sum();
            if self.wall[k] {
                let c = self.wall_deflation(k) * flux / g.areas[k];
                for v in g.ranges[k].clone() {
                    let mut r = scale(scratch[v], 1.0 / (8.0 * PI * mu));
                    r = add_scaled(r, -1.0 / (8.0 * PI), y[v]);
                    r = crate::mesh::vec3::add(r, zm);
                    y[v] = add_scaled(r, c, g.vertex_normals[v]);
                }
                let s = self.seam_scale(k);
                for v in g.ranges[k].clone() {
                    if let Some(a) = self.seam_partner[v] {
                        y[v] = scale(sub(x[v], x[a]), s);
                    }
                }
            } else {
                let a = 2.0 / (1.0 + lb);
                let c = (1.0 - lb) / (1.0 + lb) * flux / g.areas[k];
                for v in g.ranges[k].clone() {
                    let inner = sub(
                        scale(y[v], 1.0 / (8.0 * PI)),
                        scale(scratch[v], 1.0 / (8.0 * PI * mu)),
                    );
                    let inner = sub(inner, zm);
                    let r = add_scaled(x[v], -a, inner);
                    y[v] = add_scaled(r, c, g.vertex_normals[v]);
                }
            }
        }
    }

    /// The right-hand side for given traction jumps (global numbering; wall entries ignored), prescribed wall
    /// velocities, bubble fluxes and the imposed velocity at each vertex ([`Scene::imposed_velocity`]).
    pub fn rhs(
        &self,
        scene: &Scene<'_>,
        traction: &[[f64; 3]],
        background: &[[f64; 3]],
        b: &mut [[f64; 3]],
    ) {
        let g = self.geometry;
        let mu = self.viscosity;
        let flux = NetFlux::new(scene, g);
        self.operator.single_layer(traction, &self.known_weight, b);
        for (k, obj) in scene.objects.iter().enumerate() {
            let lb = self.lambda_bar[k];
            match &obj.kind {
                ObjectKind::Wall { velocity } => {
                    for (i, v) in g.ranges[k].clone().enumerate() {
                        let r = add_scaled(background[v], -1.0 / (8.0 * PI * mu), b[v]);
                        b[v] = if self.seam_partner[v].is_some() {
                            [0.0; 3]
                        } else {
                            sub(r, velocity[i])
                        };
                    }
                }
                kind => {
                    // The surface flux Phi_k (= Q_k unless the fluxes have a net sum).
                    let q = if let ObjectKind::Bubble { .. } = kind {
                        flux.surface_flux[k]
                    } else {
                        0.0
                    };
                    let a = 2.0 / (1.0 + lb);
                    let c = (1.0 - lb) / (1.0 + lb) * q / g.areas[k];
                    for v in g.ranges[k].clone() {
                        let inner = add_scaled(background[v], -1.0 / (8.0 * PI * mu), b[v]);
                        b[v] = add_scaled(scale(inner, a), c, g.vertex_normals[v]);
                    }
                }
            }
        }
    }

    /// A block-diagonal preconditioner `M^{-1}`: identity on second-kind rows; on each wall the inverse of its
    /// self block `N_kk/(8 pi mu)` plus the deflation term (LU when small enough, else 3x3 vertex blocks).
    pub fn preconditioner(
        &self,
        self_block: impl Fn(usize) -> Option<Vec<f64>>,
        max_lu: usize,
    ) -> Preconditioner {
        let g = self.geometry;
        let mut blocks = Vec::new();
        for k in 0..g.n_objects() {
            if !self.wall[k] {
                continue;
            }
            let r = g.ranges[k].clone();
            let m = 3 * r.len();
            let Some(raw) = self_block(k) else { continue };
            let defl = self.wall_deflation(k) / g.areas[k];
            let s = self.seam_scale(k);
            let entry = |i: usize, j: usize| {
                let (vi, ci) = (r.start + i / 3, i % 3);
                let (vj, cj) = (r.start + j / 3, j % 3);
                if let Some(a) = self.seam_partner[vi] {
                    // The continuity row s (Delta f_b - Delta f_a) of `with_periodic_seams`.
                    let own = if i == j { s } else { 0.0 };
                    let other = if vj == a && cj == ci { s } else { 0.0 };
                    return own - other;
                }
                raw[i * m + j] / (8.0 * PI * self.viscosity)
                    + defl * g.vertex_normals[vi][ci] * self.flux_weight[vj][cj]
            };
            if m <= max_lu {
                let mat = DMatrix::from_fn(m, m, entry);
                blocks.push(PreconditionerBlock::Lu {
                    range: r.clone(),
                    lu: mat.lu(),
                });
            } else {
                let inv: Vec<nalgebra::Matrix3<f64>> = (0..r.len())
                    .map(|v| {
                        let b = nalgebra::Matrix3::from_fn(|i, j| entry(3 * v + i, 3 * v + j));
                        b.try_inverse().unwrap_or_else(nalgebra::Matrix3::identity)
                    })
                    .collect();
                blocks.push(PreconditionerBlock::Jacobi {
                    range: r.clone(),
                    inv,
                });
            }
        }
        Preconditioner { blocks }
    }
}

/// One diagonal block of the preconditioner.
enum PreconditionerBlock {
    Lu {
        range: std::ops::Range<usize>,
        lu: nalgebra::LU<f64, nalgebra::Dyn, nalgebra::Dyn>,
    },
    Jacobi {
        range: std::ops::Range<usize>,
        inv: Vec<nalgebra::Matrix3<f64>>,
    },
}

/// Block-diagonal preconditioner for the first-kind wall rows (identity elsewhere).
pub struct Preconditioner {
    blocks: Vec<PreconditionerBlock>,
}

impl Preconditioner {
    /// `out = M^{-1} v` on flattened per-vertex vectors.
    pub fn apply(&self, v: &[f64], out: &mut [f64]) {
        out.copy_from_slice(v);
        for b in &self.blocks {
            match b {
                PreconditionerBlock::Lu { range, lu } => {
                    let s = 3 * range.start..3 * range.end;
                    let rhs = DVector::from_column_slice(&v[s.clone()]);
                    if let Some(x) = lu.solve(&rhs) {
                        out[s].copy_from_slice(x.as_slice());
                    }
                }
                PreconditionerBlock::Jacobi { range, inv } => {
                    for (i, m) in range.clone().zip(inv) {
                        let x = m * nalgebra::Vector3::new(v[3 * i], v[3 * i + 1], v[3 * i + 2]);
                        out[3 * i..3 * i + 3].copy_from_slice(x.as_slice());
                    }
                }
            }
        }
    }

    /// Whether it does anything.
    pub fn is_identity(&self) -> bool {
        self.blocks.is_empty()
    }
}

/// Solve eq. (3.5) for `scene` with layer operator `operator` on `geometry` (already validated).
/// `self_block(k)` gives the single-layer self block of wall `k` for the preconditioner, if available.
pub fn solve_with<O: LayerOperator>(
    scene: &Scene<'_>,
    geometry: &Geometry,
    operator: &O,
    options: &SolverOptions,
    self_block: impl Fn(usize) -> Option<Vec<f64>>,
) -> Result<Solution> {
    let n = geometry.n_vertices();
    let kinds: Vec<&ObjectKind> = scene.objects.iter().map(|o| &o.kind).collect();
    let mut system = System::new(
        operator,
        geometry,
        &kinds,
        scene.viscosity,
        scene.box_volume(),
    );
    if let Domain::Periodic { bx, .. } = &scene.domain {
        system = system.with_periodic_seams(bx);
    }
    let mut traction = vec![[0.0; 3]; n];
    for (k, obj) in scene.objects.iter().enumerate() {
        if !obj.kind.is_wall() {
            traction[geometry.ranges[k].clone()].copy_from_slice(&obj.traction_jump);
        }
    }
    let mut background: Vec<[f64; 3]> = geometry
        .positions
        .iter()
        .map(|&x| scene.imposed_velocity(geometry, x))
        .collect();
    let flux = NetFlux::new(scene, geometry);
    if flux.sink != 0.0 {
        tracing::info!(
            total = flux.total,
            sink = flux.sink,
            "bim: net bubble flux in a periodic box, compensating sink term"
        );
        let e = sink_velocity(operator, geometry, flux.sink);
        background
            .iter_mut()
            .zip(&e)
            .for_each(|(b, e)| *b = crate::mesh::vec3::add(*b, *e));
    }
    let any_wall = system.any_wall();
    let bubbles = kinds.iter().any(|k| matches!(k, ObjectKind::Bubble { .. }));
    let explicit = !any_wall && !bubbles && !system.any_double_layer();
    type PerObject = Vec<Vec<[f64; 3]>>;
    let split = |x: &[[f64; 3]]| -> (PerObject, PerObject) {
        let mut vel = Vec::new();
        let mut tr = Vec::new();
        for (k, obj) in scene.objects.iter().enumerate() {
            let r = geometry.ranges[k].clone();
            match &obj.kind {
                ObjectKind::Wall { velocity } => {
                    vel.push(velocity.clone());
                    tr.push(x[r].to_vec());
                }
                _ => {
                    vel.push(x[r].to_vec());
                    tr.push(obj.traction_jump.clone());
                }
            }
        }
        (vel, tr)
    };
    if explicit {
        tracing::info!("bim: all lambda = 1, no walls, no bubbles: explicit velocity, no solve");
        let mut u = vec![[0.0; 3]; n];
        operator.single_layer(&traction, &vec![1.0; geometry.n_objects()], &mut u);
        for (ui, bi) in u.iter_mut().zip(&background) {
            *ui = plus(*bi, scale(*ui, -1.0 / (8.0 * PI * scene.viscosity)));
        }
        let (velocity, traction_jump) = split(&u);
        return Ok(Solution {
            velocity,
            traction_jump,
            path: SolvePath::Explicit,
            gmres: None,
        });
    }
    tracing::info!(
        first_kind = any_wall,
        flux_terms = bubbles,
        "bim: GMRES on eq. (3.5){}{}",
        if any_wall {
            " with a first-kind wall block"
        } else {
            ", no first-kind block"
        },
        if bubbles {
            " with bubble flux terms"
        } else {
            ", no flux terms"
        }
    );
    let mut b = vec![[0.0; 3]; n];
    system.rhs(scene, &traction, &background, &mut b);
    let precond = system.preconditioner(self_block, options.max_lu_block);
    // Initial guess: the right-hand side on second-kind rows, zero traction on walls.
    let mut x = b.clone();
    for (k, w) in system.wall.iter().enumerate() {
        if *w {
            x[geometry.ranges[k].clone()]
                .iter_mut()
                .for_each(|v| *v = [0.0; 3]);
        }
    }
    let mut scratch = vec![[0.0; 3]; n];
    // The requested tolerance bounds the error of the solution, not the residual: the error is the
    // residual amplified by the conditioning, which is O(1) on second-kind rows but grows on the first-kind
    // wall rows. GMRES is therefore asked for a residual ten times below the tolerance, so that the
    // iteration's error stays below the quadrature and Ewald errors it is combined with.
    let gopts = GmresOptions {
        tolerance: (GMRES_RESIDUAL_FRACTION * options.tolerance).max(1e-13),
        restart: options.restart,
        max_iterations: options.max_iterations,
    };
    let flat_b: Vec<f64> = b.as_flattened().to_vec();
    let mut y: Vec<f64> = x.as_flattened().to_vec();
    let relaxation = options.relaxation.then_some(Relaxation {
        max_accuracy: MAX_RELAXED_ACCURACY,
    });
    let report = gmres_relaxed(
        |v, out, eps| {
            let vin: &[[f64; 3]] = as_vec3(v);
            let vout: &mut [[f64; 3]] = as_vec3_mut(out);
            system.apply_relaxed(vin, vout, &mut scratch, eps);
        },
        |v, out| precond.apply(v, out),
        &flat_b,
        &mut y,
        &gopts,
        relaxation,
    )?;
    // GMRES updates the unknowns themselves (x += M^{-1} V y), so `y` holds the solution.
    x.as_flattened_mut().copy_from_slice(&y);
    tracing::info!(
        iterations = report.iterations,
        residual = report.residual,
        relaxed = report
            .accuracies
            .iter()
            .filter(|e| **e > options.tolerance)
            .count(),
        "bim: GMRES converged (residual from a full-accuracy product)"
    );
    let (velocity, traction_jump) = split(&x);
    Ok(Solution {
        velocity,
        traction_jump,
        path: SolvePath::Gmres {
            first_kind: any_wall,
            flux_terms: bubbles,
        },
        gmres: Some(report),
    })
}

fn as_vec3(v: &[f64]) -> &[[f64; 3]] {
    let (chunks, rest) = v.as_chunks::<3>();
    debug_assert!(rest.is_empty());
    chunks
}

fn as_vec3_mut(v: &mut [f64]) -> &mut [[f64; 3]] {
    let (chunks, rest) = v.as_chunks_mut::<3>();
    debug_assert!(rest.is_empty());
    chunks
}
