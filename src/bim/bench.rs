//! The `bim` benchmark as a library function (for `hemobim bench bim` and `benches/bim.rs`): red blood cells
//! (Evans-Fung discocytes) on a lattice in a periodic box, timed per operator apply and per solve, Fast
//! against Dense where the dense matrices fit.
//!
//! Timings are wall-clock on the current rayon pool; on a shared machine they are noisy, so the rows also carry
//! the process's CPU seconds of the double-layer apply and of the solve (divide by the thread count for the
//! time on an idle machine).
//!
//! The sweeps of issue 5, each one call of `hemobim bench bim` (one row per combination of the lists):
//! - scaling: `--cells 2,10,50,100,200 --dense-max-vertices 0`;
//! - Fast against Dense and the crossover: `--cells 2,4 --level 2,3 --dense-max-vertices 3000`;
//! - GMRES iterations against lambda and resolution: `--cells 2 --lambda 0.2,1,5,20 --level 2,3`;
//! - error against Dense against time: `--cells 2 --level 2 --tol 1e-3,1e-4,1e-5,1e-6`, and below 1e-6
//!   (where the dense periodic table grows too large) `--cells 2 --level 1 --tol 1e-5,1e-6,1e-7,1e-8
//!   --pointwise-reference` (the reference assembled with pointwise lattice sums); at the issue's
//!   resolution `--cells 2 --level 3 --tol 1e-5,1e-6,1e-7,1e-8 --ewald-reference` (the dense
//!   discretisation with classical Ewald kernels, [`EwaldReference`]).
//!
//! `--csv PATH` writes the same rows as CSV. After the table, `# split` lines give each row's phases:
//! setup (Ewald plans, correction rows, double-layer diagonal), one double-layer apply and all applies of
//! the solve by phase (interpolation, the Ewald real space / weights / spreading / FFT / k-space /
//! gathering, corrections), the number of relaxed applies, and the GMRES overhead outside the applies.
//! `--relax true,false` runs each row with and without inexact GMRES.
//!
//! **What "one solve" is.** `fast_solve_s` is one solve with the operator built: the right-hand side and
//! GMRES (with its final full-accuracy residual, column `residual`). `fast_setup_s` (plans, prepared
//! points, near-field corrections, the double-layer diagonal) is paid again whenever the geometry changes,
//! i.e. at every time step; `fast_total_s` is both. The acceptance "one solve" of issue 5 is
//! `fast_solve_s`.
//!
//! Measured 2026-12-13, 642-vertex RBCs, lambda 5, tol 1e-6, 2 threads, on a machine at load 15-20
//! (wall times 3-4 times the idle ones; CPU seconds / 2 estimate the idle 2-thread time):
//!
//! ```text
//! cells  vertices  dl_apply_cpu_s  fast_solve_cpu_s  iterations  residual  peak_MiB
//! 10       6420        0.81             9.33             13        5.7e-8      423
//! 50      32100        3.65            38.61             13        9.4e-8     2012
//! 100     64200        8.69            96.95             13        9.0e-8     4216
//! ```
//!
//! (relaxation on, before the prepared points; with them, 10 cells: 0.74 / 8.53 CPU s, and 10.83 CPU s
//! without relaxation.) 200 cells did not fit the session; modelled linearly from 50 and 100 cells:
//! apply ~18 CPU s, solve ~200 CPU s, peak ~8.4 GiB.
//!
//! Session 4 (real space folded into the correction rows, `xi` at 0.8 of hemobim-fmm's choice; `bim::fast`
//! module docs), same command, machine at load 18-21 (so wall times ~3 times idle):
//!
//! ```text
//! cells  dl_apply_cpu_s  fast_solve_cpu_s  setup_wall_s  corr_pairs  peak_MiB   (before, same load)
//! 10         0.24             3.00            37.1       1397132      448      (0.74 / 7.97, 433 MiB)
//! 50         1.21            17.29            66.3       6116996     2069      (3.07 / 29.6, 2186 MiB)
//! ```
//!
//! Session 5 (rows from tabulated real-space factors, symmetric accumulation; `bim::fast` module docs,
//! "Setup cost"), same command, old and new binary back to back, machine at load 13-16 (process CPU
//! seconds of the whole row, `/usr/bin/time`; wall times ~3-4 times idle):
//!
//! ```text
//! cells  process_cpu_s  corrections_wall_s  dl_apply_cpu_s  fast_solve_cpu_s  corr_pairs  peak_MiB
//! 10      12.2 -> 8.8       14.7 -> 10.9        0.20            2.05-2.18       1810612     ~440
//! 50      60.4 -> 38.4     171.5 -> 123.6       0.83-0.88       8.6-9.0        10982268    2266 -> 2162
//! ```
//!
//! (apply and solve unchanged: the same rows, to round-off.) Linear in the cells from 10 to 50 (pairs
//! 5.4 times for 5 times the vertices); modelled linearly, 100 cells: one double-layer apply ~1.8 CPU s
//! (~0.9 s idle on 2 threads), one solve ~18 CPU s (~9 s idle); 200 cells: peak ~8.6 GiB, above the 4 GiB
//! of issue 5 (the rows are ~100 bytes per (target, source) pair, 342 pairs per target at 50 cells).
//!
//! Session 6 (`bim::fast` module docs, "Splitting parameter" and "Storage": `xi` from a reference cube at
//! the scene's density, so `r_c` = 0.755 at every size; the lattice with the widest gaps; per-layer rows;
//! the single layer's real space unfolded in scenes without walls; k-space-only prepared points; relaxed
//! levels 100 and 1000 tol), `hemobim -v bench bim --cells 10,50,100 --dense-max-vertices 0`, then
//! `--cells 200`, 2026-12-23 23:46-23:57 UTC, machine at load 8-9 (wall times ~2-3 times idle):
//!
//! ```text
//! cells  setup_s  dl_apply_s  fast_solve_s  dl_apply_cpu_s  fast_solve_cpu_s  iter  corr_blocks  fast_MiB  peak_MiB
//! 10       5.92     0.159        1.49          0.07             0.73          13     1914880      268       308
//! 50      29.57     0.842       12.75          0.35             4.34          13     9343858     1312      1490
//! 100     51.06     2.007       22.51          0.74             8.73          13    18468200     2584      2905
//! 200    102.17     3.681       37.26          1.57            15.95          10    36830800     5120      5531
//! ```
//!
//! Growth exponents 10 -> 200 cells (N log N would be 1.10): setup 0.95, double-layer apply CPU 1.04,
//! solve CPU 1.03; 100 -> 200 (N log N 1.09): setup 1.00, apply CPU 1.09, solve CPU per apply 1.17 (13
//! applies against 16; the unfolded single layer's real space is 7 % of the 200-cell solve). Peak memory
//! 44-49 KiB per vertex at every size (was 67-73): 5.4 GiB at 200 cells, still above issue 5's 4 GiB. At 200
//! cells (MiB): rows 1828 (5.8 M single-layer and 31.0 M double-layer blocks, 52 bytes each), the
//! double-layer plan 378 + prepared points 407, its two relaxed plans 468 + points 594, the single-layer plan
//! 543 + points 530 (for one product per solve), quadrature sources and the rest ~370, transients ~410.
//! Before (same cells, idle, session 5): peak 444, 2212, 4199, 9178 MiB.
//!
//! Session 7 (`bim::fast` module docs, "Memory" and "Storage": the unfolded single layer planned per
//! product, the relaxed levels planned on first use and held one at a time, `f32` double-layer rows
//! within their rounding bound), the same two commands, 2026-12-24 02:13-02:24 UTC, machine at load 8-9
//! (wall times ~2-3 times idle; the CPU columns are the load-independent figures):
//!
//! ```text
//! cells  setup_s  dl_apply_s  fast_solve_s  dl_apply_cpu_s  fast_solve_cpu_s  iter  corr_blocks  fast_MiB  peak_MiB
//! 10       8.44     0.184        2.48          0.08             1.11          13     1914880      144       202
//! 50      33.07     0.908       14.59          0.42             5.81          13     9343858      704       955
//! 100     67.58     2.034       27.10          0.87            11.35          13    18468200     1399      1834
//! 200    131.80     4.391       47.62          1.78            20.02          10    36830800     2777      3422
//! ```
//!
//! The old binary at 100 cells right after (load 9.9): setup 64.9 s, double-layer apply 2.28 s (0.89 CPU
//! s), solve 25.5 s (10.40 CPU s), peak 2914 MiB. The solve now includes the plans made inside it (2.9 s
//! at 100 cells: the single layer's for the right-hand side, the two relaxed levels'), which the setup
//! no longer makes (its plan phase 3.5 -> 2.1 s): setup plus solve 90.4 -> 94.7 s, within the run-to-run
//! noise of the correction rows (54.9 and 59.3 s for the same rows). `fast_MiB` is what the operator holds
//! after the solve (the last relaxed level included); the peak is reached during the right-hand side's
//! single-layer product. Growth exponents 10 -> 200 cells (N log N 1.10): setup 0.92, double-layer apply
//! CPU 1.04, solve CPU 0.96. At 200 cells (MiB): rows 1120 (31.0 M `f32` double-layer blocks at 28 bytes,
//! 5.8 M `f64` single-layer blocks at 52), the double-layer plan 378 + points 407 + scratch 86, sources
//! and geometry ~370; transient: the single layer's plan and points ~1030 (right-hand side), one relaxed
//! level 469-594 plus its 86 of scratch (GMRES).
//!
//! The 1e-8 floor (`cargo run --release --example fast_floor`, two level-1 spheres, pointwise reference):
//! the single layer follows the tolerance to 9e-12 at 1e-10, the double layer stops at 1.7e-8 RMS. Half of
//! it is the constant-density part: Fast subtracts the other closed surfaces' share of the double-layer
//! identity with its exact value `8 pi V_q/V`, Dense with its quadrature, and both quadratures (converged
//! in the near field; the periodic remainder by the 7-point rule) are 2.2e-7 off the exact value on these
//! 42-vertex spheres: a discretisation difference, not an error of Fast. The rest is the fast stresslet
//! sum itself, 9.6e-8 from the converged sum at tolerance 1e-10 (hemobim-fmm). The solve amplifies the
//! operator's 1.7e-8 about tenfold (lambda 5).
//!
//! GMRES iterations against resolution (2 cells, lambda 5, 1e-6): 10, 9, 9 at levels 2, 3, 4 (324, 1284,
//! 5124 vertices). Fast against the pointwise Dense reference (2 cells, level 1, `--pointwise-reference`):
//! RMS error 4.8e-6, 2.9e-7, 2.0e-7, 2.0e-7 at tol 1e-5, 1e-6, 1e-7, 1e-8 (12-15 iterations): within
//! 10 tol down to 1e-7, and a floor of 2e-7 at 1e-8 that was not traced in the session.
//!
//! At the issue's resolution against [`EwaldReference`] (session 6, `hemobim -q bench bim --cells 2
//! --level 3 --tol 1e-5,1e-6,1e-7,1e-8 --ewald-reference`, 1284 vertices, lambda 5, machine at load
//! 10-13): RMS error 5.5e-6, 3.9e-7, 3.6e-8, 3.5e-9 at tol 1e-5, 1e-6, 1e-7, 1e-8 (8-12 iterations): within
//! 10 tol at every tolerance, with no floor at 1e-8 on these meshes. The reference rows took 47-51 s of
//! assembly and 13-19 s of solve (the `dense_*` columns; the crossover line then compares with the
//! reference, not with `DenseSolver`).

