//! The `Fast` backend (periodic box): the far field through hemobim-fmm's spectral Ewald [`EwaldPlan`], the
//! near field by local corrections (DESIGN.md section 5).
//!
//! **Far-field sources.** The sources of the fast sums are the regular rule's quadrature points of every
//! triangle (Radon's 7 points, degree 5), with strength `w_q A_T f(x_q)` (`f` interpolated linearly), so that
//! far from a target the fast sum *is* the regular quadrature that [`super::dense`] uses there. One point
//! source per vertex, `q_j = A_j f_j` (DESIGN.md section 5), is the vertex rule, of degree 1: measured on two
//! 642-vertex discocytes 0.1 apart (`cargo run --release --example far_rule_decay`), its far-field error
//! relative to the whole layer is, for a correction zone of radius `D` (mean edge `h`),
//!
//! ```text
//! D/h              2        4        8        16       24
//! vertex, single   1.0e-3   5.5e-4   2.3e-4   3.9e-5   9.4e-6
//! vertex, double   2.2e-2   6.8e-3   1.3e-3   7.5e-5   1.6e-5
//! Radon 7, single  1.6e-8   4.6e-10  2.4e-11  2.9e-13  2.3e-14
//! Radon 7, double  1.1e-6   1.4e-8   5.2e-10  1.3e-12  6.5e-14
//! ```
//!
//! The vertex rule's error decays like `h^2/(a D)` (the per-triangle error `A R^2 d^-3` summed over the
//! surface outside `D`; `a` the object size), so even a zone of the whole cell (`D/h = 16`) leaves 1e-4 in the
//! double layer: vertex sources cannot meet tolerances below ~1e-3 and are not offered. Radon's rule has a
//! per-triangle error `(R/d)^6` whose sum over the surface outside `D` is `~ (h/D)^5 (h/a)`.
//!
//! **Correction zone.** For each target, the triangles of object `q` whose centroid lies within
//! `D_q = h_q max(2, (4 c (h_q/a_q)/tol)^(1/5))` (nearest periodic image; `h_q` the mean edge length,
//! `a_q = sqrt(S_q/(4 pi))`, `c = 3e-4` fitted to the table above: `(h/D)^5 (h/a) c` bounds the double-layer
//! rows with a margin of ~1.2, the single-layer rows by 40) get a correction: the accurate free-space integral
//! ([`NearField`]: singular or adaptive) minus the free-space kernel at the same 7 points. The factor 4 keeps
//! the far-field quadrature error at a quarter of the tolerance. At 1e-6 on 642-vertex RBCs this is
//! `D = 2.7 h`, against `12.6 R ~ 7.3 h` when the zone was the per-triangle acceptance radius of
//! [`NearField`]: 44 (target, source) pairs per target on 10 cells, 4.4 KiB per vertex for both layers,
//! against ~125 KiB per vertex before. The periodic remainder `S^per - S` is carried by the fast sum at the 7
//! points, as in the dense backend.
//!
//! **Real space.** The Ewald real-space part of the 7-point sources is folded into the same sparse rows at
//! setup: for every triangle with a point within the plan's cutoff `r_c` of the target,
//! `w_q A_T phi_a S^R(x_q - x0)` (and `T^R_ijk(x_q - x0) n_k`, the double layer's `r = x - x0`) is added
//! to the block of corner `a`, over *every* periodic image of the triangle within `r_c`: the real-space
//! part of the Ewald split is the lattice sum `sum_p S^R(x - p)`, and in a box shorter than twice the
//! cutoff more than the nearest image contributes (the unit test of this module holds the rows to the
//! classical sum of `hemobim_fmm::direct` at 2e-15 in a box shorter than `r_c`, where the nearest image
//! alone is 12 % off; hemobim-fmm's single-node real-space sum agrees there too, 2e-15). The kernel is
//! evaluated from hemobim-fmm's tabulated radial factors (`kernels::radial::RadialTable`, within 1e-14 of
//! the closed forms), so the rows equal the plan's real-space sum to round-off, and an apply runs only the
//! plan's k-space part ([`EwaldPart::Fourier`]) plus one sparse 3x3-block product. The rows then hold
//! every vertex within `r_c + R` (`R` the largest face radius): 282 per target on 10 RBCs at 1e-6 instead
//! of 45 (module docs, "Storage", for the bytes). Since the rows make real-space pairs free at apply
//! time, `xi` is lowered to [`XI_FACTOR`] = 0.8 times hemobim-fmm's choice (whose cost model prices those
//! pairs; module docs, "Splitting parameter", for the problem it is chosen on): coarser grids,
//! longer cutoff, more rows. The relaxed plans use the same `xi` (their real space is the full-accuracy
//! rows'). Measured on 10 / 50 RBCs at 1e-6, load ~21 (CPU s of one double-layer apply / one solve; before
//! -> after folding, same run): 0.74 -> 0.42 / 7.97 -> 4.50 at 10 cells, 3.07 -> 1.60 / 29.6 -> 17.7 at
//! 50 cells; `xi` factor 0.8 then takes 10 cells to 0.20 / 2.62 (load 28).
//!
//! **The distributed operator** (`crate::parallel::DistFast`) plans with the same options
//! (`split_options`, `single_options`, the same choice of folding the single layer), applies the same
//! parts of the distributed plans, and assembles the rows of
//! its owned targets with the same function as this operator (`assemble_rows`), so a row is the same
//! bit for bit on whichever rank owns it and the two operators differ by the round-off of the distributed
//! k-space sum only (issue 7's 1e-12; `tests/mpi_run.rs`).
//!
//! **Setup cost.** The rows are most of the setup (10 RBCs at 1e-6: ~75 % of its CPU time); within them,
//! the near-field quadrature (adaptive subdivision, free-space kernels) and the real-space kernel at
//! 7 points of ~560 triangles per target take about equal shares. The real space reads the tabulated
//! radial factors (no `erfc`/`exp` per pair) and every block is accumulated as its 6 symmetric
//! components: on 10 RBCs (machine at load ~12.5, same run) the process's CPU time of the whole
//! `bench bim` row went from 12.2 to 8.8 s and the rows' wall time from 14.7 to 10.9 s.
//!
//! **Other far-field rules, not taken.** A cheaper rule for the sources (3-point degree 2, 6-point degree
//! 4) has a far-field error `c_p (h/D)^p (h/a)` (module docs above, with `p` the degree): at 1e-6 on
//! 642-vertex RBCs (`h/a ~ 0.17`) degree 2 needs `D ~ 14 h` (25 times the correction pairs) and degree 4
//! `D ~ 4 h` for 14 % fewer sources. A cheap rule for the k-space part only meets the same bound beyond
//! `r_c ~ 3 h`, since there `S^k ~ S`; its smoothing scale `1/xi ~ 0.9 h` is no coarser than the mesh.
//! Neither was built.
//!
//! **Splitting parameter.** hemobim-fmm chooses `xi` for the whole scene by its cost model, and that
//! choice moves with the grid sizes it can pick (`2^a 3^b 5^c`) and the `log M` of the FFT: on the
//! `bench bim` scenes at 1e-6 (`cargo run --release --example fast_split_params`) the stresslet's
//! `xi` was 6.74, 6.07, 6.42, 5.89 at 10, 50, 100, 200 RBCs, so the rows' cutoff (0.8 of it) `r_c` = 0.73,
//! 0.81, 0.76, 0.83 and their reach `r_c + R` 0.82, 0.90, 0.86, 0.93: 282, 342, 296, 401 pairs per target
//! (the row length grows like the reach to the power ~3.5 here, as the neighbours' surfaces come within
//! it). [`split_options`] instead takes hemobim-fmm's choice for a reference cube of [`REFERENCE_SOURCES`]
//! sources at the scene's density, a function of the tolerance and the density only: `xi` = 5.20 and
//! `r_c` = 0.755 for the stresslet (6.00 and 0.61 for the Stokeslet) at every size, 302, 302, 292, 285 pairs
//! per target at 10, 50, 100, 200 cells. The jump from 296 to 401 pairs per target between 100 and 200
//! cells had two causes (same example, `OLD_LATTICE=1`): the longer reach (0.86 -> 0.93; at the 100-cell
//! lattice 296 -> 358 pairs) and the 200-cell lattice of the benchmark, whose rims were 0.13 apart against
//! 0.35-0.68 at the other sizes (358 -> 406 at the same reach). That lattice also put 3.2 faces of other
//! cells per target into the near zone (`D` = 0.35; none at the other sizes), each integrated by adaptive
//! subdivision at about one edge length: with twice the targets and 1.35 times the pairs per target
//! (2.7 times the pairs) this is why the setup grew 6.5 times from 100 to 200 cells. The lattice of
//! `bench::rbc_lattice` now keeps the widest gaps (0.55 at 200 cells).
//!
//! **Storage.** Per target and per layer, the source vertices of its nonzero blocks (compressed rows, `u32`
//! indices) and one symmetric 3x3 block per source (`S_ij` and `T_ijk n_k` are symmetric in `i, j`):
//! 6 `f64`, 52 bytes per (target, source) block, or 6 `f32`, 28 bytes, for a double-layer row whose
//! rounding is bounded well below the tolerance. Rounding a block to `f32` changes each component by at
//! most `2^-24` of itself, so row `t`'s product changes by at most `2^-24 B_t max_s |u_s|`, with
//! `B_t = max_i sum_s sum_j |M_ts,ij|` its absolute row sum. In eq. (3.5) a second-kind row carries
//! `K u` times `2 (1 - lambda)/((1 + lambda) 8 pi)`, at most `1/(4 pi)` in magnitude, so a row is stored
//! as `f32` when `2^-24 B_t <= 0.1 * 4 pi tol` (`ROUNDING_SHARE`): its rounding then adds at most a
//! tenth of the tolerance to that row of the system, relative to the largest density, in the worst case
//! of aligned rounding errors (a wall row carries `(1 - lambda)/(8 pi)` times `K u` of the other objects,
//! so there the share is `|1 - lambda|/2` of that tenth). On 642-vertex RBCs `B_t` is 8.7 on average
//! and 13 at most (10 cells, 1e-6), against a budget of 21 at 1e-6 and 2.1 at 1e-7: every double-layer
//! row is `f32` at 1e-6 and above, none at 1e-7 and below (the unit test holds the narrow rows to the
//! bound; the measured difference is below a tenth of it). Against the Ewald reference at the issue's
//! resolution (`hemobim -q bench bim --cells 2 --level 3 --tol 1e-5,1e-6 --ewald-reference`, load 9)
//! the solve's RMS error is 5.30e-6 and 3.55e-7 with `f32` rows (session 6, `f64` rows: 5.5e-6 and
//! 3.9e-7). The single layer's rows stay `f64` (their
//! sum has units of length, and they are a sixth of the blocks). At 200 RBCs and 1e-6 the rows take
//! 1120 MiB instead of 1828. The layers keep separate rows, since their reaches
//! differ: the single layer's cutoff is shorter than the double layer's at the same tolerance, and when
//! its real space is not folded ([`Fast::with_options`], scenes without walls, which apply the single
//! layer once per solve) its rows hold the near zone alone and its plan sums the real space at that apply.
//! Assembled once, in parallel over targets.
//!
//! Double layer: `(K u)_j(x0) = int u_i T_ijk(x - x0) n_k dS` has `r = x - x0`, the fast layer's stresslet
//! sum `r = x_t - x_s`; `T` is odd, so `K u` is minus the fast stresslet sum with `f = u` (DESIGN.md
//! section 3). The singularity subtraction needs `I(x0) = int_{own surface} T^per n dS` with the same
//! quadrature: it is obtained from three fast sums with `u = e_i` on every closed surface, minus the other
//! surfaces' exact contribution `8 pi V_q/V delta_ij` (the periodic divergence identity of [`super::periodic`]).
//!
//! **Where the time went before the real space was folded** (`hemobim -q bench bim --cells 10,50,100 --dense-max-vertices 0`, 642-vertex
//! RBCs, lambda 5, tol 1e-6, 2 threads, 2026-12-13 on a machine at load 15-20, so wall times are ~3-4 times
//! the idle ones; the CPU seconds divided by 2 are the load-independent figure). One double-layer apply at
//! 10 cells: real-space sum 40 %, spreading 29 %, FFTs 12 %, k-space scaling 8 %, window weights 7 %,
//! gathering 2 %, interpolation to the sources and the near-field corrections below 1 % together. The apply
//! is the Ewald sum of 14 sources per vertex (7 points on ~2 triangles). One solve is 16 applies at 13
//! iterations (the initial and final true residuals, the right-hand side) and < 1 % GMRES overhead. The setup
//! is correction rows ~45 %, the double-layer diagonal (three full applies) ~35 %, the plans ~20 %. CPU
//! seconds of one double-layer apply / one solve with the operator built: 0.81 / 9.3 (10 cells), 3.65 / 38.6
//! (50), 8.69 / 97 (100): idle 2-thread estimates 0.4 / 4.7, 1.8 / 19, 4.3 / 48 s, about linear in `N`.
//!
//! **Inexact products.** Besides the plans at the requested tolerance `tol`, the double layer has levels
//! at `100 tol` and `1000 tol` (levels above 1e-2 are left out), each planned on its first use (the
//! single layer's looser plans too, since only walls apply it inside GMRES). A product asked for a relative accuracy
//! `eps` ([`LayerOperator::double_layer_relaxed`], from [`super::gmres::gmres_relaxed`]) uses the loosest
//! plan whose tolerance is at most `eps`. Only the Ewald error is loosened: the sources, the 7-point rule
//! and the near-field corrections are the same, so the far-field quadrature error (which is not random
//! and would not be damped by GMRES) stays at the requested tolerance. A `10 tol` level was dropped in
//! session 6: on 10 RBCs at 1e-6 it had the full plan's grid (72^3, support 6 against 7) and cost
//! 37 MiB, 12 % of the operator's memory, for products about 15 % cheaper than the full plan's.
//!
//! **Memory** (session 7; issue 5 asks for a peak below 4 GiB at 200 RBCs). What is held for the life
//! of the operator is the rows, the double layer's full-accuracy plan with its prepared points, and the
//! sources; the other plans exist only while they are used, and never two of them at once:
//! - the unfolded single layer (scenes without walls apply it once per solve, for the right-hand side)
//!   is planned at each product and dropped after it (`Fast::single_layer_unfolded`): first its real
//!   space, with the cell lists prepared for it, then its k space, with the window weights; the
//!   plan's grids are written by the k-space part only, so they are not resident before it. The
//!   relaxed double-layer plans are dropped before it. At 200 RBCs the plan and its points were
//!   1073 MiB held from setup to the end; the product now makes them in 2-4 s (machine at load 10),
//!   paid in the solve instead of the setup, and twice in `bench bim` (which times one single-layer
//!   product before the solve);
//! - a relaxed double-layer level is planned at its first use and the tighter levels are dropped then:
//!   GMRES asks for looser products as its residual falls (module docs of [`super::gmres`]), so within
//!   a solve a tighter level is not asked for again (after a restart it would be remade). At 200 RBCs
//!   the two levels were 1062 MiB of plans and points from the setup on; now at most 594 MiB at a time,
//!   and their planning (1.2-1.8 s each, load 10) moved from the setup into the solve.
//!
//! The peak of `hemobim -v bench bim --cells 200 --dense-max-vertices 0` (VmHWM, sampled over the run)
//! went from 5738 MiB, reached at the end of the solve with every plan resident, to 3421 MiB, reached
//! during the right-hand side's single-layer product (rows 1120, double-layer plan and points 871,
//! sources and geometry ~370, the transient single-layer plan and points ~1030); the relaxed levels'
//! peak during GMRES is ~3310 MiB.

