//! A matrix-free free-space layer operator for the run loop: direct sums over quadrature points for the far
//! field plus sparse near-field corrections, with no `3N x 3N` matrix (DESIGN.md section 5).
//!
//! The bim crate's `Fast` backend is periodic only (its far field is spectral Ewald) and its `Dense` backend
//! stores two `3N x 3N` matrices (15 GiB at 10242 vertices). This operator gives free-space scenes the same
//! quadrature as [`crate::bim::Dense`] with memory linear in `N`:
//!
//! - far field: every triangle's Radon 7-point rule (degree 5) as point sources, summed directly over all
//!   targets (`O(N_targets x 7 N_faces)` per apply, parallel over targets). Far from a target this *is* the
//!   regular rule that the dense assembly uses, accepted at `d >= eta R` with `eta = (4/eps)^(1/6)`
//!   ([`crate::bim::NearField`]);
//! - near field: for each target, the triangles that the dense backend treats as near get a correction
//!   block per source vertex: the accurate free-space integral (singular Duffy rule on the target's own
//!   triangles, adaptive subdivision when near-singular) minus the 7-point sum already in the far field.
//!   Blocks are assembled once per geometry and stored sparse (a few hundred per target);
//! - double layer: `(K u)_j(x0) = int u_i T_ijk(x - x0) n_k dS` with `r = x - x0` (source minus target,
//!   DESIGN.md section 3), singularity-subtracted on the target's own closed surface as in the dense backend:
//!   `K u(x0) = int (u - u(x0)) T n dS + (-4 pi) u(x0)`. The subtracted integral `I(x0) = int T n dS` is
//!   computed with the same far rule and corrections, so the subtraction is consistent to round-off.
//!
//! The result equals the dense backend's to its quadrature error, which the test `scene_free_space` holds
//! to the tolerance. Setup is `O(N)` (the near-field corrections) plus the `O(N^2)` self integrals of the
//! double layer; each apply is `O(N^2)` flops and `O(N)` memory.
//!
//! Cost. The direct sums are blocked ([`pair_sums`]): a task of [`TASK`] targets walks the sources in tiles
//! of [`TILE`] points (structure of arrays, a few tens of kB, resident in L1/L2) and each tile is reused
//! by all targets of the task, so the sources stream from memory `N/TASK` times instead of `N` times.
//! Before this (one pass over 112-byte source records per target), the level-4 capsule apply took 2.7 s and
//! the level-5 one 59 s on the loaded 2-core machine, 29-40 ns per target-source pair; the figures after
//! are in the issue-6 notes of branch `run` (`hemobim run -v` logs the setup phases at debug level).
//! Near-field blocks are merged per target by sorting (no linear search per face).
//!
//! Fast far field ([`FarField`]). The single layer's far field may instead go through the free-space
//! spectral Ewald plan of `hemobim-fmm` ([`hemobim_fmm::freespace::FreeSpacePlan`]: Hasimoto split,
//! real space by cell lists, smooth part by FFT with a truncated Green's function), over the same
//! 7-point sources, so the near-field corrections (accurate minus 7-point) stay as they are. The plan's
//! tolerance is a tenth of the quadrature tolerance ([`FAST_TOLERANCE_RATIO`]): the plan's RMS relative
//! error over the targets adds to the quadrature error in squares at 1 % of it. [`FreeSpaceDirect::new`]
//! chooses the fast plan when its modelled cost (the plan's `cost_ns` plus its setup, [`fast_setup_ns`])
//! is below the direct sum's ([`DIRECT_PAIR_NS`] per target-source pair) and logs the choice; the direct
//! sum stays the reference ([`FarField::Direct`]). The double layer's far field is always direct (the
//! free-space stresslet plan is not provided).
//!
//! Plan reuse. A run makes one operator per velocity evaluation. The plan's grid, FFT plans and
//! multiplier table depend on the planning box's sides and the tolerance only ([`planning_box`]: the
//! points' box rounded outwards to a power-of-two quantum), so [`FreeSpaceDirect::with_cached_plan`]
//! keeps the previous evaluation's plan when the parameters chosen for the new geometry are the same and
//! rebuilds only its cell lists and window weights. Measured with `examples/free_space_far_field` on the
//! level-5 capsule (2026-12-23, load 13, CPU seconds, one run): operator setup (corrections 0.5 plus
//! the plan) 0.86 with a new plan, 0.56 with the re-bound one; apply 0.74 and 0.70; one evaluation
//! 1.60 -> 1.26.