use super::dense::Dense;
use super::error::{BimError, Result};
use super::ewald_reference::EwaldReference;
use super::fast::{FastProfile, FastSetup};
use super::geometry::Geometry;
use super::operator::LayerOperator;
use super::periodic::PointwisePeriodic;
use super::quadrature::NearField;
use super::reference::{DenseSolver, FastSolver};
use super::system::{Domain, Object, ObjectKind, Scene, SolverOptions, solve_with};
use crate::mesh::TriMesh;
use crate::mesh::discocyte;
use std::time::Instant;

/// What to benchmark: one row for every combination of the lists (cells x levels x viscosity ratios x
/// tolerances), so that each sweep of issue 5 is one call: the scaling with the number of cells, GMRES
/// iterations against `lambda` and resolution, and the error of Fast against Dense against its time for a
/// range of tolerances.
#[derive(Clone, Debug)]
pub struct BenchConfig {
    /// Numbers of cells.
    pub cells: Vec<usize>,
    /// Icosphere levels of each discocyte (3: 642 vertices).
    pub levels: Vec<u32>,
    /// Volume fraction of the cells (hematocrit), in (0, 0.3].
    pub hematocrit: f64,
    /// Viscosity ratios of the cells.
    pub viscosity_ratios: Vec<f64>,
    /// Requested tolerances (Ewald, quadrature and GMRES).
    pub tolerances: Vec<f64>,
    /// Largest scene (vertices) also solved with the Dense backend for the error column.
    pub dense_max_vertices: usize,
    /// Inexact GMRES on or off ([`SolverOptions::relaxation`]); one row each.
    pub relaxation: Vec<bool>,
    /// The Dense reference with pointwise lattice sums ([`PointwisePeriodic`], ~1e-13) instead of the
    /// tabulated periodic kernel: for tolerances below 1e-6, whose tables grow too large; affordable on
    /// coarse meshes only (level 1 or 2).
    pub pointwise_reference: bool,
    /// The reference from [`EwaldReference`] (the dense discretisation with classical Ewald kernels,
    /// ~1e-13; GMRES to a residual of `tol/100`): for tolerances below 1e-6 at the issue's resolution
    /// (level 3), where the pointwise reference takes too long. Not together with `pointwise_reference`.
    pub ewald_reference: bool,
}