use super::error::{BimError, Result};
use super::geometry::Geometry;
use super::green::{Mat3, stokeslet_free};
use super::operator::LayerOperator;
use super::quadrature::{NearField, QPoint, point, regular_points};
use super::rules::TriangleRule;
use crate::mesh::vec3::{add, dist, sub};
use hemobim_fmm::direct::EwaldPart;
use hemobim_fmm::kernels::radial::RadialTable;
use hemobim_fmm::{EwaldOptions, EwaldPlan, KernelKind, PeriodicBox, PhaseTimings, PreparedPoints};
use rayon::prelude::*;
use std::f64::consts::PI;
use std::sync::{Mutex, OnceLock};
use std::time::Instant;

/// A symmetric 3x3 block `[xx, yy, zz, xy, xz, yz]`.
type Sym3 = [f64; 6];

/// Fitted constant `c` of the far-field error model `c (h/D)^5 (h/a)` of the 7-point sources (module docs).
const FAR_ERROR_CONSTANT: f64 = 3e-4;

/// Targets whose correction rows are assembled at once (bounds the rows' transient copy).
const ROW_CHUNK: usize = 2048;

/// Smallest correction radius, in mean edge lengths.
const MIN_ZONE_EDGES: f64 = 2.0;

/// `m x` for a symmetric block.
#[inline]
fn sym_apply(m: &Sym3, x: [f64; 3]) -> [f64; 3] {
    [
        m[0] * x[0] + m[3] * x[1] + m[4] * x[2],
        m[3] * x[0] + m[1] * x[1] + m[5] * x[2],
        m[4] * x[0] + m[5] * x[1] + m[2] * x[2],
    ]
}

/// Unit roundoff of `f32`, `2^-24`: a block component stored narrow is off by at most this fraction.
const F32_ROUNDOFF: f64 = 5.960464477539063e-8;

/// Share of the tolerance that storing double-layer blocks as `f32` may add to a product, in the
/// worst case (module docs, "Storage"); [`narrow_budget`].
const ROUNDING_SHARE: f64 = 0.1;

/// The largest row sum `B_t` of a double-layer row ([`row_sum`]) whose blocks are stored as `f32` at
/// tolerance `tol`: `2^-24 B_t <= ROUNDING_SHARE 4 pi tol` (module docs, "Storage").
fn narrow_budget(tol: f64) -> f64 {
    ROUNDING_SHARE * 4.0 * PI * tol / F32_ROUNDOFF
}

/// `B_t = max_i sum_s sum_j |M_ts,ij|`, the infinity norm of the row's 3x3 blocks side by side: the
/// product's component `i` changes by at most `2^-24 B_t max_s |x_s|` when the blocks are rounded to
/// `f32`.
fn row_sum(row: &[(u32, Sym3)]) -> f64 {
    let mut r = [0.0f64; 3];
    for (_, m) in row {
        r[0] += m[0].abs() + m[3].abs() + m[4].abs();
        r[1] += m[3].abs() + m[1].abs() + m[5].abs();
        r[2] += m[4].abs() + m[5].abs() + m[2].abs();
    }
    r[0].max(r[1]).max(r[2])
}

/// Compressed rows with blocks of component type `T` (`f64` or `f32`): row `t` holds the source
/// vertices `sources[offsets[t]..offsets[t + 1]]` and their blocks.
#[derive(Debug)]
struct Csr<T> {
    offsets: Vec<usize>,
    sources: Vec<u32>,
    blocks: Vec<[T; 6]>,
}

impl<T> Default for Csr<T> {
    fn default() -> Self {
        Self {
            offsets: vec![0],
            sources: Vec::new(),
            blocks: Vec::new(),
        }
    }
}

impl<T: Copy + Into<f64>> Csr<T> {
    fn bytes(&self) -> usize {
        self.offsets.capacity() * 8
            + self.sources.capacity() * 4
            + self.blocks.capacity() * std::mem::size_of::<[T; 6]>()
    }

    fn push_row(&mut self, row: impl Iterator<Item = (u32, [T; 6])>) {
        for (s, m) in row {
            self.sources.push(s);
            self.blocks.push(m);
        }
        self.offsets.push(self.sources.len());
    }

    fn shrink_to_fit(&mut self) {
        self.offsets.shrink_to_fit();
        self.sources.shrink_to_fit();
        self.blocks.shrink_to_fit();
    }

    /// Row `t` as `(source, block)` pairs, the block widened to `f64`.
    fn row(&self, t: usize) -> impl Iterator<Item = (u32, Sym3)> + '_ {
        let r = self.offsets[t]..self.offsets[t + 1];
        self.sources[r.clone()]
            .iter()
            .zip(&self.blocks[r])
            .map(|(s, m)| (*s, m.map(Into::into)))
    }
}

/// The correction blocks of one layer in compressed rows, only nonzero blocks stored. Each row is held
/// in one of two precisions: `f64` (`wide`), or `f32` (`narrow`) when the rows were assembled with a
/// budget and the row's sum [`row_sum`] is within it (module docs, "Storage"); the other set holds an
/// empty row for that target.
#[derive(Debug, Default)]
struct Rows {
    wide: Csr<f64>,
    narrow: Csr<f32>,
}

impl Rows {
    fn bytes(&self) -> usize {
        self.wide.bytes() + self.narrow.bytes()
    }

    /// Stored blocks.
    fn len(&self) -> usize {
        self.wide.sources.len() + self.narrow.sources.len()
    }

    /// Blocks stored as `f32`.
    fn len_narrow(&self) -> usize {
        self.narrow.sources.len()
    }

    /// Targets with a row.
    fn n_rows(&self) -> usize {
        self.wide.offsets.len() - 1
    }

    /// Appends one target's row from `(source, block)` pairs, skipping blocks that are exactly zero; as
    /// `f32` when `budget` is given and the row sum is within it.
    fn push_row(&mut self, row: impl Iterator<Item = (u32, Sym3)>, budget: Option<f64>) {
        let row: Vec<(u32, Sym3)> = row.filter(|(_, m)| m.iter().any(|c| *c != 0.0)).collect();
        if budget.is_some_and(|b| row_sum(&row) <= b) {
            self.narrow
                .push_row(row.iter().map(|(s, m)| (*s, m.map(|c| c as f32))));
            self.wide.push_row(std::iter::empty());
        } else {
            self.wide.push_row(row.into_iter());
            self.narrow.push_row(std::iter::empty());
        }
    }

    fn shrink_to_fit(&mut self) {
        self.wide.shrink_to_fit();
        self.narrow.shrink_to_fit();
    }

    /// Row `t` as `(source, block)` pairs in `f64`.
    #[cfg(test)]
    fn row(&self, t: usize) -> impl Iterator<Item = (u32, Sym3)> + '_ {
        self.wide.row(t).chain(self.narrow.row(t))
    }

    /// `out[t] += sum_s w_{q(s)} M_ts x_s` over row `t` of every target (`x` in the global numbering).
    fn add(&self, object_of: &[usize], x: &[[f64; 3]], weights: &[f64], out: &mut [[f64; 3]]) {
        if self.n_rows() == 0 {
            return;
        }
        out.par_iter_mut().enumerate().for_each(|(t, o)| {
            for (s, m) in self.wide.row(t).chain(self.narrow.row(t)) {
                let s = s as usize;
                let w = weights[object_of[s]];
                if w == 0.0 {
                    continue;
                }
                let y = sym_apply(&m, x[s]);
                for j in 0..3 {
                    o[j] += w * y[j];
                }
            }
        });
    }
}