use std::collections::HashMap;
use std::f64::consts::PI;
use std::sync::Mutex;

use hemobim_fmm::freespace::{FreeSpaceOptions, FreeSpaceParams, FreeSpacePlan, bounding_box};

use rayon::prelude::*;

use crate::bim::green::Mat3;
use crate::bim::quadrature::{QPoint, point, regular_points};
use crate::bim::rules::TriangleRule;
use crate::bim::{Geometry, LayerOperator, NearField};
use crate::mesh::vec3::{dist, dot, sub};

/// Sparse correction row of one target: `(source vertex, 3x3 block)`.
type CorrectionRow = Vec<(usize, Mat3)>;

/// Targets per parallel task of the blocked direct sums.
const TASK: usize = 64;
/// Targets summed side by side in the innermost loop of the blocked direct sums.
const LANES: usize = 4;
/// Sources per tile of the blocked direct sums (`TILE x 48` bytes of positions and strengths).
const TILE: usize = 512;

/// How the single layer's far field is summed (module docs).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FarField {
    /// Direct sums over the quadrature points (the reference).
    Direct,
    /// The free-space spectral Ewald plan over the same points.
    Fast,
    /// The cheaper of the two by the cost models (the default of [`FreeSpaceDirect::new`]).
    Auto,
}

/// Tolerance of the fast far-field plan over the quadrature tolerance (module docs).
pub const FAST_TOLERANCE_RATIO: f64 = 0.1;

/// Modelled cost of one target-source pair of the blocked direct sums, ns on one core (measured with
/// `examples/free_space_far_field`, 2026-12-14, load 13: level 4, 9.2e7 pairs in 0.31 CPU-s; level 5,
/// 1.47e9 pairs in 6.05 CPU-s).
pub const DIRECT_PAIR_NS: f64 = 4.0;

/// Modelled setup cost of a fast plan (ns on one core): the parameter selection (`~ 5e7`), the
/// multiplier table (`~ 100 ns` per mode, half the grid), the window weights and cell lists (`~ 300 ns`
/// per point); measured with `examples/free_space_far_field`: 0.26 CPU-s at level 4 (grid 150^3),
/// 0.4 CPU-s at level 5 (grid 216^3).
pub fn fast_setup_ns(grid: [usize; 3], n_points: usize) -> f64 {
    let modes = grid.iter().map(|&m| m as f64).product::<f64>() / 2.0;
    5e7 + 100.0 * modes + 300.0 * n_points as f64
}

/// The box in which the fast far field is planned: the points' bounding box with its corners rounded
/// outwards to multiples of the quantum `q = 2^(floor(log2 L) - 4)` (`L` the longest side), so `L/q` is
/// in `[16, 32)` and each side is at most `2 q <= L/8` longer than the points'. The plan depends on the
/// sides only (its grids are periodic), so it can be kept while no side of the moving points crosses a
/// quantum ([`FreeSpaceDirect::with_cached_plan`]). Sides of zero length stay zero.
pub fn planning_box(sources: &[[f64; 3]], targets: &[[f64; 3]]) -> ([f64; 3], [f64; 3]) {
    let (lo, hi) = bounding_box(sources, targets);
    let ext: [f64; 3] = std::array::from_fn(|d| hi[d] - lo[d]);
    let lmax = ext.iter().cloned().fold(0.0, f64::max);
    if !(lmax.is_finite() && lmax > 0.0) {
        return (lo, hi);
    }
    let q = 2f64.powi(lmax.log2().floor() as i32 - 4);
    // corners on multiples of q (exact: q is a power of two), so the sides are exact multiples too
    (
        lo.map(|v| (v / q).floor() * q),
        hi.map(|v| (v / q).ceil() * q),
    )
}