impl Default for BenchConfig {
    fn default() -> Self {
        Self {
            cells: vec![2, 10],
            levels: vec![3],
            hematocrit: 0.15,
            viscosity_ratios: vec![5.0],
            tolerances: vec![1e-6],
            dense_max_vertices: 1400,
            relaxation: vec![true],
            pointwise_reference: false,
            ewald_reference: false,
        }
    }
}

/// One row of the benchmark.
#[derive(Clone, Debug)]
pub struct BenchRow {
    /// Number of cells.
    pub cells: usize,
    /// Icosphere level of the cells.
    pub level: u32,
    /// Viscosity ratio.
    pub viscosity_ratio: f64,
    /// Requested tolerance.
    pub tolerance: f64,
    /// Total vertices.
    pub vertices: usize,
    /// Fast backend: planning and near-field corrections, seconds.
    pub fast_setup_s: f64,
    /// Fast backend: one single-layer apply, seconds.
    pub single_apply_s: f64,
    /// Fast backend: one double-layer apply (the operator GMRES applies for capsules), seconds.
    pub double_apply_s: f64,
    /// Fast backend: one solve (right-hand side and GMRES), seconds.
    pub fast_solve_s: f64,
    /// CPU seconds (user and system, all threads) of the process during the double-layer apply, where the
    /// OS reports it: on a shared machine this, divided by the thread count, is the load-independent figure.
    pub double_apply_cpu_s: Option<f64>,
    /// CPU seconds of the process during the Fast solve (as `double_apply_cpu_s`).
    pub fast_solve_cpu_s: Option<f64>,
    /// GMRES iterations of the Fast solve.
    pub iterations: usize,
    /// Stored correction blocks (target, source vertex) of the Fast backend, both layers
    /// ([`super::Fast::n_corrections`]; until session 6 the pairs, each with both layers' blocks).
    pub correction_pairs: usize,
    /// Memory held by the Fast backend (corrections, sources, Ewald grids), MiB.
    pub fast_memory_mib: f64,
    /// Dense assembly seconds (if run).
    pub dense_assembly_s: Option<f64>,
    /// Dense solve seconds (if run).
    pub dense_solve_s: Option<f64>,
    /// RMS relative difference of the Fast solution against the Dense one (if run).
    pub error_vs_dense: Option<f64>,
    /// Peak resident memory of the process so far (VmHWM), MiB, where the OS reports it.
    pub peak_memory_mib: Option<f64>,
    /// Whether GMRES relaxed the product accuracy.
    pub relaxation: bool,
    /// Final true relative residual of the Fast solve (a full-accuracy product).
    pub residual: f64,
    /// Phases of the Fast setup.
    pub setup: FastSetup,
    /// Phases of the timed double-layer apply.
    pub apply_profile: FastProfile,
    /// Phases of all applies of the Fast solve.
    pub solve_profile: FastProfile,
    /// 1-minute load average at the end of the row (`/proc/loadavg`), where the OS reports it.
    pub load_average: Option<f64>,
    /// Rayon threads.
    pub threads: usize,
}