/// The near-field corrections (and the Ewald real space folded into them) of all targets, one set of
/// compressed rows per layer (module docs, "Storage"). A layer's rows hold the pairs with a nonzero
/// block: the single layer's reach is its own cutoff (or the near zone alone when its real space is not
/// folded), shorter than the double layer's.
#[derive(Debug, Default)]
struct Corrections {
    single: Rows,
    /// Empty when no object's double layer is needed.
    double: Rows,
}

impl Corrections {
    fn bytes(&self) -> usize {
        self.single.bytes() + self.double.bytes()
    }

    /// Stored blocks of both layers.
    fn n_blocks(&self) -> usize {
        self.single.len() + self.double.len()
    }
}

/// Parameters chosen by [`hemobim_fmm::ewald::params::select`] for `(box, kernel, options)`, kept for the
/// life of the process: the search over `xi`, grids and windows costs about as much as the plan's tables,
/// and a time-stepping run plans the same box, kernel, tolerance and point counts at every step.
type ParamCache = Vec<(
    PeriodicBox,
    KernelKind,
    EwaldOptions,
    hemobim_fmm::EwaldParams,
)>;

static PARAM_CACHE: Mutex<ParamCache> = Mutex::new(Vec::new());

/// Entries kept in [`PARAM_CACHE`] (oldest dropped first).
const PARAM_CACHE_LEN: usize = 32;

/// The parameters [`hemobim_fmm::ewald::params::select`] chooses for `(bx, kind, opts)`, from
/// [`PARAM_CACHE`] when an identical request was made before.
fn cached_params(
    bx: &PeriodicBox,
    kind: KernelKind,
    opts: &EwaldOptions,
) -> hemobim_fmm::Result<hemobim_fmm::EwaldParams> {
    let hit = PARAM_CACHE.lock().ok().and_then(|c| {
        c.iter()
            .find(|(b, k, o, _)| b == bx && *k == kind && o == opts)
            .map(|e| e.3.clone())
    });
    if let Some(p) = hit {
        return Ok(p);
    }
    let p = hemobim_fmm::ewald::params::select(bx, kind, opts)?;
    if let Ok(mut c) = PARAM_CACHE.lock() {
        if c.len() >= PARAM_CACHE_LEN {
            c.remove(0);
        }
        c.push((*bx, kind, opts.clone(), p.clone()));
    }
    Ok(p)
}

/// An [`EwaldPlan`] for `(bx, kind, opts)`, with the parameters of [`cached_params`] given as overrides (so
/// that the parameter search is skipped on a repeated request; the plan is the same).
fn cached_plan(
    bx: &PeriodicBox,
    kind: KernelKind,
    opts: EwaldOptions,
) -> hemobim_fmm::Result<EwaldPlan> {
    let p = cached_params(bx, kind, &opts)?;
    let mut o = opts;
    o.xi = Some(p.xi);
    o.r_c = Some(p.r_c);
    o.grid = Some(p.grid);
    o.support = Some(p.support);
    o.beta = Some(p.beta);
    o.window = p.window;
    EwaldPlan::new(bx, kind, o)
}

/// The options of the Fast backend's plan for `kind`: `xi` is [`XI_FACTOR`] times the one hemobim-fmm
/// chooses for a *reference* problem, a cube holding [`REFERENCE_SOURCES`] sources at the scene's source
/// density (and its ratio of targets to sources), at the requested tolerance (module docs, "Splitting
/// parameter"). The real-space cutoff (so the rows per target) then depends on the tolerance and the
/// density only, not on the number of cells; hemobim-fmm's own choice for the whole scene moves with the
/// grid sizes it can pick and with the `log M` of its FFT cost (stresslet `r_c` 0.73, 0.81, 0.76, 0.83
/// at 10, 50, 100, 200 RBCs). The factor lowers `xi` because hemobim-fmm's cost model prices real-space
/// pairs that the correction rows no longer pay at apply time (module docs, "Real space"). When the
/// scene's box is too small for that `xi` (the cutoff would exceed twice its longest side), the scene's
/// own choice times [`XI_FACTOR`] is taken. The distributed operator of `crate::parallel` plans with the
/// same options.
pub(crate) fn split_options(
    bx: &PeriodicBox,
    kind: KernelKind,
    opts: &EwaldOptions,
) -> hemobim_fmm::Result<EwaldOptions> {
    let n = opts.n_sources_hint.max(1) as f64;
    let nref = REFERENCE_SOURCES as f64;
    let reference = PeriodicBox::cube((nref * bx.volume() / n).cbrt()).and_then(|rb| {
        let mut ro = opts.clone();
        ro.n_sources_hint = REFERENCE_SOURCES;
        ro.n_targets_hint = opts
            .n_targets_hint
            .map(|t| ((t as f64 * nref / n).round() as usize).max(1));
        cached_params(&rb, kind, &ro)
    });
    let mut o = opts.clone();
    if let Ok(p) = reference {
        o.xi = Some(XI_FACTOR * p.xi);
        if cached_params(bx, kind, &o).is_ok() {
            return Ok(o);
        }
    }
    let p = cached_params(bx, kind, opts)?;
    o.xi = Some(XI_FACTOR * p.xi);
    Ok(o)
}

/// The options of the single layer's plan: [`split_options`] when its real space is folded into the rows
/// (`fold`), else hemobim-fmm's own choice (its real space summed by the plan at each apply), with `xi`
/// given explicitly so that the distributed operator plans the same sum.
pub(crate) fn single_options(
    bx: &PeriodicBox,
    opts: &EwaldOptions,
    fold: bool,
) -> hemobim_fmm::Result<EwaldOptions> {
    if fold {
        return split_options(bx, KernelKind::Stokeslet, opts);
    }
    let mut o = opts.clone();
    o.xi = Some(cached_params(bx, KernelKind::Stokeslet, opts)?.xi);
    Ok(o)
}

/// The parameters of the Fast backend's plan for `kind` in `bx` with options `opts` (the tolerance and the
/// source and target counts): hemobim-fmm's choice with `xi` fixed as [`split_options`] fixes it (module
/// docs, "Splitting parameter"). For reports and studies (`examples/fast_split_params.rs`).
pub fn split_parameters(
    bx: &PeriodicBox,
    kind: KernelKind,
    opts: &EwaldOptions,
) -> hemobim_fmm::Result<hemobim_fmm::EwaldParams> {
    cached_params(bx, kind, &split_options(bx, kind, opts)?)
}

/// Sources of the reference problem whose `xi` the Fast backend's plans take ([`split_options`]): about
/// eleven 642-vertex cells of 7-point sources, the scene on which [`XI_FACTOR`] was measured.
const REFERENCE_SOURCES: usize = 100_000;

/// Factor on hemobim-fmm's `xi` for the Fast backend's plans ([`split_options`]). Measured on 10 RBCs at
/// 1e-6 (module docs, "Real space"): 1.0, 0.8, 0.65 give 3.29, 2.62, 1.93 CPU s per solve and 18.5, 25.0,
/// 38.5 s of correction rows (machine at load 25); 0.8 trades a third more setup for a fifth off the solve.
const XI_FACTOR: f64 = 0.8;

/// Looser tolerances of the relaxed Ewald plans, as multiples of the requested one (module docs,
/// "Inexact products"); levels above [`super::system::MAX_RELAXED_ACCURACY`] are not planned.
const RELAXED_FACTORS: [f64; 2] = [100.0, 1000.0];

/// An Ewald plan with the quadrature sources and the vertex targets prepared once (cell lists and window
/// weights, hemobim-fmm's [`PreparedPoints`]): an apply only loads the strengths and sums.
struct Planned {
    plan: EwaldPlan,
    prep: PreparedPoints,
}

impl Planned {
    /// The plan with the points prepared for `part`, the part its applies sum: [`EwaldPart::Fourier`]
    /// when the real space is in the correction rows (no cell lists kept, about a third of the prepared
    /// bytes), [`EwaldPart::Total`] for an unfolded single layer.
    fn new(
        mut plan: EwaldPlan,
        part: EwaldPart,
        sources: &[[f64; 3]],
        targets: &[[f64; 3]],
    ) -> hemobim_fmm::Result<Self> {
        let prep = plan.prepare_part(part, sources, Some(targets))?;
        Ok(Self { plan, prep })
    }

    fn bytes(&self) -> usize {
        self.plan.memory_bytes() + self.prep.memory_bytes()
    }
}

/// Ewald plans at one looser tolerance, for relaxed products.
struct RelaxedPlans {
    tolerance: f64,
    /// Planned on first use (only scenes with walls apply the single layer inside GMRES).
    sl: OnceLock<Option<Mutex<Planned>>>,
    /// The double layer's plan, made on first use and dropped before an unfolded single-layer product
    /// plans its transient Ewald sum (module docs, "Memory"); always `None` when no double layer is
    /// needed.
    dl: Mutex<Option<Planned>>,
}

/// Wall-clock seconds of the phases of [`Fast::new`].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FastSetup {
    /// Quadrature sources and the Ewald plans kept for the operator's life: the double layer's at full
    /// accuracy and the folded single layer's (the others are made inside the products, module docs,
    /// "Memory").
    pub plans_s: f64,
    /// Near-field correction rows (accurate minus 7-point free-space integrals), in parallel over targets.
    pub corrections_s: f64,
    /// Singularity-subtraction blocks of the double layer: three full double-layer applies.
    pub double_layer_diagonal_s: f64,
}

/// Cumulative wall-clock seconds of the phases of the Fast applies since [`Fast::reset_profile`].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FastProfile {
    /// Single-layer applies.
    pub single_applies: usize,
    /// Double-layer applies.
    pub double_applies: usize,
    /// Applies that used a relaxed (looser) Ewald plan.
    pub relaxed_applies: usize,
    /// Interpolation of the density to the quadrature-point sources.
    pub interpolation_s: f64,
    /// The Ewald sums, by phase (summed over applies).
    pub ewald: PhaseTimings,
    /// Near-field corrections and the double layer's diagonal (singularity subtraction).
    pub corrections_s: f64,
    /// Ewald plans made inside applies (the unfolded single layer's, the relaxed double layer's on first
    /// use; module docs, "Memory"), included in `total_s`.
    pub planning_s: f64,
    /// Whole applies.
    pub total_s: f64,
}

impl FastProfile {
    fn add_ewald(&mut self, t: &PhaseTimings) {
        let e = &mut self.ewald;
        e.real_space += t.real_space;
        e.weights += t.weights;
        e.spreading += t.spreading;
        e.fft += t.fft;
        e.kspace += t.kspace;
        e.gathering += t.gathering;
        e.total += t.total;
    }
}

/// Scratch buffers reused by every apply.
#[derive(Debug, Default)]
struct Scratch {
    strength: Vec<[f64; 3]>,
    normals: Vec<[f64; 3]>,
}