/// Whether a plan made with parameters `a` computes what one with `b` does: equal splitting, cutoff,
/// truncation, grid, window and boxes (exact comparison: the parameters of a planning box are a
/// deterministic function of its sides and of the discrete choices of the cost model).
fn same_plan(a: &FreeSpaceParams, b: &FreeSpaceParams) -> bool {
    let side = |p: &FreeSpaceParams| -> [f64; 3] { std::array::from_fn(|d| p.hi[d] - p.lo[d]) };
    a.xi == b.xi
        && a.r_c == b.r_c
        && a.truncation_radius == b.truncation_radius
        && a.margin == b.margin
        && a.fft_box == b.fft_box
        && a.real_box == b.real_box
        && a.grid == b.grid
        && a.support == b.support
        && a.beta == b.beta
        && side(a) == side(b)
}

/// Matrix-free free-space single and double layer (module docs).
pub struct FreeSpaceDirect {
    n: usize,
    object_of: Vec<usize>,
    targets: Vec<[f64; 3]>,
    q: Vec<QPoint>,
    /// Positions of the quadrature points, in the order of `q`.
    q_pos: Vec<[f64; 3]>,
    sl_corr: Vec<CorrectionRow>,
    dl_corr: Vec<CorrectionRow>,
    /// Per target `-4 pi I - I(x0)` on objects whose double layer is wanted (zero elsewhere).
    dl_diag: Vec<Mat3>,
    any_dl: bool,
    /// The fast far-field plan of the single layer, when chosen.
    fast: Option<Mutex<FreeSpacePlan>>,
    /// Whether `fast` is a cached plan re-bound to this geometry.
    reused: bool,
}

impl FreeSpaceDirect {
    /// The operator for `geometry` with quadrature policy `near`; `double_layer[q]` says whether object `q`'s
    /// double layer is needed (its columns are zero otherwise, as in [`crate::bim::Dense`]). The single
    /// layer's far field is the cheaper of the direct sum and the fast plan ([`FarField::Auto`]).
    pub fn new(geometry: &Geometry, near: &NearField, double_layer: &[bool]) -> Self {
        Self::with_far_field(geometry, near, double_layer, FarField::Auto)
    }

    /// As [`FreeSpaceDirect::new`] with the far field chosen by `far` (`Fast` falls back to `Direct`,
    /// with a warning, if the plan cannot be made).
    pub fn with_far_field(
        geometry: &Geometry,
        near: &NearField,
        double_layer: &[bool],
        far: FarField,
    ) -> Self {
        Self::with_cached_plan(geometry, near, double_layer, far, None)
    }

    /// As [`FreeSpaceDirect::with_far_field`], reusing `cached` (a plan of an earlier operator, from
    /// [`FreeSpaceDirect::into_plan`]) when the parameters chosen for this geometry equal its own: its
    /// grid, FFT plans and multiplier table are kept and only the point data rebuilt
    /// ([`FreeSpacePlan::set_points`]). The parameters are chosen for a planning box whose sides are
    /// the points' rounded up to a power-of-two quantum ([`planning_box`]), so they change only when a
    /// side crosses a quantum, and they depend on the current geometry alone: the operator, and a run
    /// resumed from a checkpoint, are bit for bit the same with or without the cache.
    pub fn with_cached_plan(
        geometry: &Geometry,
        near: &NearField,
        double_layer: &[bool],
        far: FarField,
        cached: Option<FreeSpacePlan>,
    ) -> Self {
        let started = std::time::Instant::now();
        let rule = TriangleRule::radon7();
        let (q_pos, q) = regular_points(geometry, 0..geometry.n_objects());
        let n = geometry.n_vertices();
        let object_of: Vec<usize> = (0..n).map(|v| geometry.object_of(v)).collect();
        let bins = FaceBins::new(geometry, near);
        let t_bins = started.elapsed().as_secs_f64();
        let (sl_corr, dl_corr): (Vec<_>, Vec<_>) = (0..n)
            .into_par_iter()
            .map(|t| corrections(geometry, near, &rule, &bins, double_layer, t))
            .unzip();
        let t_corr = started.elapsed().as_secs_f64();
        let any_dl = double_layer.iter().any(|d| *d);
        let mut op = Self {
            n,
            object_of,
            targets: geometry.positions.clone(),
            q,
            q_pos,
            sl_corr,
            dl_corr,
            dl_diag: vec![[[0.0; 3]; 3]; n],
            any_dl,
            fast: None,
            reused: false,
        };
        if far != FarField::Direct
            && let Some((plan, reused)) = op.fast_plan(near, far, cached)
        {
            op.fast = Some(Mutex::new(plan));
            op.reused = reused;
        }
        let t_fast = started.elapsed().as_secs_f64();
        if any_dl {
            let own = op.own_dl_integrals(geometry, double_layer);
            op.dl_diag = own
                .iter()
                .map(|m| {
                    let mut d = [[0.0; 3]; 3];
                    for i in 0..3 {
                        for j in 0..3 {
                            d[i][j] = -m[i][j] + if i == j { -4.0 * PI } else { 0.0 };
                        }
                    }
                    d
                })
                .collect();
            for (t, d) in op.dl_diag.iter_mut().enumerate() {
                let k = op.object_of[t];
                if !(double_layer[k] && geometry.closed[k]) {
                    *d = [[0.0; 3]; 3];
                }
            }
        }
        tracing::debug!(
            vertices = n,
            bins_s = t_bins,
            corrections_s = t_corr - t_bins,
            fast_plan_s = t_fast - t_corr,
            dl_diagonal_s = started.elapsed().as_secs_f64() - t_fast,
            "free-space operator setup phases"
        );
        op
    }