/// Discocytes of rim radius 1 on a lattice in a cube sized for the hematocrit, lying flat (axes along z):
/// of the `m x m x mz` lattices with room for `n` cells, the one with the widest gaps between neighbours.
pub fn rbc_lattice(
    n: usize,
    level: u32,
    hematocrit: f64,
) -> Result<(Vec<TriMesh>, hemobim_fmm::PeriodicBox)> {
    if n == 0 {
        return Err(BimError::invalid("cells", n, "at least 1"));
    }
    if !(hematocrit > 0.0 && hematocrit <= 0.3) {
        return Err(BimError::invalid(
            "hematocrit",
            hematocrit,
            "a volume fraction in (0, 0.3]",
        ));
    }
    let cell =
        discocyte(level, 1.0).map_err(|e| BimError::invalid("level", level, e.to_string()))?;
    let vcell = Geometry::new(&[&cell])?.volumes[0];
    let l = (n as f64 * vcell / hematocrit).cbrt();
    // Cells lie flat (axis z) on an m x m x mz lattice, m^2 mz >= n. Of the lattices that fit, the one with
    // the widest gap between neighbours, min(sx - diameter, sz - thickness): the densest in-plane packing
    // (the largest m) put the rims of 200 cells 0.12 apart (against 0.35-0.67 at 10-100 cells), a
    // near-contact scene whose near-field rows and quadrature cost more per target (module docs).
    let (lo, hi) = cell
        .vertices
        .iter()
        .fold(([f64::MAX; 3], [f64::MIN; 3]), |(lo, hi), v| {
            (
                std::array::from_fn(|d| lo[d].min(v[d])),
                std::array::from_fn(|d| hi[d].max(v[d])),
            )
        });
    let (diameter, thickness) = ((hi[0] - lo[0]).max(hi[1] - lo[1]), hi[2] - lo[2]);
    let (mut m, mut best) = (1, f64::MIN);
    for mi in 1..=((l / diameter).floor() as usize).max(1) {
        let mz = n.div_ceil(mi * mi);
        let gap = (l / mi as f64 - diameter).min(l / mz as f64 - thickness);
        if gap > best {
            (m, best) = (mi, gap);
        }
    }
    let mz = n.div_ceil(m * m);
    let (sx, sz) = (l / m as f64, l / mz as f64);
    if best <= 0.1 {
        return Err(BimError::invalid(
            "hematocrit",
            hematocrit,
            format!(
                "room for {n} flat cells in the box (the widest lattice leaves gaps of {best:.3}, at most \
                 0.1); lower it"
            ),
        ));
    }
    let bx = hemobim_fmm::PeriodicBox::cube(l)
        .map_err(|e| BimError::invalid("box", l, e.to_string()))?;
    let meshes = (0..n)
        .map(|c| {
            let (i, j, k) = (c % m, (c / m) % m, c / (m * m));
            let mut mesh = cell.clone();
            let off = [
                (i as f64 + 0.5) * sx,
                (j as f64 + 0.5) * sx,
                (k as f64 + 0.5) * sz,
            ];
            for v in &mut mesh.vertices {
                for d in 0..3 {
                    v[d] += off[d];
                }
            }
            mesh
        })
        .collect();
    Ok((meshes, bx))
}