/// Matrix-free single and double layer in a periodic box: spectral Ewald far field plus sparse near-field
/// corrections.
pub struct Fast {
    n: usize,
    object_of: Vec<usize>,
    targets: Vec<[f64; 3]>,
    q_pos: Vec<[f64; 3]>,
    q: Vec<QPoint>,
    /// The single layer's plan when its real space is folded into the rows (it is then applied inside
    /// GMRES); `None` when unfolded, and each single-layer product plans, applies and drops its own sum
    /// with `sl_options` (module docs, "Memory").
    sl_plan: Option<Mutex<Planned>>,
    /// Options of the single layer's Ewald plan (made at each product when `sl_plan` is `None`).
    sl_options: EwaldOptions,
    /// `(xi, r_c, grid)` of the single layer's plan.
    sl_params: (f64, f64, [usize; 3]),
    dl_plan: Option<Mutex<Planned>>,
    /// Whether a double layer is needed (the relaxed double-layer plans are made on first use).
    any_dl: bool,
    corr: Corrections,
    zone: Vec<f64>,
    dl_diag: Vec<Mat3>,
    scratch: Mutex<Scratch>,
    relaxed: Vec<RelaxedPlans>,
    real: RealSpace,
    bx: PeriodicBox,
    opts: EwaldOptions,
    profile: Mutex<FastProfile>,
    setup: FastSetup,
}

/// The correction radius `D_q` of each object for a tolerance (module docs).
pub fn correction_radii(geometry: &Geometry, tolerance: f64) -> Vec<f64> {
    geometry
        .faces
        .iter()
        .zip(&geometry.areas)
        .map(|(faces, &area)| {
            let h = faces
                .iter()
                .map(|f| {
                    dist(f.corners[0], f.corners[1])
                        + dist(f.corners[1], f.corners[2])
                        + dist(f.corners[2], f.corners[0])
                })
                .sum::<f64>()
                / (3.0 * faces.len().max(1) as f64);
            let a = (area / (4.0 * PI)).sqrt();
            let ratio = (4.0 * FAR_ERROR_CONSTANT * (h / a) / tolerance).powf(0.2);
            h * ratio.max(MIN_ZONE_EDGES)
        })
        .collect()
}

impl Fast {
    /// Plan the fast sums for `geometry` in box `bx` to `tolerance` and assemble the near-field corrections.
    /// `double_layer[q]` says whether object `q`'s double layer is needed. The relaxed plans for inexact
    /// GMRES are made too ([`Fast::with_relaxation`]).
    pub fn new(
        geometry: &Geometry,
        bx: PeriodicBox,
        near: &NearField,
        tolerance: f64,
        double_layer: &[bool],
    ) -> Result<Self> {
        Self::with_relaxation(geometry, bx, near, tolerance, double_layer, true)
    }

    /// [`Fast::new`], with the relaxed Ewald plans of inexact GMRES (module docs) only when `relaxation`:
    /// without them every product is at full accuracy (the plans are made on first use and held one at a
    /// time, module docs, "Memory").
    pub fn with_relaxation(
        geometry: &Geometry,
        bx: PeriodicBox,
        near: &NearField,
        tolerance: f64,
        double_layer: &[bool],
        relaxation: bool,
    ) -> Result<Self> {
        Self::with_options(
            geometry,
            bx,
            near,
            tolerance,
            double_layer,
            relaxation,
            true,
        )
    }

    /// [`Fast::with_relaxation`], with the single layer's Ewald real space folded into its correction rows
    /// only when `fold_single` (module docs, "Storage"). Unfolded, the single layer's rows hold the near
    /// zone alone (about a fifth of the pairs) and its plan, hemobim-fmm's own choice, made at each product
    /// and dropped after it (module docs, "Memory"), sums the real space there: for scenes that apply
    /// the single layer once per solve (the right-hand side; no walls), where the rows would cost memory
    /// for one product. [`super::FastSolver`] folds it when the
    /// scene has walls, whose first-kind rows apply it at every GMRES iteration.
    pub fn with_options(
        geometry: &Geometry,
        bx: PeriodicBox,
        near: &NearField,
        tolerance: f64,
        double_layer: &[bool],
        relaxation: bool,
        fold_single: bool,
    ) -> Result<Self> {
        let t_plans = Instant::now();
        let (q_pos, q) = regular_points(geometry, 0..geometry.n_objects());
        let fmm_err =
            |e: hemobim_fmm::FmmError| BimError::invalid("fast layer", "EwaldPlan", e.to_string());
        let mut opts = EwaldOptions::new(tolerance, q_pos.len());
        opts.n_targets_hint = Some(geometry.n_vertices());
        let plan = |kind: KernelKind, part: EwaldPart, o: EwaldOptions| -> Result<Planned> {
            let t = Instant::now();
            let p = cached_plan(&bx, kind, o).map_err(fmm_err)?;
            let p = Planned::new(p, part, &q_pos, &geometry.positions).map_err(fmm_err)?;
            let q = p.plan.params();
            tracing::debug!(kernel = ?kind, tolerance = p.plan.options().tolerance, xi = q.xi,
                r_c = q.r_c, grid = ?q.grid, support = q.support,
                plan_mib = p.plan.memory_bytes() as f64 / 1048576.0,
                points_mib = p.prep.memory_bytes() as f64 / 1048576.0,
                seconds = t.elapsed().as_secs_f64(), "bim fast: Ewald plan, points prepared");
            Ok(p)
        };
        let sl_opts = single_options(&bx, &opts, fold_single).map_err(fmm_err)?;
        // Folded, the single layer is applied inside GMRES and its plan is kept; unfolded, each product
        // plans its own sum (module docs, "Memory"), and only the parameters are chosen here, so that a
        // request the fast layer cannot plan is refused at setup.
        let (sl_plan, sl_params) = if fold_single {
            let p = plan(KernelKind::Stokeslet, EwaldPart::Fourier, sl_opts.clone())?;
            let q = (p.plan.xi(), p.plan.r_c(), p.plan.params().grid);
            (Some(p), q)
        } else {
            let p = cached_params(&bx, KernelKind::Stokeslet, &sl_opts).map_err(fmm_err)?;
            (None, (p.xi, p.r_c, p.grid))
        };
        let any_dl = double_layer.iter().any(|d| *d);
        let dl_plan = if any_dl {
            Some(plan(
                KernelKind::Stresslet,
                EwaldPart::Fourier,
                split_options(&bx, KernelKind::Stresslet, &opts).map_err(fmm_err)?,
            )?)
        } else {
            None
        };
        let real = RealSpace {
            sl: fold_single.then_some((sl_params.0, sl_params.1)),
            dl: dl_plan.as_ref().map(|p| (p.plan.xi(), p.plan.r_c())),
        };
        let dl_plan = dl_plan.map(Mutex::new);
        // The relaxed levels; their double-layer plans are made on first use (module docs, "Memory").
        let relaxed: Vec<RelaxedPlans> = RELAXED_FACTORS
            .into_iter()
            .filter(|_| relaxation)
            .map(|factor| factor * tolerance)
            .take_while(|t| *t <= super::system::MAX_RELAXED_ACCURACY)
            .map(|t| RelaxedPlans {
                tolerance: t,
                sl: OnceLock::new(),
                dl: Mutex::new(None),
            })
            .collect();
        let plans_s = t_plans.elapsed().as_secs_f64();
        let t_corr = Instant::now();
        let n = geometry.n_vertices();
        if u32::try_from(n).is_err() {
            return Err(BimError::invalid(
                "vertices",
                n,
                "at most 2^32 - 1 vertices (the correction rows index sources with u32)",
            ));
        }
        let object_of: Vec<usize> = (0..n).map(|v| geometry.object_of(v)).collect();
        let zone = correction_radii(geometry, tolerance);
        let corr = assemble_rows(geometry, &bx, near, &zone, &real, double_layer, 0..n, true);
        let corrections_s = t_corr.elapsed().as_secs_f64();
        tracing::debug!(
            single_blocks = corr.single.len(),
            double_blocks = corr.double.len(),
            double_blocks_f32 = corr.double.len_narrow(),
            mib = corr.bytes() as f64 / 1048576.0,
            seconds = corrections_s,
            "bim fast: correction rows (near field and Ewald real space)"
        );
        let mut fast = Self {
            n,
            object_of,
            targets: geometry.positions.clone(),
            q_pos,
            q,
            sl_plan: sl_plan.map(Mutex::new),
            sl_options: sl_opts,
            sl_params,
            dl_plan,
            any_dl,
            corr,
            zone,
            dl_diag: vec![[[0.0; 3]; 3]; n],
            scratch: Mutex::new(Scratch::default()),
            relaxed,
            real,
            bx,
            opts,
            profile: Mutex::new(FastProfile::default()),
            setup: FastSetup {
                plans_s,
                corrections_s,
                double_layer_diagonal_s: 0.0,
            },
        };
        if any_dl {
            let t = Instant::now();
            fast.build_dl_diag(geometry, &bx, double_layer)?;
            fast.setup.double_layer_diagonal_s = t.elapsed().as_secs_f64();
        }
        fast.reset_profile();
        Ok(fast)
    }

    /// The singularity-subtraction blocks `c I - I(x0)` on objects whose double layer is needed.
    fn build_dl_diag(
        &mut self,
        geometry: &Geometry,
        bx: &PeriodicBox,
        double_layer: &[bool],
    ) -> Result<()> {
        let weights: Vec<f64> = geometry
            .closed
            .iter()
            .map(|c| if *c { 1.0 } else { 0.0 })
            .collect();
        let mut cols = [
            vec![[0.0; 3]; self.n],
            vec![[0.0; 3]; self.n],
            vec![[0.0; 3]; self.n],
        ];
        for (i, col) in cols.iter_mut().enumerate() {
            let mut e = vec![[0.0; 3]; self.n];
            e.iter_mut().for_each(|v| v[i] = 1.0);
            // The raw double layer (no subtraction yet: dl_diag is zero at this point).
            self.double_layer(&e, &weights, col);
        }
        let v = bx.volume();
        let total_other: Vec<f64> = (0..geometry.n_objects())
            .map(|k| {
                if geometry.closed[k] {
                    8.0 * PI * geometry.volumes[k] / v
                } else {
                    0.0
                }
            })
            .collect();
        let sum_all: f64 = total_other.iter().sum();
        for t in 0..self.n {
            let k = self.object_of[t];
            if !(double_layer[k] && geometry.closed[k]) {
                continue;
            }
            let others = sum_all - total_other[k];
            let c = -8.0 * PI * (0.5 - geometry.volumes[k] / v);
            let mut d = [[0.0; 3]; 3];
            for (i, col) in cols.iter().enumerate() {
                for j in 0..3 {
                    // I_ji(x0) = (K e_i)_j minus the other surfaces' exact share.
                    let own = col[t][j] - if i == j { others } else { 0.0 };
                    d[j][i] = -own + if i == j { c } else { 0.0 };
                }
            }
            self.dl_diag[t] = d;
        }
        Ok(())
    }

    /// Wall-clock seconds of the phases of [`Fast::new`].
    pub fn setup_timings(&self) -> FastSetup {
        self.setup
    }