    /// The plan of the fast far field, if any, for reuse by the next operator
    /// ([`FreeSpaceDirect::with_cached_plan`]).
    pub fn into_plan(self) -> Option<FreeSpacePlan> {
        self.fast
            .map(|m| m.into_inner().unwrap_or_else(|e| e.into_inner()))
    }

    /// The fast plan when `far` asks for it (or, for `Auto`, when it is modelled cheaper), logged;
    /// `cached` is re-bound to the points when its parameters are the ones chosen.
    fn fast_plan(
        &self,
        near: &NearField,
        far: FarField,
        cached: Option<FreeSpacePlan>,
    ) -> Option<(FreeSpacePlan, bool)> {
        let started = std::time::Instant::now();
        let tol = (near.tolerance * FAST_TOLERANCE_RATIO).max(1e-12);
        let opts = FreeSpaceOptions::new(tol);
        let (lo, hi) = planning_box(&self.q_pos, &self.targets);
        let params = match FreeSpacePlan::parameters_in(&self.q_pos, &self.targets, lo, hi, &opts) {
            Ok(p) => p,
            Err(e) => {
                tracing::warn!(error = %e, "free-space operator: no fast far-field plan, direct sums");
                return None;
            }
        };
        let direct_ns = DIRECT_PAIR_NS * (self.n as f64) * (self.q.len() as f64);
        let fast_ns = params.cost_ns + fast_setup_ns(params.grid, self.n + self.q.len());
        let use_fast = far == FarField::Fast || fast_ns < direct_ns;
        tracing::debug!(
            targets = self.n,
            sources = self.q.len(),
            plan_tolerance = tol,
            xi = params.xi,
            r_c = params.r_c,
            grid = ?params.grid,
            support = params.support,
            fast_model_s = fast_ns * 1e-9,
            direct_model_s = direct_ns * 1e-9,
            fast = use_fast,
            "free-space operator: far-field choice (modelled CPU seconds)"
        );
        if !use_fast {
            return None;
        }
        if let Some(mut plan) = cached
            && *plan.options() == opts
            && same_plan(plan.params(), &params)
        {
            match plan.set_points(&self.q_pos, &self.targets) {
                Ok(()) => {
                    tracing::debug!(
                        seconds = started.elapsed().as_secs_f64(),
                        "free-space operator: fast far-field plan reused (points re-bound)"
                    );
                    return Some((plan, true));
                }
                Err(e) => {
                    tracing::debug!(error = %e, "free-space operator: cached plan not reusable");
                }
            }
        }
        let plan = FreeSpacePlan::with_parameters(&self.q_pos, &self.targets, opts, params);
        match plan {
            Ok(p) => {
                tracing::debug!(
                    seconds = started.elapsed().as_secs_f64(),
                    memory_mib = p.memory_bytes() as f64 / 1048576.0,
                    "free-space operator: fast far-field plan made"
                );
                Some((p, false))
            }
            Err(e) => {
                tracing::warn!(error = %e, "free-space operator: no fast far-field plan, direct sums");
                None
            }
        }
    }

    /// Whether the fast far field's plan is a cached one re-bound to this geometry
    /// ([`FreeSpaceDirect::with_cached_plan`]).
    pub fn fast_plan_reused(&self) -> bool {
        self.reused
    }