/// Run the benchmark rows. Each cell carries a sedimentation-like traction jump `Delta f = (z - z_c) n` (a
/// load for timing, not a physical state).
pub fn run(config: &BenchConfig) -> Result<Vec<BenchRow>> {
    if config.pointwise_reference && config.ewald_reference {
        return Err(BimError::invalid(
            "ewald_reference",
            true,
            "one reference at a time: not together with pointwise_reference",
        ));
    }
    let mut rows = Vec::new();
    for &n in &config.cells {
        for &level in &config.levels {
            for &lambda in &config.viscosity_ratios {
                for &tol in &config.tolerances {
                    for &relax in &config.relaxation {
                        let row = run_one(n, level, config.hematocrit, lambda, tol, relax, config)?;
                        tracing::info!(?row, "bim bench row");
                        rows.push(row);
                    }
                }
            }
        }
    }
    Ok(rows)
}

fn run_one(
    n: usize,
    level: u32,
    hematocrit: f64,
    lambda: f64,
    tolerance: f64,
    relaxation: bool,
    config: &BenchConfig,
) -> Result<BenchRow> {
    let opts = SolverOptions {
        tolerance,
        relaxation,
        ..Default::default()
    };
    let (meshes, bx) = rbc_lattice(n, level, hematocrit)?;
    let objects: Vec<Object<'_>> = meshes
        .iter()
        .map(|m| {
            let zc = m.vertices.iter().map(|v| v[2]).sum::<f64>() / m.vertices.len() as f64;
            let g = Geometry::new(&[m])?;
            let df = m
                .vertices
                .iter()
                .zip(&g.vertex_normals)
                .map(|(v, nv)| nv.map(|c| c * (v[2] - zc)))
                .collect();
            Ok(Object {
                mesh: m,
                kind: ObjectKind::Capsule {
                    viscosity_ratio: lambda,
                },
                traction_jump: df,
            })
        })
        .collect::<Result<_>>()?;
    let scene = Scene {
        objects,
        viscosity: 1.0,
        background: super::flow::BackgroundFlow::None,
        domain: Domain::Periodic {
            bx,
            mean_velocity: [0.0; 3],
        },
    };
    let t = Instant::now();
    let fast = FastSolver::new(&scene, &opts)?;
    let fast_setup_s = t.elapsed().as_secs_f64();
    let nv = fast.geometry.n_vertices();
    let x: Vec<[f64; 3]> = (0..nv).map(|i| [1.0, 0.5 * (i % 7) as f64, -0.3]).collect();
    let mut out = vec![[0.0; 3]; nv];
    let w = vec![1.0; scene.objects.len()];
    let t = Instant::now();
    fast.fast.single_layer(&x, &w, &mut out);
    let single_apply_s = t.elapsed().as_secs_f64();
    fast.fast.reset_profile();
    let (t, c) = (Instant::now(), cpu_seconds());
    fast.fast.double_layer(&x, &w, &mut out);
    let double_apply_s = t.elapsed().as_secs_f64();
    let double_apply_cpu_s = cpu_seconds().zip(c).map(|(b, a)| b - a);
    let apply_profile = fast.fast.profile();
    fast.fast.reset_profile();
    let (t, c) = (Instant::now(), cpu_seconds());
    let sol = fast.solve(&scene, &opts)?;
    let fast_solve_s = t.elapsed().as_secs_f64();
    let fast_solve_cpu_s = cpu_seconds().zip(c).map(|(b, a)| b - a);
    let solve_profile = fast.fast.profile();
    let iterations = sol.gmres.as_ref().map_or(0, |r| r.iterations);
    let residual = sol.gmres.as_ref().map_or(0.0, |r| r.residual);
    let (mut dense_assembly_s, mut dense_solve_s, mut error_vs_dense) = (None, None, None);
    if nv <= config.dense_max_vertices {
        let t = Instant::now();
        let d = if config.ewald_reference {
            let g = &fast.geometry;
            let near = NearField::from_tolerance(tolerance)?;
            let op = EwaldReference::new(g, bx, &near, &fast.double_layer, None)?;
            dense_assembly_s = Some(t.elapsed().as_secs_f64());
            let t = Instant::now();
            let tight = SolverOptions {
                tolerance: 0.1 * tolerance,
                ..opts
            };
            // No walls in this scene: no preconditioner block is asked for.
            let d = solve_with(&scene, g, &op, &tight, |_| None)?;
            dense_solve_s = Some(t.elapsed().as_secs_f64());
            d
        } else if config.pointwise_reference {
            let g = &fast.geometry;
            let near = NearField::from_tolerance(tolerance)?;
            let green = PointwisePeriodic::new(bx)?;
            let dense = Dense::assemble(g, &green, &near, &fast.double_layer)?;
            dense_assembly_s = Some(t.elapsed().as_secs_f64());
            let t = Instant::now();
            // No walls in this scene: no preconditioner block is asked for.
            let d = solve_with(&scene, g, &dense, &opts, |_| None)?;
            dense_solve_s = Some(t.elapsed().as_secs_f64());
            d
        } else {
            let dense = DenseSolver::new(&scene, &opts)?;
            dense_assembly_s = Some(t.elapsed().as_secs_f64());
            let t = Instant::now();
            let d = dense.solve(&scene, &opts)?;
            dense_solve_s = Some(t.elapsed().as_secs_f64());
            d
        };
        let (mut num, mut den) = (0.0, 0.0);
        for (a, b) in sol
            .velocity
            .iter()
            .flatten()
            .zip(d.velocity.iter().flatten())
        {
            for c in 0..3 {
                num += (a[c] - b[c]).powi(2);
                den += b[c] * b[c];
            }
        }
        error_vs_dense = Some((num / den).sqrt());
    }
    Ok(BenchRow {
        cells: n,
        level,
        viscosity_ratio: lambda,
        tolerance,
        vertices: nv,
        fast_setup_s,
        single_apply_s,
        double_apply_s,
        fast_solve_s,
        double_apply_cpu_s,
        fast_solve_cpu_s,
        iterations,
        correction_pairs: fast.fast.n_corrections(),
        fast_memory_mib: fast.fast.memory_bytes() as f64 / (1u64 << 20) as f64,
        dense_assembly_s,
        dense_solve_s,
        error_vs_dense,
        peak_memory_mib: peak_memory_mib(),
        relaxation,
        residual,
        setup: fast.fast.setup_timings(),
        apply_profile,
        solve_profile,
        load_average: load_average(),
        threads: rayon::current_num_threads(),
    })
}