    /// The phases of the applies since the last [`Fast::reset_profile`], summed.
    pub fn profile(&self) -> FastProfile {
        *self.profile.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Zero the apply profile.
    pub fn reset_profile(&self) {
        *self.profile.lock().unwrap_or_else(|e| e.into_inner()) = FastProfile::default();
    }

    /// The tolerances of the relaxed Ewald plans (ascending), used for products asked for a looser accuracy.
    pub fn relaxed_tolerances(&self) -> Vec<f64> {
        self.relaxed.iter().map(|r| r.tolerance).collect()
    }

    /// The loosest relaxed level whose tolerance is at most `accuracy`, if any.
    fn relaxed_level(&self, accuracy: f64) -> Option<&RelaxedPlans> {
        self.relaxed.iter().rev().find(|r| r.tolerance <= accuracy)
    }

    /// Number of quadrature-point sources.
    pub fn n_sources(&self) -> usize {
        self.q.len()
    }

    /// Stored correction blocks (target, source vertex) of both layers: each layer keeps the pairs where its
    /// block is nonzero (module docs, "Storage"), 52 bytes each (28 for an `f32` double-layer row).
    pub fn n_corrections(&self) -> usize {
        self.corr.n_blocks()
    }

    /// The correction radius of each object (module docs), length units of the meshes.
    pub fn correction_radii(&self) -> &[f64] {
        &self.zone
    }

    /// Bytes held by the correction rows, the sources and the Ewald plans' grids at this moment: the
    /// relaxed double-layer plans count only while they exist, an unfolded single layer's plan (made
    /// and dropped within each product) never (module docs, "Memory").
    pub fn memory_bytes(&self) -> usize {
        let bytes = |p: &Mutex<Planned>| p.lock().map(|p| p.bytes()).unwrap_or(0);
        let relaxed: usize = self
            .relaxed
            .iter()
            .map(|r| {
                r.dl.lock()
                    .map(|p| p.as_ref().map_or(0, Planned::bytes))
                    .unwrap_or(0)
                    + r.sl.get().and_then(|p| p.as_ref()).map_or(0, bytes)
            })
            .sum();
        let plans = self.sl_plan.as_ref().map_or(0, bytes)
            + self.dl_plan.as_ref().map_or(0, bytes)
            + relaxed;
        self.corr.bytes()
            + self.q.capacity() * std::mem::size_of::<QPoint>()
            + self.q_pos.capacity() * 24
            + self.dl_diag.capacity() * 72
            + plans
    }

    /// The fast layer's parameters: `(xi, r_c, grid)` of the Stokeslet plan.
    pub fn ewald_parameters(&self) -> (f64, f64, [usize; 3]) {
        self.sl_params
    }

    /// Drops the relaxed double-layer plans (remade on their next use).
    fn release_relaxed(&self) {
        for r in &self.relaxed {
            *r.dl.lock().unwrap_or_else(|e| e.into_inner()) = None;
        }
    }

    /// An Ewald plan for `kind` with options `o`, its points prepared for `part`, made during an apply
    /// (the unfolded single layer, the relaxed double layer): `None`, logged, when the fast layer refuses
    /// it (it accepted the same parameters at setup, so this is not expected).
    fn plan_now(&self, kind: KernelKind, part: EwaldPart, o: EwaldOptions) -> Option<Planned> {
        let t = Instant::now();
        let p = cached_plan(&self.bx, kind, o)
            .and_then(|p| Planned::new(p, part, &self.q_pos, &self.targets));
        match p {
            Ok(p) => {
                let seconds = t.elapsed().as_secs_f64();
                tracing::debug!(kernel = ?kind, tolerance = p.plan.options().tolerance,
                    grid = ?p.plan.params().grid, support = p.plan.params().support,
                    mib = p.bytes() as f64 / 1048576.0, seconds,
                    "bim fast: Ewald plan made on demand");
                let mut prof = self.profile.lock().unwrap_or_else(|e| e.into_inner());
                prof.planning_s += seconds;
                prof.total_s += seconds;
                Some(p)
            }
            Err(e) => {
                tracing::error!("fast layer: on-demand Ewald plan for {kind:?}: {e}");
                None
            }
        }
    }

    fn interpolate(&self, x: &[[f64; 3]], weights: &[f64], s: &mut Scratch, with_normals: bool) {
        s.strength.resize(self.q.len(), [0.0; 3]);
        if with_normals {
            s.normals.resize(self.q.len(), [0.0; 3]);
        }
        s.strength.par_iter_mut().zip(&self.q).for_each(|(st, qp)| {
            let w = weights[qp.object] * qp.weight;
            let [a, b, c] = qp.vertices;
            for d in 0..3 {
                st[d] = w * (qp.phi[0] * x[a][d] + qp.phi[1] * x[b][d] + qp.phi[2] * x[c][d]);
            }
        });
        if with_normals {
            for (nm, qp) in s.normals.iter_mut().zip(&self.q) {
                *nm = qp.normal;
            }
        }
    }

    /// `out_t += sum_s w_{q(s)} M_ts x_s` over the correction row of each target, single or double layer.
    fn add_corrections(&self, double: bool, x: &[[f64; 3]], weights: &[f64], out: &mut [[f64; 3]]) {
        let rows = if double {
            &self.corr.double
        } else {
            &self.corr.single
        };
        rows.add(&self.object_of, x, weights, out);
    }
}

impl Fast {
    /// The single layer's Ewald part `part` with the plan and points `planned` (full or relaxed, or one
    /// half of an unfolded product, [`Fast::single_layer_unfolded`]), plus the correction rows unless
    /// `part` is the real space alone (the first half of an unfolded product; its k-space half adds them).
    fn single_layer_with(
        &self,
        planned: &mut Planned,
        part: EwaldPart,
        relaxed: bool,
        f: &[[f64; 3]],
        weights: &[f64],
        out: &mut [[f64; 3]],
    ) {
        let t0 = Instant::now();
        let mut scratch = self.scratch.lock().unwrap_or_else(|e| e.into_inner());
        let s = &mut *scratch;
        self.interpolate(f, weights, s, false);
        let t_interp = t0.elapsed().as_secs_f64();
        let Planned { plan, prep } = planned;
        // Inputs are finite and sized by construction; an error here is a bug in this module.
        if let Err(e) = plan.apply_prepared_part(part, prep, &s.strength, None, out) {
            tracing::error!("fast single layer: {e}");
            out.fill([f64::NAN; 3]);
            return;
        }
        let ewald = plan.timings();
        drop(scratch);
        let t1 = Instant::now();
        let whole = part != EwaldPart::Real;
        if whole {
            self.add_corrections(false, f, weights, out);
        }
        let t_corr = t1.elapsed().as_secs_f64();
        let mut p = self.profile.lock().unwrap_or_else(|e| e.into_inner());
        p.single_applies += usize::from(whole);
        p.relaxed_applies += usize::from(relaxed);
        p.interpolation_s += t_interp;
        p.add_ewald(&ewald);
        p.corrections_s += t_corr;
        p.total_s += t0.elapsed().as_secs_f64();
    }

    /// The unfolded single layer (module docs, "Memory"): an Ewald sum planned for this product, the
    /// relaxed double-layer plans dropped first; its real space and then its k space, each with its own
    /// prepared points dropped after use, so that the real-space cell lists and the plan's grids (written
    /// by the k-space part only, so not resident before it) are never held together.
    fn single_layer_unfolded(&self, f: &[[f64; 3]], weights: &[f64], out: &mut [[f64; 3]]) {
        self.release_relaxed();
        let t = Instant::now();
        let mut plan = match cached_plan(&self.bx, KernelKind::Stokeslet, self.sl_options.clone()) {
            Ok(p) => p,
            Err(e) => {
                tracing::error!("fast single layer: Ewald plan: {e}");
                out.fill([f64::NAN; 3]);
                return;
            }
        };
        let mut seconds = t.elapsed().as_secs_f64();
        let mut kspace = vec![[0.0; 3]; self.n];
        for part in [EwaldPart::Real, EwaldPart::Fourier] {
            let t = Instant::now();
            let prep = match plan.prepare_part(part, &self.q_pos, Some(&self.targets)) {
                Ok(p) => p,
                Err(e) => {
                    tracing::error!("fast single layer: prepared points: {e}");
                    out.fill([f64::NAN; 3]);
                    return;
                }
            };
            seconds += t.elapsed().as_secs_f64();
            let mut planned = Planned { plan, prep };
            let dst = if part == EwaldPart::Real {
                &mut *out
            } else {
                &mut kspace
            };
            self.single_layer_with(&mut planned, part, false, f, weights, dst);
            plan = planned.plan;
        }
        out.par_iter_mut()
            .zip(&kspace)
            .for_each(|(o, k)| *o = add(*o, *k));
        tracing::debug!(
            grid = ?plan.params().grid,
            support = plan.params().support,
            plan_mib = plan.memory_bytes() as f64 / 1048576.0,
            seconds,
            "bim fast: unfolded single layer, Ewald plan and points made for the product"
        );
        let mut prof = self.profile.lock().unwrap_or_else(|e| e.into_inner());
        prof.planning_s += seconds;
        prof.total_s += seconds;
    }

    /// The double layer with Ewald plan `plan` (full or relaxed).
    fn double_layer_with(
        &self,
        planned: &mut Planned,
        relaxed: bool,
        u: &[[f64; 3]],
        weights: &[f64],
        out: &mut [[f64; 3]],
    ) {
        let t0 = Instant::now();
        let mut scratch = self.scratch.lock().unwrap_or_else(|e| e.into_inner());
        let s = &mut *scratch;
        self.interpolate(u, weights, s, true);
        let t_interp = t0.elapsed().as_secs_f64();
        let Planned { plan, prep } = planned;
        if let Err(e) =
            plan.apply_prepared_part(EwaldPart::Fourier, prep, &s.strength, Some(&s.normals), out)
        {
            tracing::error!("fast double layer: {e}");
            out.fill([f64::NAN; 3]);
            return;
        }
        let ewald = plan.timings();
        drop(scratch);
        let t1 = Instant::now();
        // K u = - (stresslet sum with r = x_t - x_s).
        out.par_iter_mut().for_each(|o| *o = o.map(|c| -c));
        self.add_corrections(true, u, weights, out);
        out.par_iter_mut().enumerate().for_each(|(t, o)| {
            let w = weights[self.object_of[t]];
            if w == 0.0 {
                return;
            }
            let m = &self.dl_diag[t];
            for j in 0..3 {
                o[j] += w * (m[j][0] * u[t][0] + m[j][1] * u[t][1] + m[j][2] * u[t][2]);
            }
        });
        let t_corr = t1.elapsed().as_secs_f64();
        let mut p = self.profile.lock().unwrap_or_else(|e| e.into_inner());
        p.double_applies += 1;
        p.relaxed_applies += usize::from(relaxed);
        p.interpolation_s += t_interp;
        p.add_ewald(&ewald);
        p.corrections_s += t_corr;
        p.total_s += t0.elapsed().as_secs_f64();
    }
}

impl LayerOperator for Fast {
    fn n_vertices(&self) -> usize {
        self.n
    }

    /// Folded, with the kept plan; unfolded, with an Ewald sum planned for this product and dropped after
    /// it, the relaxed double-layer plans dropped first (module docs, "Memory").
    fn single_layer(&self, f: &[[f64; 3]], weights: &[f64], out: &mut [[f64; 3]]) {
        match &self.sl_plan {
            Some(p) => {
                let mut p = p.lock().unwrap_or_else(|e| e.into_inner());
                self.single_layer_with(&mut p, EwaldPart::Fourier, false, f, weights, out);
            }
            None => self.single_layer_unfolded(f, weights, out),
        }
    }

    fn double_layer(&self, u: &[[f64; 3]], weights: &[f64], out: &mut [[f64; 3]]) {
        let Some(plan) = &self.dl_plan else {
            out.fill([0.0; 3]);
            return;
        };
        let mut p = plan.lock().unwrap_or_else(|e| e.into_inner());
        self.double_layer_with(&mut p, false, u, weights, out);
    }