    /// The far field in use for the single layer (`Direct` or `Fast`).
    pub fn far_field(&self) -> FarField {
        if self.fast.is_some() {
            FarField::Fast
        } else {
            FarField::Direct
        }
    }

    /// Number of quadrature-point sources of the far field.
    pub fn n_sources(&self) -> usize {
        self.q.len()
    }

    /// Stored near-field correction blocks (single and double layer).
    pub fn n_corrections(&self) -> (usize, usize) {
        (
            self.sl_corr.iter().map(Vec::len).sum(),
            self.dl_corr.iter().map(Vec::len).sum(),
        )
    }

    /// `I(x0) = int_{own surface} T_ijk(x - x0) n_k dS` for every target, with the far rule plus the
    /// corrections (zero for targets whose object needs no double layer or is open).
    fn own_dl_integrals(&self, geometry: &Geometry, double_layer: &[bool]) -> Vec<Mat3> {
        let mut acc: Vec<Mat3> = vec![[[0.0; 3]; 3]; self.n];
        for (k, range) in geometry.ranges.iter().enumerate() {
            if !(double_layer[k] && geometry.closed[k]) {
                continue;
            }
            let sel: Vec<usize> = (0..self.q.len())
                .filter(|&i| self.q[i].object == k)
                .collect();
            let pos: Vec<[f64; 3]> = sel.iter().map(|&i| self.q_pos[i]).collect();
            let data: Vec<[f64; 4]> = sel
                .iter()
                .map(|&i| {
                    let qp = &self.q[i];
                    [qp.normal[0], qp.normal[1], qp.normal[2], qp.weight]
                })
                .collect();
            // T_ijk n_k = -6 r_i r_j (r . n)/r^5 with r = x_q - x0: symmetric, six entries.
            let sums = pair_sums(
                &self.targets[range.clone()],
                &pos,
                &data,
                |r, d: &[f64; 4]| -> [f64; 6] {
                    let r2 = r[0] * r[0] + r[1] * r[1] + r[2] * r[2];
                    let ri = if r2 > 0.0 { 1.0 / r2.sqrt() } else { 0.0 };
                    let ri2 = ri * ri;
                    let rn = r[0] * d[0] + r[1] * d[1] + r[2] * d[2];
                    let c = -6.0 * d[3] * rn * ri2 * ri2 * ri;
                    [
                        c * r[0] * r[0],
                        c * r[1] * r[1],
                        c * r[2] * r[2],
                        c * r[0] * r[1],
                        c * r[0] * r[2],
                        c * r[1] * r[2],
                    ]
                },
            );
            for (t, m) in range.clone().zip(&sums) {
                let a = &mut acc[t];
                *a = [[m[0], m[3], m[4]], [m[3], m[1], m[5]], [m[4], m[5], m[2]]];
                for (s, blk) in &self.dl_corr[t] {
                    if self.object_of[*s] == k {
                        for i in 0..3 {
                            for j in 0..3 {
                                a[i][j] += blk[i][j];
                            }
                        }
                    }
                }
            }
        }
        acc
    }

    /// Positions and strengths of the quadrature points whose object has a non-zero weight.
    fn active_sources(&self, x: &[[f64; 3]], weights: &[f64]) -> (Vec<[f64; 3]>, Vec<[f64; 6]>) {
        let st = self.strengths(x, weights);
        let mut pos = Vec::with_capacity(st.len());
        let mut data = Vec::with_capacity(st.len());
        for ((qp, p), s) in self.q.iter().zip(&self.q_pos).zip(&st) {
            if weights[qp.object] != 0.0 {
                pos.push(*p);
                data.push([s[0], s[1], s[2], qp.normal[0], qp.normal[1], qp.normal[2]]);
            }
        }
        (pos, data)
    }

    /// Per quadrature point: `weights[object] w_q x(x_q)` interpolated linearly.
    fn strengths(&self, x: &[[f64; 3]], weights: &[f64]) -> Vec<[f64; 3]> {
        self.q
            .par_iter()
            .map(|qp| {
                let w = weights[qp.object] * qp.weight;
                let [a, b, c] = qp.vertices;
                std::array::from_fn(|d| {
                    w * (qp.phi[0] * x[a][d] + qp.phi[1] * x[b][d] + qp.phi[2] * x[c][d])
                })
            })
            .collect()
    }