/// Column names of [`format_rows`] and [`csv_rows`], in order. `fast_solve_s` is one solve with the
/// operator built (the right-hand side's single-layer apply and GMRES); `fast_setup_s` (Ewald plans,
/// near-field corrections, double-layer diagonal) is paid again whenever the geometry changes, so
/// `fast_total_s = fast_setup_s + fast_solve_s` is the cost of a time step's solve.
pub const COLUMNS: [&str; 22] = [
    "cells",
    "vertices",
    "level",
    "lambda",
    "tol",
    "fast_setup_s",
    "sl_apply_s",
    "dl_apply_s",
    "fast_solve_s",
    "iterations",
    "corr_blocks",
    "fast_MiB",
    "dense_assembly_s",
    "dense_solve_s",
    "error_vs_dense",
    "peak_MiB",
    "fast_total_s",
    "dl_apply_cpu_s",
    "fast_solve_cpu_s",
    "relax",
    "residual",
    "load",
];

fn fields(r: &BenchRow) -> [String; 22] {
    let opt = |v: Option<f64>, p: usize| v.map_or("-".to_string(), |x| format!("{x:.p$e}"));
    [
        r.cells.to_string(),
        r.vertices.to_string(),
        r.level.to_string(),
        format!("{}", r.viscosity_ratio),
        format!("{:.0e}", r.tolerance),
        format!("{:.3}", r.fast_setup_s),
        format!("{:.3}", r.single_apply_s),
        format!("{:.3}", r.double_apply_s),
        format!("{:.3}", r.fast_solve_s),
        r.iterations.to_string(),
        r.correction_pairs.to_string(),
        format!("{:.0}", r.fast_memory_mib),
        opt(r.dense_assembly_s, 3),
        opt(r.dense_solve_s, 3),
        opt(r.error_vs_dense, 2),
        r.peak_memory_mib.map_or("-".into(), |m| format!("{m:.0}")),
        format!("{:.3}", r.fast_setup_s + r.fast_solve_s),
        r.double_apply_cpu_s
            .map_or("-".into(), |c| format!("{c:.2}")),
        r.fast_solve_cpu_s.map_or("-".into(), |c| format!("{c:.2}")),
        if r.relaxation { "on" } else { "off" }.to_string(),
        format!("{:.2e}", r.residual),
        r.load_average.map_or("-".into(), |l| format!("{l:.1}")),
    ]
}