    /// A looser Ewald plan (module docs, "Inexact products") when `accuracy` allows one; the near-field
    /// corrections and the 7-point far-field rule are those of the full-accuracy product.
    fn single_layer_relaxed(
        &self,
        f: &[[f64; 3]],
        weights: &[f64],
        out: &mut [[f64; 3]],
        accuracy: f64,
    ) {
        // Relaxed plans share the full plan's splitting, whose real space is in the rows; an unfolded
        // single layer is applied at full accuracy.
        let folded = self.real.sl;
        let plan = folded.and_then(|(xi, _)| self.relaxed_level(accuracy).map(|r| (xi, r)));
        let plan = plan.and_then(|(xi, r)| {
            r.sl.get_or_init(|| {
                let mut o = self.opts.clone();
                o.tolerance = r.tolerance;
                o.xi = Some(xi);
                self.plan_now(KernelKind::Stokeslet, EwaldPart::Fourier, o)
                    .map(Mutex::new)
            })
            .as_ref()
        });
        match plan {
            Some(p) => {
                let mut p = p.lock().unwrap_or_else(|e| e.into_inner());
                self.single_layer_with(&mut p, EwaldPart::Fourier, true, f, weights, out);
            }
            None => self.single_layer(f, weights, out),
        }
    }

    /// A looser Ewald plan when `accuracy` allows one, made on its first use (module docs, "Memory").
    fn double_layer_relaxed(
        &self,
        u: &[[f64; 3]],
        weights: &[f64],
        out: &mut [[f64; 3]],
        accuracy: f64,
    ) {
        let level = self.relaxed_level(accuracy).filter(|_| self.any_dl);
        if let Some(r) = level {
            // GMRES asks for looser products as its residual falls, so the tighter levels are done
            // with for this solve: dropped, one relaxed plan at a time (module docs, "Memory").
            for tighter in self.relaxed.iter().filter(|l| l.tolerance < r.tolerance) {
                *tighter.dl.lock().unwrap_or_else(|e| e.into_inner()) = None;
            }
            let mut slot = r.dl.lock().unwrap_or_else(|e| e.into_inner());
            if slot.is_none() {
                let mut o = self.opts.clone();
                o.tolerance = r.tolerance;
                // Same splitting as the full plan: only its k-space part is used (module docs).
                o.xi = self.real.dl.map(|d| d.0);
                *slot = self.plan_now(KernelKind::Stresslet, EwaldPart::Fourier, o);
            }
            if let Some(p) = slot.as_mut() {
                self.double_layer_with(p, true, u, weights, out);
                return;
            }
        }
        self.double_layer(u, weights, out);
    }
}

/// Face centroids binned in the box, for near-field searches.
struct FaceBins {
    nb: [usize; 3],
    size: [f64; 3],
    bins: Vec<Vec<(usize, usize)>>,
    /// The largest centroid-to-corner distance of the faces.
    face_radius: f64,
}

impl FaceBins {
    /// Bins of side at least `reach` (the largest correction radius).
    fn new(geometry: &Geometry, bx: &PeriodicBox, reach: f64) -> Self {
        let nb: [usize; 3] =
            std::array::from_fn(|d| ((bx.lengths[d] / reach).floor() as usize).clamp(1, 256));
        let size: [f64; 3] = std::array::from_fn(|d| bx.lengths[d] / nb[d] as f64);
        let mut bins = vec![Vec::new(); nb[0] * nb[1] * nb[2]];
        for (k, faces) in geometry.faces.iter().enumerate() {
            for (i, f) in faces.iter().enumerate() {
                let c = bx.wrap(f.centroid);
                let b: [usize; 3] =
                    std::array::from_fn(|d| ((c[d] / size[d]) as usize).min(nb[d] - 1));
                bins[(b[0] * nb[1] + b[1]) * nb[2] + b[2]].push((k, i));
            }
        }
        Self {
            nb,
            size,
            bins,
            face_radius: max_face_radius(geometry),
        }
    }

    /// Faces whose centroid lies in the bins around `x` (all faces within one bin size of `x`).
    fn around(&self, bx: &PeriodicBox, x: [f64; 3], mut f: impl FnMut(usize, usize)) {
        let c = bx.wrap(x);
        let b: [isize; 3] =
            std::array::from_fn(|d| ((c[d] / self.size[d]) as isize).min(self.nb[d] as isize - 1));
        let range = |d: usize| -> Vec<usize> {
            let n = self.nb[d] as isize;
            let mut v: Vec<usize> = (-1..=1)
                .map(|o| (b[d] + o).rem_euclid(n) as usize)
                .collect();
            v.sort_unstable();
            v.dedup();
            v
        };
        let (r0, r1, r2) = (range(0), range(1), range(2));
        for &i in &r0 {
            for &j in &r1 {
                for &k in &r2 {
                    for &(o, fi) in &self.bins[(i * self.nb[1] + j) * self.nb[2] + k] {
                        f(o, fi);
                    }
                }
            }
        }
    }
}

/// Correction row of one target: `(source vertex, single-layer block, double-layer block)`.
type CorrectionRow = Vec<(u32, Sym3, Sym3)>;

/// The Ewald real-space parts folded into the correction rows (module docs, "Real space"): the splitting
/// parameter `xi` and cutoff `r_c` of the Stokeslet plan and (when a double layer is needed) of the
/// stresslet plan.
#[derive(Clone, Copy, Debug)]
pub(crate) struct RealSpace {
    sl: Option<(f64, f64)>,
    dl: Option<(f64, f64)>,
}

impl RealSpace {
    /// The real space of a Stokeslet plan with `(xi, r_c)` = `sl` (`None`: the single layer's real space
    /// is not folded, its plan sums it at apply time) and, when a double layer is needed, a stresslet plan
    /// with `dl`.
    pub(crate) fn of(sl: Option<(f64, f64)>, dl: Option<(f64, f64)>) -> Self {
        Self { sl, dl }
    }