    fn add_corrections(
        &self,
        corr: &[CorrectionRow],
        x: &[[f64; 3]],
        weights: &[f64],
        out: &mut [[f64; 3]],
    ) {
        out.par_iter_mut().zip(corr).for_each(|(o, list)| {
            for (s, m) in list {
                let w = weights[self.object_of[*s]];
                if w == 0.0 {
                    continue;
                }
                for j in 0..3 {
                    o[j] += w * (m[j][0] * x[*s][0] + m[j][1] * x[*s][1] + m[j][2] * x[*s][2]);
                }
            }
        });
    }
}

impl LayerOperator for FreeSpaceDirect {
    fn n_vertices(&self) -> usize {
        self.n
    }

    fn single_layer(&self, f: &[[f64; 3]], weights: &[f64], out: &mut [[f64; 3]]) {
        if let Some(plan) = &self.fast {
            // objects of zero weight give zero strengths; a poisoned lock only means another thread
            // panicked mid-apply, and the plan's buffers are rewritten by every apply
            let st = self.strengths(f, weights);
            let mut plan = plan.lock().unwrap_or_else(|e| e.into_inner());
            if plan.apply_stokeslet(&st, out).is_ok() {
                let t = plan.timings();
                drop(plan);
                tracing::trace!(
                    real_space_s = t.real_space,
                    spreading_s = t.spreading,
                    fft_s = t.fft,
                    kspace_s = t.kspace,
                    gathering_s = t.gathering,
                    total_s = t.total,
                    "free-space operator: fast far-field apply phases (wall)"
                );
                self.add_corrections(&self.sl_corr, f, weights, out);
                return;
            }
            // non-finite strengths: the direct sum below propagates them as the dense backend does
        }
        let (pos, data) = self.active_sources(f, weights);
        // S_ij(r) f_j = f_i/r + r_i (r . f)/r^3, r = x_q - x0.
        let sums = pair_sums(&self.targets, &pos, &data, |r, s: &[f64; 6]| -> [f64; 3] {
            // A coincident point (r = 0) contributes nothing; branch-free so that the lanes vectorise.
            let r2 = r[0] * r[0] + r[1] * r[1] + r[2] * r[2];
            let ri = if r2 > 0.0 { 1.0 / r2.sqrt() } else { 0.0 };
            let rf = (r[0] * s[0] + r[1] * s[1] + r[2] * s[2]) * ri * ri * ri;
            [
                s[0] * ri + r[0] * rf,
                s[1] * ri + r[1] * rf,
                s[2] * ri + r[2] * rf,
            ]
        });
        out.copy_from_slice(&sums);
        self.add_corrections(&self.sl_corr, f, weights, out);
    }

    fn double_layer(&self, u: &[[f64; 3]], weights: &[f64], out: &mut [[f64; 3]]) {
        if !self.any_dl {
            out.fill([0.0; 3]);
            return;
        }
        let (pos, data) = self.active_sources(u, weights);
        // u_i T_ijk n_k = -6 r_j (r . u)(r . n)/r^5, r = x_q - x0 (source minus target).
        let sums = pair_sums(&self.targets, &pos, &data, |r, s: &[f64; 6]| -> [f64; 3] {
            let r2 = r[0] * r[0] + r[1] * r[1] + r[2] * r[2];
            let ri = if r2 > 0.0 { 1.0 / r2.sqrt() } else { 0.0 };
            let ri2 = ri * ri;
            let ru = r[0] * s[0] + r[1] * s[1] + r[2] * s[2];
            let rn = r[0] * s[3] + r[1] * s[4] + r[2] * s[5];
            let c = -6.0 * ru * rn * ri2 * ri2 * ri;
            [c * r[0], c * r[1], c * r[2]]
        });
        out.copy_from_slice(&sums);
        self.add_corrections(&self.dl_corr, u, weights, out);
        for (t, o) in out.iter_mut().enumerate() {
            let w = weights[self.object_of[t]];
            if w == 0.0 {
                continue;
            }
            let m = &self.dl_diag[t];
            for j in 0..3 {
                o[j] += w * (m[j][0] * u[t][0] + m[j][1] * u[t][1] + m[j][2] * u[t][2]);
            }
        }
    }
}