/// Column names of the phase split ([`split_rows`]), in order.
pub const SPLIT_COLUMNS: [&str; 25] = [
    "cells",
    "relax",
    "threads",
    "setup_plans_s",
    "setup_corrections_s",
    "setup_dl_diagonal_s",
    "apply_interp_s",
    "apply_real_s",
    "apply_weights_s",
    "apply_spread_s",
    "apply_fft_s",
    "apply_kspace_s",
    "apply_gather_s",
    "apply_corr_s",
    "solve_applies",
    "solve_relaxed",
    "solve_interp_s",
    "solve_real_s",
    "solve_weights_s",
    "solve_spread_s",
    "solve_fft_s",
    "solve_kspace_s",
    "solve_gather_s",
    "solve_corr_s",
    "solve_planning_s",
];

fn split_fields(r: &BenchRow) -> Vec<String> {
    let f = |x: f64| format!("{x:.3}");
    let mut v = vec![
        r.cells.to_string(),
        if r.relaxation { "on" } else { "off" }.to_string(),
        r.threads.to_string(),
        f(r.setup.plans_s),
        f(r.setup.corrections_s),
        f(r.setup.double_layer_diagonal_s),
    ];
    for p in [&r.apply_profile, &r.solve_profile] {
        if std::ptr::eq(p, &r.solve_profile) {
            v.push((p.single_applies + p.double_applies).to_string());
            v.push(p.relaxed_applies.to_string());
        }
        let e = &p.ewald;
        v.extend(
            [
                p.interpolation_s,
                e.real_space,
                e.weights,
                e.spreading,
                e.fft,
                e.kspace,
                e.gathering,
                p.corrections_s,
            ]
            .map(f),
        );
    }
    v.push(f(r.solve_profile.planning_s));
    v
}