    /// The largest cutoff (0 when nothing is folded).
    fn reach(&self) -> f64 {
        let rc = |p: Option<(f64, f64)>| p.map_or(0.0, |p| p.1);
        rc(self.sl).max(rc(self.dl))
    }
}

/// The largest distance from a face centroid to its corners (so to any of its quadrature points).
fn max_face_radius(geometry: &Geometry) -> f64 {
    geometry
        .faces
        .iter()
        .flatten()
        .map(|f| {
            f.corners
                .iter()
                .map(|c| dist(*c, f.centroid))
                .fold(0.0, f64::max)
        })
        .fold(0.0, f64::max)
}

/// The correction rows of `targets` (global vertex numbers; row `i` is target `targets.start + i`):
/// near field within the zones `zone` plus the Ewald real space `real` (module docs). Serial [`Fast`] and
/// the distributed operator of `crate::parallel` both assemble their rows here, so that a target's row is
/// the same, bit for bit, whichever process owns it. With `narrow`, double-layer rows within
/// [`narrow_budget`] of the near field's tolerance are stored as `f32` (module docs, "Storage").
#[allow(clippy::too_many_arguments)]
fn assemble_rows(
    geometry: &Geometry,
    bx: &PeriodicBox,
    near: &NearField,
    zone: &[f64],
    real: &RealSpace,
    double_layer: &[bool],
    targets: std::ops::Range<usize>,
    narrow: bool,
) -> Corrections {
    let rule = TriangleRule::radon7();
    // Double-layer rows within the budget of [`narrow_budget`] are stored as f32 (module docs,
    // "Storage"); the single layer's always as f64.
    let budget = narrow.then(|| narrow_budget(near.tolerance));
    let n = geometry.n_vertices();
    let any_dl = double_layer.iter().any(|d| *d);
    let reach = zone
        .iter()
        .fold(real.reach() + max_face_radius(geometry), |a: f64, b| {
            a.max(*b)
        });
    let bins = FaceBins::new(geometry, bx, reach);
    let kernels = RealKernels::new(real);
    let mut corr = Corrections::default();
    // In chunks of targets, so that the rows are held twice (as rows and compressed) for one chunk only.
    for chunk in targets.clone().step_by(ROW_CHUNK) {
        let rows: Vec<CorrectionRow> = (chunk..(chunk + ROW_CHUNK).min(targets.end))
            .into_par_iter()
            .map_init(
                || vec![u32::MAX; n],
                |slots, t| {
                    corrections(
                        geometry,
                        bx,
                        near,
                        zone,
                        &rule,
                        &bins,
                        double_layer,
                        &kernels,
                        slots,
                        t,
                    )
                },
            )
            .collect();
        for row in rows {
            corr.single.push_row(row.iter().map(|e| (e.0, e.1)), None);
            if any_dl {
                corr.double.push_row(row.iter().map(|e| (e.0, e.2)), budget);
            }
        }
    }
    corr.single.shrink_to_fit();
    corr.double.shrink_to_fit();
    corr
}

/// Near-field correction blocks of target `t`: per source vertex, accurate minus 7-point free-space
/// integrals over the triangles within the correction radius `zone[q]` of their object (nearest image),
/// plus the Ewald real-space part of the 7-point sources within the cutoffs, every periodic image
/// included (module docs, "Real space"). `bins` must reach the zones and the cutoffs plus the largest
/// face radius. `slots` (one per vertex, `u32::MAX` on entry and on return) is the caller's scratch map
/// from source vertex to row entry. The blocks are accumulated as their symmetric parts ([`Sym3`]: every
/// kernel here, `S`, `T n`, `S^R`, `T^R n`, is symmetric in `i, j`).
#[allow(clippy::too_many_arguments)]
fn corrections(
    geometry: &Geometry,
    bx: &PeriodicBox,
    near: &NearField,
    zone: &[f64],
    rule: &TriangleRule,
    bins: &FaceBins,
    double_layer: &[bool],
    real: &RealKernels,
    slots: &mut [u32],
    t: usize,
) -> CorrectionRow {
    let x0 = geometry.positions[t];
    let k = geometry.object_of(t);
    let face_radius = bins.face_radius;
    let reach = real.reach + face_radius;
    let lmin = bx.lengths.iter().cloned().fold(f64::MAX, f64::min);
    // In a box shorter than twice the reach, further images of a face lie within the cutoff too (the
    // real-space lattice sum takes every image within r_c).
    let images: Vec<[f64; 3]> = if reach > 0.5 * lmin {
        let m: [i64; 3] = std::array::from_fn(|d| (reach / bx.lengths[d]).ceil() as i64 + 1);
        let mut v = Vec::new();
        for m0 in -m[0]..=m[0] {
            for m1 in -m[1]..=m[1] {
                for m2 in -m[2]..=m[2] {
                    if (m0, m1, m2) != (0, 0, 0) {
                        let c = [m0 as f64, m1 as f64, m2 as f64];
                        v.push(std::array::from_fn(|d| c[d] * bx.lengths[d]));
                    }
                }
            }
        }
        v
    } else {
        Vec::new()
    };
    let mut row: Vec<(u32, Sym3, Sym3)> = Vec::new();
    let mut acc = |s: usize, ms: &Sym3, md: &Sym3| {
        let slot = match slots[s] {
            u32::MAX => {
                slots[s] = row.len() as u32;
                row.push((s as u32, [0.0; 6], [0.0; 6]));
                row.len() - 1
            }
            i => i as usize,
        };
        let e = &mut row[slot];
        for c in 0..6 {
            e.1[c] += ms[c];
            e.2[c] += md[c];
        }
    };
    bins.around(bx, x0, |q, fi| {
        let face = &geometry.faces[q][fi];
        let d = sub(face.centroid, x0);
        let shift = sub(bx.min_image(d), d);
        let corners = face.corners.map(|c| add(c, shift));
        let centroid = add(face.centroid, shift);
        let vertex = if q == k {
            face.vertices.iter().position(|&v| v == t)
        } else {
            None
        };
        let dc = dist(centroid, x0);
        let is_near = vertex.is_some() || dc < zone[q];
        let in_real = dc < reach;
        if !is_near && !in_real {
            return;
        }
        let want_dl = double_layer[q];
        let mut s_blk = [[0.0; 6]; 3];
        let mut d_blk = [[0.0; 6]; 3];
        let n = face.normal;
        if in_real {
            real_space_blocks(
                real, &corners, face.area, n, x0, rule, want_dl, &mut s_blk, &mut d_blk,
            );
            for p in &images {
                if dist(add(centroid, *p), x0) >= reach {
                    continue;
                }
                let img = corners.map(|c| add(c, *p));
                real_space_blocks(
                    real, &img, face.area, n, x0, rule, want_dl, &mut s_blk, &mut d_blk,
                );
            }
        }
        if is_near {
            near.visit(&corners, face.area, x0, vertex, &mut |x, phi, w| {
                let r = sub(x, x0);
                let r2 = r[0] * r[0] + r[1] * r[1] + r[2] * r[2];
                let ir = 1.0 / r2.sqrt();
                let s = sym_ab(ir, ir * ir * ir, r);
                let tn = (want_dl && vertex.is_none()).then(|| {
                    let rn = r[0] * n[0] + r[1] * n[1] + r[2] * n[2];
                    sym_rr(-6.0 * rn * ir * ir * ir * ir * ir, r)
                });
                for a in 0..3 {
                    let wa = w * phi[a];
                    for c in 0..6 {
                        s_blk[a][c] += wa * s[c];
                    }
                    if let Some(tn) = &tn {
                        for c in 0..6 {
                            d_blk[a][c] += wa * tn[c];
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
                let r2 = r[0] * r[0] + r[1] * r[1] + r[2] * r[2];
                let ir = 1.0 / r2.sqrt();
                let s = sym_ab(ir, ir * ir * ir, r);
                let rn = r[0] * n[0] + r[1] * n[1] + r[2] * n[2];
                let tn = sym_rr(-6.0 * rn * ir * ir * ir * ir * ir, r);
                let w = wq * face.area;
                for a in 0..3 {
                    let wa = w * p[a];
                    for c in 0..6 {
                        s_blk[a][c] -= wa * s[c];
                        if want_dl {
                            d_blk[a][c] -= wa * tn[c];
                        }
                    }
                }
            }
        }
        for a in 0..3 {
            acc(face.vertices[a], &s_blk[a], &d_blk[a]);
        }
    });
    for e in &row {
        slots[e.0 as usize] = u32::MAX;
    }
    // Ascending sources: the apply then reads the density in memory order.
    row.sort_unstable_by_key(|e| e.0);
    row
}

/// `alpha I + beta r r` in [`Sym3`] order.
#[inline(always)]
fn sym_ab(alpha: f64, beta: f64, r: [f64; 3]) -> Sym3 {
    [
        alpha + beta * r[0] * r[0],
        alpha + beta * r[1] * r[1],
        alpha + beta * r[2] * r[2],
        beta * r[0] * r[1],
        beta * r[0] * r[2],
        beta * r[1] * r[2],
    ]
}

/// `beta r r` in [`Sym3`] order.
#[inline(always)]
fn sym_rr(beta: f64, r: [f64; 3]) -> Sym3 {
    sym_ab(0.0, beta, r)
}

/// The real-space kernels of the rows: the cutoffs of [`RealSpace`] and hemobim-fmm's tabulated radial
/// factors of `S^R` and `T^R` at its `xi` ([`RadialTable`], within 1e-14 of the closed forms at every
/// distance; no `erfc` or `exp` per pair).
struct RealKernels {
    sl: Option<(f64, RadialTable)>,
    dl: Option<(f64, RadialTable)>,
    /// The largest cutoff.
    reach: f64,
}

impl RealKernels {
    fn new(rs: &RealSpace) -> Self {
        Self {
            sl: rs.sl.map(|(xi, rc)| (rc, RadialTable::stokeslet(xi, rc))),
            dl: rs.dl.map(|(xi, rc)| (rc, RadialTable::stresslet(xi, rc))),
            reach: rs.reach(),
        }
    }
}

/// Adds the Ewald real-space part of the 7-point sources of one triangle (corners `corners` on one image,
/// area `area`, normal `n`) at target `x0` to the per-corner blocks: `S^R(x - x0)` within the Stokeslet
/// cutoff and, with `want_dl`, `T^R_ijk(x - x0) n_k` within the stresslet cutoff (the double layer's
/// `r = x - x0`, i.e. minus the fast layer's stresslet sum, module docs), weighted `w_q A phi_a`. This is
/// term for term the real-space sum of the Ewald split for these sources (same pairs; the kernel from the
/// tabulated factors, `S^R = (a/r) I + (b/r^3) r r`, `T^R n = (c/r^5) (r.n) r r + d ((r.n) I + r n + n r)`).
#[allow(clippy::too_many_arguments)]
fn real_space_blocks(
    rk: &RealKernels,
    corners: &[[f64; 3]; 3],
    area: f64,
    n: [f64; 3],
    x0: [f64; 3],
    rule: &TriangleRule,
    want_dl: bool,
    s_blk: &mut [Sym3; 3],
    d_blk: &mut [Sym3; 3],
) {
    let sl = rk.sl.as_ref();
    let dl = rk.dl.as_ref().filter(|_| want_dl);
    for (p, &wq) in rule.points.iter().zip(&rule.weights) {
        let r = sub(point(corners, *p), x0);
        let r2 = r[0] * r[0] + r[1] * r[1] + r[2] * r[2];
        if r2 == 0.0 {
            continue;
        }
        let d = r2.sqrt();
        let ir = 1.0 / d;
        let w = wq * area;
        if let Some((_, tab_s)) = sl.filter(|(rc, _)| d < *rc) {
            let (a, b) = tab_s.eval(d);
            let s = sym_ab(a * ir, b * ir * ir * ir, r);
            for (blk, &pa) in s_blk.iter_mut().zip(p) {
                let wa = w * pa;
                for c in 0..6 {
                    blk[c] += wa * s[c];
                }
            }
        }
        if let Some((_, tab_d)) = dl.filter(|(rc, _)| d < *rc) {
            let (c5, dd) = tab_d.eval(d);
            let rn = r[0] * n[0] + r[1] * n[1] + r[2] * n[2];
            let ir2 = ir * ir;
            let cr = c5 * ir2 * ir2 * ir * rn;
            let tn = [
                cr * r[0] * r[0] + dd * (rn + 2.0 * r[0] * n[0]),
                cr * r[1] * r[1] + dd * (rn + 2.0 * r[1] * n[1]),
                cr * r[2] * r[2] + dd * (rn + 2.0 * r[2] * n[2]),
                cr * r[0] * r[1] + dd * (r[0] * n[1] + n[0] * r[1]),
                cr * r[0] * r[2] + dd * (r[0] * n[2] + n[0] * r[2]),
                cr * r[1] * r[2] + dd * (r[1] * n[2] + n[1] * r[2]),
            ];
            for (blk, &pa) in d_blk.iter_mut().zip(p) {
                let wa = w * pa;
                for c in 0..6 {
                    blk[c] += wa * tn[c];
                }
            }
        }
    }
}

/// The single-layer self block of wall `k` for the block preconditioner of the first-kind wall rows
/// ([`super::system::System::preconditioner`]): `B[3a + i][3b + j] = int_{S_k} phi_b(x) S_ij(x - x_a) dS`
/// with the free-space Stokeslet on the nearest periodic image of each triangle (singular, adaptive and
/// regular quadrature of [`NearField`]), row-major `m x m`, `m = 3 n_k`. The periodic remainder is smooth and
/// left to GMRES. `None` when `m > max_unknowns` (the preconditioner then leaves the wall unpreconditioned).
pub fn wall_self_block(
    geometry: &Geometry,
    bx: &PeriodicBox,
    near: &NearField,
    k: usize,
    max_unknowns: usize,
) -> Option<Vec<f64>> {
    let r = geometry.ranges[k].clone();
    let m = 3 * r.len();
    if m > max_unknowns {
        tracing::info!(
            wall = k,
            unknowns = m,
            max_unknowns,
            "bim fast: wall block too large for the dense self-block preconditioner; unpreconditioned"
        );
        return None;
    }
    let mut block = vec![0.0; m * m];
    block
        .par_chunks_mut(3 * m)
        .enumerate()
        .for_each(|(a, rows)| {
            let t = r.start + a;
            let x0 = geometry.positions[t];
            for face in &geometry.faces[k] {
                let d = sub(face.centroid, x0);
                let shift = sub(bx.min_image(d), d);
                let corners = face.corners.map(|c| add(c, shift));
                let vertex = face.vertices.iter().position(|&v| v == t);
                let mut blk = [[[0.0; 3]; 3]; 3];
                near.visit(&corners, face.area, x0, vertex, &mut |x, phi, w| {
                    let s = stokeslet_free(sub(x, x0));
                    for b in 0..3 {
                        for i in 0..3 {
                            for j in 0..3 {
                                blk[b][i][j] += w * phi[b] * s[i][j];
                            }
                        }
                    }
                });
                for b in 0..3 {
                    let col = 3 * (face.vertices[b] - r.start);
                    for i in 0..3 {
                        for j in 0..3 {
                            rows[i * m + col + j] += blk[b][i][j];
                        }
                    }
                }
            }
        });
    Some(block)
}

/// Near-field correction rows of a contiguous range of targets only, for a distributed operator whose rank
/// owns those targets (`crate::parallel`): the same rows as [`Fast::new`] assembles for them.
pub(crate) struct OwnedCorrections {
    corr: Corrections,
}

impl OwnedCorrections {
    /// The rows of `targets` (global vertex numbers) with the zone radii `zone` of [`correction_radii`] and
    /// the Ewald real space `real` ([`RealSpace::of`] of the distributed plans' parameters): the rows
    /// [`Fast::new`] assembles for these targets, bit for bit.
    pub(crate) fn new(
        geometry: &Geometry,
        bx: &PeriodicBox,
        near: &NearField,
        zone: &[f64],
        real: &RealSpace,
        double_layer: &[bool],
        targets: std::ops::Range<usize>,
    ) -> Self {
        Self {
            corr: assemble_rows(geometry, bx, near, zone, real, double_layer, targets, true),
        }
    }

    /// Stored (target, source vertex) blocks of both layers.
    pub(crate) fn n_pairs(&self) -> usize {
        self.corr.n_blocks()
    }

    /// Bytes held by the rows.
    pub(crate) fn bytes(&self) -> usize {
        self.corr.bytes()
    }

    /// `out[t - targets.start] += sum_s w_{q(s)} M_ts x_s` over the rows (single or double layer); `x` in the
    /// global numbering, `out` over the owned targets.
    pub(crate) fn add(
        &self,
        double: bool,
        object_of: &[usize],
        x: &[[f64; 3]],
        weights: &[f64],
        out: &mut [[f64; 3]],
    ) {
        let rows = if double {
            &self.corr.double
        } else {
            &self.corr.single
        };
        rows.add(object_of, x, weights, out);
    }
}

/// The singularity-subtraction blocks `c I - I(x0)` of [`Fast`]'s double layer for the targets `targets`,
/// from `cols[i]` = the raw double layer (no subtraction) of `u = e_i` on every closed surface at those
/// targets (same formula as `Fast::build_dl_diag`; for the distributed operator of `crate::parallel`).
pub(crate) fn dl_diag_blocks(
    geometry: &Geometry,
    bx: &PeriodicBox,
    double_layer: &[bool],
    cols: &[Vec<[f64; 3]>; 3],
    targets: std::ops::Range<usize>,
) -> Vec<Mat3> {
    let v = bx.volume();
    let total_other: Vec<f64> = (0..geometry.n_objects())
        .map(|k| {
            if geometry.closed[k] {
                8.0 * PI * geometry.volumes[k] / v
            } else {
                0.0
            }
        })
        .collect();
    let sum_all: f64 = total_other.iter().sum();
    let first = targets.start;
    targets
        .map(|t| {
            let k = geometry.object_of(t);
            let mut d = [[0.0; 3]; 3];
            if !(double_layer[k] && geometry.closed[k]) {
                return d;
            }
            let others = sum_all - total_other[k];
            let c = -8.0 * PI * (0.5 - geometry.volumes[k] / v);
            for (i, col) in cols.iter().enumerate() {
                for j in 0..3 {
                    let own = col[t - first][j] - if i == j { others } else { 0.0 };
                    d[j][i] = -own + if i == j { c } else { 0.0 };
                }
            }
            d
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::icosphere;
    use hemobim_fmm::direct::{ClassicalParams, ewald_stokeslet_with, ewald_stresslet_with};
    use hemobim_fmm::kernels::stokeslet;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn rel(a: &[[f64; 3]], b: &[[f64; 3]]) -> f64 {
        let num: f64 = a
            .iter()
            .zip(b)
            .map(|(x, y)| (0..3).map(|d| (x[d] - y[d]).powi(2)).sum::<f64>())
            .sum();
        let den: f64 = b.iter().map(|y| y.iter().map(|c| c * c).sum::<f64>()).sum();
        (num / den).sqrt()
    }

    /// A box shorter than twice the cutoff (so shorter than the rows' reach, `r_c` plus the face radius):
    /// a source's images up to two box lengths away lie within `r_c` of a target. The real-space part of
    /// the Ewald split is the lattice sum `sum_p S^R(x_t - x_s - p)` over *every* image within `r_c`
    /// (Hasimoto; the classical sum of `hemobim_fmm::direct` takes them all); the correction rows must hold
    /// exactly that. They add the same pairs with the same kernel, so they agree with the classical real
    /// part to round-off: 1e-13 relative (a few hundred pair terms of either sign per target). The nearest
    /// image alone misses terms of order `erfc(xi L/2)`, here more than 1 % of the sum, so the test would
    /// catch it. Same for hemobim-fmm's single-node plan (read-only use): its real-space part against the
    /// classical one, 1e-13.
    #[test]
    fn real_space_rows_take_every_image_within_the_cutoff_in_a_short_box() {
        let bx = PeriodicBox::new([2.0, 2.2, 2.4]).unwrap();
        let (xi, rc) = (1.6, 2.6);
        let a = icosphere(1, 0.7).unwrap();
        let mut b = icosphere(1, 0.3).unwrap();
        for v in &mut b.vertices {
            *v = add(*v, [1.0, 0.1, 1.2]);
        }
        let geometry = Geometry::new(&[&a, &b]).unwrap();
        let near = NearField::from_tolerance(1e-6).unwrap();
        let real = RealSpace::of(Some((xi, rc)), Some((xi, rc)));
        assert!(real.reach() > bx.lengths.iter().cloned().fold(0.0, f64::max));
        let targets = geometry.ranges[1].clone();
        let rows = assemble_rows(
            &geometry,
            &bx,
            &near,
            &[0.0, 0.0],
            &real,
            &[true, true],
            targets.clone(),
            false,
        );
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let f: Vec<[f64; 3]> = (0..geometry.n_vertices())
            .map(|_| std::array::from_fn(|_| rng.gen_range(-1.0..1.0)))
            .collect();
        // Rows restricted to the sources of object 0 (the target's own object has near-field terms).
        let own0 = geometry.ranges[0].clone();
        let apply = |layer: &Rows| -> Vec<[f64; 3]> {
            (0..targets.len())
                .map(|t| {
                    let mut u = [0.0; 3];
                    for (s, m) in layer.row(t) {
                        let s = s as usize;
                        if own0.contains(&s) {
                            u = add(u, sym_apply(&m, f[s]));
                        }
                    }
                    u
                })
                .collect()
        };
        let row_sl = apply(&rows.single);
        let row_dl: Vec<[f64; 3]> = apply(&rows.double)
            .into_iter()
            .map(|u| u.map(|c| -c))
            .collect();
        // The 7-point sources of object 0 with strengths w_q A_T f(x_q).
        let rule = TriangleRule::radon7();
        let (mut xs, mut fs, mut ns) = (Vec::new(), Vec::new(), Vec::new());
        for face in &geometry.faces[0] {
            for (p, &w) in rule.points.iter().zip(&rule.weights) {
                xs.push(point(&face.corners, *p));
                let [i, j, k] = face.vertices;
                fs.push(std::array::from_fn(|d| {
                    w * face.area * (p[0] * f[i][d] + p[1] * f[j][d] + p[2] * f[k][d])
                }));
                ns.push(face.normal);
            }
        }
        let x0 = &geometry.positions[targets.clone()];
        let cp = ClassicalParams {
            xi,
            r_c: rc,
            k_max: None,
            n_max: [0; 3],
        };
        let ref_sl = ewald_stokeslet_with(&bx, &cp, EwaldPart::Real, &xs, &fs, x0).unwrap();
        let ref_dl = ewald_stresslet_with(&bx, &cp, EwaldPart::Real, &xs, &fs, &ns, x0).unwrap();
        let (e_sl, e_dl) = (rel(&row_sl, &ref_sl), rel(&row_dl, &ref_dl));
        // The nearest image alone.
        let nearest: Vec<[f64; 3]> = x0
            .iter()
            .map(|&x| {
                let mut u = [0.0; 3];
                for (y, q) in xs.iter().zip(&fs) {
                    let r = bx.min_image(sub(x, *y));
                    if r.iter().map(|c| c * c).sum::<f64>() < rc * rc {
                        u = add(u, stokeslet::real_space_apply(r, xi, *q));
                    }
                }
                u
            })
            .collect();
        let e_nearest = rel(&nearest, &ref_sl);
        // hemobim-fmm's single-node plan, real-space part, same xi and r_c.
        let mut opts = EwaldOptions::new(1e-8, xs.len());
        opts.xi = Some(xi);
        opts.r_c = Some(rc);
        let plan_part = |kind: KernelKind, normals: Option<&[[f64; 3]]>| {
            let mut plan = EwaldPlan::new(&bx, kind, opts.clone()).unwrap();
            let mut out = vec![[0.0; 3]; x0.len()];
            plan.apply_part(EwaldPart::Real, &xs, &fs, normals, Some(x0), &mut out)
                .unwrap();
            out
        };
        let plan_sl = plan_part(KernelKind::Stokeslet, None);
        let plan_dl = plan_part(KernelKind::Stresslet, Some(&ns));
        let (p_sl, p_dl) = (rel(&plan_sl, &ref_sl), rel(&plan_dl, &ref_dl));
        eprintln!(
            "rows: single {e_sl:.1e}, double {e_dl:.1e}; nearest image {e_nearest:.1e}; \
             EwaldPlan real part: single {p_sl:.1e}, double {p_dl:.1e}"
        );
        assert!(e_sl < 1e-13 && e_dl < 1e-13, "rows: {e_sl:e} {e_dl:e}");
        assert!(
            e_nearest > 1e-2,
            "the box does not test the images: {e_nearest:e}"
        );
        assert!(p_sl < 1e-13 && p_dl < 1e-13, "EwaldPlan: {p_sl:e} {p_dl:e}");
    }

    /// Double-layer rows stored as `f32` (module docs, "Storage"): a row is narrow exactly when its sum
    /// `B_t` is within [`narrow_budget`] of the tolerance, and its product then differs from the `f64`
    /// row's by at most `2^-24 B_t max |x|`, the bound the budget is set by (plus the `f64` round-off of
    /// the two sums, ~1e-16 B_t |x|, covered by the factor 1 + 1e-9). Checked at a tolerance where the
    /// rows are narrow (1e-6: budget 21, row sums ~10) and one where they are not (1e-9: budget 0.02).
    #[test]
    fn narrow_rows_stay_within_their_rounding_bound() {
        let bx = PeriodicBox::new([2.0, 2.2, 2.4]).unwrap();
        let (xi, rc) = (4.0, 0.9);
        let a = icosphere(2, 0.5).unwrap();
        let mut b = icosphere(2, 0.3).unwrap();
        for v in &mut b.vertices {
            *v = add(*v, [1.0, 0.1, 1.2]);
        }
        let geometry = Geometry::new(&[&a, &b]).unwrap();
        let n = geometry.n_vertices();
        let real = RealSpace::of(Some((xi, rc)), Some((xi, rc)));
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let f: Vec<[f64; 3]> = (0..n)
            .map(|_| std::array::from_fn(|_| rng.gen_range(-1.0..1.0)))
            .collect();
        let fmax = f.iter().flatten().fold(0.0f64, |m, c| m.max(c.abs()));
        let product = |row: &mut dyn Iterator<Item = (u32, Sym3)>| {
            row.fold([0.0; 3], |u, (s, m)| add(u, sym_apply(&m, f[s as usize])))
        };
        for (tol, expect_narrow) in [(1e-6, true), (1e-9, false)] {
            let near = NearField::from_tolerance(tol).unwrap();
            let zone = correction_radii(&geometry, tol);
            let assemble = |narrow| {
                assemble_rows(
                    &geometry,
                    &bx,
                    &near,
                    &zone,
                    &real,
                    &[true, true],
                    0..n,
                    narrow,
                )
            };
            let (wide, narrow) = (assemble(false), assemble(true));
            assert_eq!(wide.double.len_narrow(), 0);
            let budget = narrow_budget(tol);
            let (mut n_narrow, mut worst) = (0, 0.0f64);
            for t in 0..n {
                let row: Vec<(u32, Sym3)> = wide.double.row(t).collect();
                let bt = row_sum(&row);
                let is_narrow = narrow.double.narrow.row(t).next().is_some();
                assert_eq!(
                    is_narrow,
                    bt <= budget,
                    "target {t}: B = {bt}, budget {budget}"
                );
                n_narrow += usize::from(is_narrow);
                let (x, y) = (
                    product(&mut row.into_iter()),
                    product(&mut narrow.double.row(t)),
                );
                let err = (0..3).map(|i| (x[i] - y[i]).abs()).fold(0.0, f64::max);
                let bound = F32_ROUNDOFF * bt * fmax * (1.0 + 1e-9);
                assert!(err <= bound, "target {t}: {err:e} > {bound:e}");
                if bound > 0.0 {
                    worst = worst.max(err / bound);
                }
            }
            eprintln!(
                "tol {tol:e}: {n_narrow} of {n} rows narrow, error at most {worst:.2} of the bound"
            );
            assert_eq!(n_narrow > 0, expect_narrow);
            if !expect_narrow {
                assert_eq!(n_narrow, 0);
            }
        }
    }
}