/// `out[t] = sum_j kernel(x_j - y_t, data_j)` for every target `y_t`: the direct sum over point sources,
/// blocked in tasks of [`TASK`] targets (parallel) times tiles of [`TILE`] sources so that each tile is read
/// from memory once per task (module docs). The order of the additions per target is fixed (source order),
/// so the result does not depend on the number of threads.
fn pair_sums<D: Sync, const C: usize>(
    targets: &[[f64; 3]],
    sources: &[[f64; 3]],
    data: &[D],
    kernel: impl Fn([f64; 3], &D) -> [f64; C] + Sync,
) -> Vec<[f64; C]> {
    let mut out = vec![[0.0; C]; targets.len()];
    out.par_chunks_mut(TASK)
        .zip(targets.par_chunks(TASK))
        .for_each(|(acc, ys)| {
            for (tile_x, tile_d) in sources.chunks(TILE).zip(data.chunks(TILE)) {
                for (a, y) in acc.chunks_mut(LANES).zip(ys.chunks(LANES)) {
                    // LANES targets side by side (the last group padded with its first target, whose
                    // extra sums are dropped): the lane loop below is independent per lane and vectorises.
                    let mut yl = [y[0]; LANES];
                    yl[..y.len()].copy_from_slice(y);
                    let mut s = [[0.0; C]; LANES];
                    s[..a.len()].copy_from_slice(a);
                    for (x, d) in tile_x.iter().zip(tile_d) {
                        for l in 0..LANES {
                            let v = kernel([x[0] - yl[l][0], x[1] - yl[l][1], x[2] - yl[l][2]], d);
                            for c in 0..C {
                                s[l][c] += v[c];
                            }
                        }
                    }
                    let n = a.len();
                    a.copy_from_slice(&s[..n]);
                }
            }
        });
    out
}

/// Face centroids hashed into cubic bins of the near-field reach `eta R_max`.
struct FaceBins {
    size: f64,
    bins: HashMap<[i64; 3], Vec<(usize, usize)>>,
}

impl FaceBins {
    fn new(geometry: &Geometry, near: &NearField) -> Self {
        let rmax = geometry
            .faces
            .iter()
            .flatten()
            .map(|f| f.radius)
            .fold(0.0, f64::max);
        let size = (near.eta * rmax).max(f64::MIN_POSITIVE);
        let mut bins: HashMap<[i64; 3], Vec<(usize, usize)>> = HashMap::new();
        for (k, faces) in geometry.faces.iter().enumerate() {
            for (i, f) in faces.iter().enumerate() {
                bins.entry(Self::key(size, f.centroid))
                    .or_default()
                    .push((k, i));
            }
        }
        Self { size, bins }
    }

    fn key(size: f64, x: [f64; 3]) -> [i64; 3] {
        x.map(|c| (c / size).floor() as i64)
    }

    /// Faces whose centroid lies within one bin of `x` (every face with `|x - c| < eta R_max`).
    fn around(&self, x: [f64; 3], mut f: impl FnMut(usize, usize)) {
        let b = Self::key(self.size, x);
        for i in -1..=1 {
            for j in -1..=1 {
                for k in -1..=1 {
                    if let Some(list) = self.bins.get(&[b[0] + i, b[1] + j, b[2] + k]) {
                        for &(o, fi) in list {
                            f(o, fi);
                        }
                    }
                }
            }
        }
    }
}