/// The phase split of each row, wall-clock seconds: the setup (Ewald plans, correction rows, double-layer
/// diagonal), the timed double-layer apply (interpolation to the quadrature sources, the Ewald phases of
/// hemobim-fmm: real space with its cell list, window weights, spreading, FFTs, k-space scaling,
/// gathering; the near-field corrections with the diagonal) and the same summed over all applies of the
/// solve, with the number of applies and how many used a relaxed plan, and the Ewald plans the solve's
/// applies made on demand (the unfolded single layer's, the relaxed levels'). What the solve spends outside
/// its applies is the GMRES overhead (Arnoldi, preconditioner, right-hand side assembly).
pub fn split_rows(rows: &[BenchRow]) -> String {
    let mut s = "# fast_solve_s is one solve with the operator built (right-hand side and GMRES); \
                 fast_setup_s (plans, corrections, double-layer diagonal) is paid again whenever the \
                 geometry changes, fast_total_s is both\n"
        .to_string();
    s += "# split (wall s): setup | one double-layer apply | all applies of the solve\n";
    s += &("# ".to_string() + &SPLIT_COLUMNS.join(" ") + " gmres_overhead_s\n");
    for r in rows {
        let overhead = r.fast_solve_s - r.solve_profile.total_s;
        s += &format!("# {} {overhead:.3}\n", split_fields(r).join(" "));
    }
    s
}

/// Format rows as a whitespace-separated table with a header line ([`COLUMNS`]), then, where both
/// backends ran, the crossover: the smallest scene at which Fast (setup and solve) beats Dense (assembly and
/// solve).
pub fn format_rows(rows: &[BenchRow]) -> String {
    let mut s = COLUMNS.join(" ") + "\n";
    for r in rows {
        s += &(fields(r).join(" ") + "\n");
    }
    let timed: Vec<&BenchRow> = rows.iter().filter(|r| r.dense_solve_s.is_some()).collect();
    if !timed.is_empty() {
        let faster = timed.iter().find(|r| {
            r.fast_setup_s + r.fast_solve_s
                < r.dense_assembly_s.unwrap_or(0.0) + r.dense_solve_s.unwrap_or(0.0)
        });
        s += &match faster {
            Some(r) => format!(
                "# crossover: Fast (setup + solve) faster than Dense (assembly + solve) from {} vertices on\n",
                r.vertices
            ),
            None => "# crossover: Dense faster in every row that ran both\n".to_string(),
        };
    }
    s
}

/// The rows as CSV with a header line ([`COLUMNS`], then the split of [`SPLIT_COLUMNS`] after its first
/// two); missing values are empty.
pub fn csv_rows(rows: &[BenchRow]) -> String {
    let mut s = COLUMNS.join(",") + "," + &SPLIT_COLUMNS[2..].join(",") + "\n";
    for r in rows {
        let f = fields(r).map(|v| if v == "-" { String::new() } else { v });
        s += &(f.join(",") + "," + &split_fields(r)[2..].join(",") + "\n");
    }
    s
}

/// CPU seconds (user plus system, all threads) of this process so far, from `/proc/self/stat` (clock ticks
/// of 1/100 s); `None` where unavailable.
pub fn cpu_seconds() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/self/stat").ok()?;
    // Fields after the parenthesised command name: state is field 3, utime 14, stime 15.
    let rest = &s[s.rfind(')')? + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    let utime: f64 = f.get(11)?.parse().ok()?;
    let stime: f64 = f.get(12)?.parse().ok()?;
    Some((utime + stime) / 100.0)
}

/// The 1-minute load average from `/proc/loadavg`; `None` where unavailable.
pub fn load_average() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/loadavg").ok()?;
    s.split_whitespace().next()?.parse().ok()
}

/// Peak resident set size (VmHWM) from `/proc/self/status`, MiB; `None` where unavailable.
pub fn peak_memory_mib() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}