/// Near-field correction blocks of target `t`: per source vertex, the accurate minus the 7-point free-space
/// integrals over its near triangles.
fn corrections(
    geometry: &Geometry,
    near: &NearField,
    rule: &TriangleRule,
    bins: &FaceBins,
    double_layer: &[bool],
    t: usize,
) -> (CorrectionRow, CorrectionRow) {
    let x0 = geometry.positions[t];
    let k = geometry.object_of(t);
    // Per near face and corner one entry; merged per source vertex by sorting at the end.
    let mut sl: CorrectionRow = Vec::new();
    let mut dl: CorrectionRow = Vec::new();
    bins.around(x0, |q, fi| {
        let face = &geometry.faces[q][fi];
        let vertex = if q == k {
            face.vertices.iter().position(|&v| v == t)
        } else {
            None
        };
        if vertex.is_none() && !near.is_near_centroid(face.centroid, face.radius, x0) {
            return;
        }
        let want_dl = double_layer[q];
        // Both kernels are symmetric in (i, j): the blocks are accumulated as their 6 entries
        // `SYM = [xx, xy, xz, yy, yz, zz]`, each term computed and added exactly as the full 3 x 3 loop
        // would (so the blocks are the same bits), and expanded at the end.
        let mut s_blk = [[0.0; 6]; 3];
        let mut d_blk = [[0.0; 6]; 3];
        let n = face.normal;
        let corners = face.corners;
        // On a triangle touching x0, (x - x0) . n = 0: the double layer vanishes there.
        let dl_here = want_dl && vertex.is_none();
        near.visit(&corners, face.area, x0, vertex, &mut |x, phi, w| {
            let r = sub(x, x0);
            let (s, t) = kernels_sym(r, n, dl_here);
            for a in 0..3 {
                let wa = w * phi[a];
                for m in 0..6 {
                    s_blk[a][m] += wa * s[m];
                }
                if dl_here {
                    for m in 0..6 {
                        d_blk[a][m] += wa * t[m];
                    }
                }
            }
        });
        for (p, &wq) in rule.points.iter().zip(&rule.weights) {
            let x = point(&corners, *p);
            if dist(x, x0) == 0.0 {
                continue;
            }
            let r = sub(x, x0);
            let (s, t) = kernels_sym(r, n, want_dl);
            let w = wq * face.area;
            for a in 0..3 {
                let wa = w * p[a];
                for m in 0..6 {
                    s_blk[a][m] -= wa * s[m];
                }
                if want_dl {
                    for m in 0..6 {
                        d_blk[a][m] -= wa * t[m];
                    }
                }
            }
        }
        let s_blk = s_blk.map(unpack_sym);
        let d_blk = d_blk.map(unpack_sym);
        for a in 0..3 {
            sl.push((face.vertices[a], s_blk[a]));
            if want_dl {
                dl.push((face.vertices[a], d_blk[a]));
            }
        }
    });
    (merge(sl), merge(dl))
}

/// The index pairs `(i, j)` of the 6 entries of a symmetric 3 x 3 block, in its packed order.
const SYM: [(usize, usize); 6] = [(0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)];

/// The free-space Stokeslet `S_ij(r)` and, when `with_dl`, the stresslet `T_ijk(r) n_k` as their 6 packed
/// entries ([`SYM`]), each computed as [`crate::bim::green::stokeslet_free`] and
/// [`crate::bim::green::stresslet_n_free`] compute it (the same
/// bits); the stresslet is zero without `with_dl`.
#[inline]
fn kernels_sym(r: [f64; 3], n: [f64; 3], with_dl: bool) -> ([f64; 6], [f64; 6]) {
    let r2 = dot(r, r);
    let ri = 1.0 / r2.sqrt();
    let ri3 = ri / r2;
    let mut s = [0.0; 6];
    let mut t = [0.0; 6];
    for (m, &(i, j)) in SYM.iter().enumerate() {
        s[m] = r[i] * r[j] * ri3;
        if i == j {
            s[m] += ri;
        }
    }
    if with_dl {
        let c = -6.0 * dot(r, n) / (r2 * r2 * r2.sqrt());
        for (m, &(i, j)) in SYM.iter().enumerate() {
            t[m] = c * r[i] * r[j];
        }
    }
    (s, t)
}

/// The full 3 x 3 block of 6 packed symmetric entries ([`SYM`]).
fn unpack_sym(p: [f64; 6]) -> Mat3 {
    let mut m = [[0.0; 3]; 3];
    for (k, &(i, j)) in SYM.iter().enumerate() {
        m[i][j] = p[k];
        m[j][i] = p[k];
    }
    m
}

/// Sums the blocks of equal source vertex (stable sort: the summation order is the visiting order).
fn merge(mut list: CorrectionRow) -> CorrectionRow {
    list.sort_by_key(|(v, _)| *v);
    let mut out: CorrectionRow = Vec::with_capacity(list.len() / 2);
    for (v, m) in list {
        match out.last_mut() {
            Some((w, acc)) if *w == v => {
                for (a, b) in acc.iter_mut().zip(&m) {
                    for (x, y) in a.iter_mut().zip(b) {
                        *x += y;
                    }
                }
            }
            _ => out.push((v, m)),
        }
    }
    out
}
