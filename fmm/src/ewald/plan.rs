//! The plan: parameters, grids, FFT plans and scratch made once; `apply` many times without allocating
//! after its first call at a given size.
//!
//! The k-space part, derived for the unnormalised DFT: spreading gives grid values
//! `g_m = sum_n q_n phi(x_m - x_n)` whose DFT is `g^(k) = h^-3 phi^(k) q^(k)` up to aliasing, with
//! `phi^(k) = h^3 F(k)` the window's transform (`F` in grid units, [`super::window::EsWindow::transform`]).
//! The velocity `u(x) = (1/V) sum_k G^F(k) q^(k) e^{ikx}` is recovered as
//! `u(x_t) = sum_m w_m phi(x_t - x_m)` with `w_m = sum_k W_k e^{i k.x_m}`, `W_k = G^F(k) g^(k)/(V F(k)^2)`.

use std::time::Instant;

use rayon::prelude::{IndexedParallelIterator, ParallelIterator, ParallelSlice, ParallelSliceMut};
use rustfft::num_complex::Complex64;

use super::StressletZeroMode;
use super::fft3d::Fft3d;
use super::gather::{gather, unfold};
use super::kspace::KSpace;
use super::params::{EwaldOptions, EwaldParams, select};
use super::realspace::{CellList, RealScratch, Strengths, TargetCells, real_space_sum};
use super::spread::{GridGeometry, PointWeights, fold, spread};
use super::window::Window;
use crate::direct::EwaldPart;
use crate::error::{FmmError, Result, check_finite, check_len};
use crate::kernels::radial::RadialTable;
use crate::kernels::{KernelKind, stokeslet, stresslet};
use crate::periodic_box::PeriodicBox;

/// Points per task of the parallel strength loads into the sorted order.
const LOAD_CHUNK: usize = 4096;

/// Wall-clock seconds of the phases of the last apply.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PhaseTimings {
    /// Real-space sum, including the cell list build.
    pub real_space: f64,
    /// Window weights and the sort of points into slabs.
    pub weights: f64,
    /// Spreading and folding.
    pub spreading: f64,
    /// The z and y stages of the forward and inverse FFTs.
    pub fft: f64,
    /// k-space scaling with the x stages of the forward and inverse FFTs, which are fused with it
    /// ([`super::fft3d::Fft3d::x_fused`]).
    pub kspace: f64,
    /// Unfolding and gathering.
    pub gathering: f64,
    /// The whole apply.
    pub total: f64,
}

/// What a prepared point set must agree on with the plan that uses it.
#[derive(Clone, Copy, Debug, PartialEq)]
struct PrepKey {
    lengths: [f64; 3],
    r_c: f64,
    grid: [usize; 3],
    support: usize,
    beta: f64,
    window: super::window::WindowKind,
}

/// Source and target positions prepared once for many applies with changing strengths (the GMRES
/// iterations of a boundary integral solve): the sources sorted into the real-space cell list, the
/// targets (when they are not the sources) sorted into its cells, and the window weights of both
/// sorted by grid slab. Made by [`EwaldPlan::prepare`] (or refilled by [`EwaldPlan::prepare_into`]);
/// used by [`EwaldPlan::apply_prepared`]. It holds the sources as given (for the stresslet's
/// `MeanDipole` zero mode) and about `(24 P + 100)` bytes per point with support `P`.
#[derive(Clone, Debug, Default)]
pub struct PreparedPoints {
    key: Option<PrepKey>,
    sources: Vec<[f64; 3]>,
    n_targets: usize,
    separate_targets: bool,
    cells: CellList,
    tcells: TargetCells,
    src_w: PointWeights,
    tgt_w: PointWeights,
    /// Whether the real-space cell lists were made (not by [`EwaldPlan::prepare_part`] with
    /// [`EwaldPart::Fourier`]).
    real: bool,
    /// Whether the window weights were made (not by [`EwaldPlan::prepare_part`] with [`EwaldPart::Real`]).
    kspace: bool,
}

impl PreparedPoints {
    /// Number of sources.
    pub fn n_sources(&self) -> usize {
        self.sources.len()
    }

    /// Number of targets (the sources' number when the targets are the sources).
    pub fn n_targets(&self) -> usize {
        self.n_targets
    }

    /// The real-space cell list of the sources (for near-field corrections, as
    /// [`EwaldPlan::neighbours`]).
    pub fn neighbours(&self) -> &CellList {
        &self.cells
    }

    /// Bytes held.
    pub fn memory_bytes(&self) -> usize {
        self.sources.capacity() * 24
            + self.cells.bytes()
            + self.tcells.bytes()
            + self.src_w.bytes()
            + self.tgt_w.bytes()
    }
}

/// A spectral Ewald plan for one kernel in one box (module docs of [`crate::ewald`]).
pub struct EwaldPlan {
    bx: PeriodicBox,
    kind: KernelKind,
    opts: EwaldOptions,
    params: EwaldParams,
    geom: GridGeometry,
    window: Window,
    fft: Fft3d,
    ks: KSpace,
    real: Vec<f64>,
    b: Vec<Vec<Complex64>>,
    /// The points of the last [`EwaldPlan::apply_part`].
    own: PreparedPoints,
    table: RadialTable,
    rscratch: RealScratch,
    qbuf: Vec<f64>,
    gbuf: Vec<f64>,
    timings: PhaseTimings,
}

impl std::fmt::Debug for EwaldPlan {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("EwaldPlan")
            .field("box", &self.bx)
            .field("kernel", &self.kind)
            .field("params", &self.params)
            .finish()
    }
}

impl EwaldPlan {
    /// Plans the sum of `kernel` in `bx` to the options' tolerance: chooses the parameters
    /// ([`super::params::select`]), plans the FFTs, tabulates the k-space factors and allocates the grids.
    pub fn new(bx: &PeriodicBox, kernel: KernelKind, options: EwaldOptions) -> Result<Self> {
        let params = select(bx, kernel, &options)?;
        let geom = GridGeometry::new(bx, params.grid, params.support);
        let window = Window::with_kind(params.window, params.support, params.beta);
        let fft = Fft3d::new(params.grid);
        let ks = KSpace::new(bx, params.grid, params.xi, &window);
        // the strength components after their z and y transforms (three forces, or the stresslet's
        // six dipole components), of which the fused x pass overwrites the first three with the
        // velocity components
        let ncomp = match kernel {
            KernelKind::Stokeslet => 3,
            KernelKind::Stresslet => 6,
        };
        let cl = fft.complex_len();
        // tabulated to a thousandth of the tolerance (cubics down to tolerance 2.2e-8)
        let tol = options.tolerance;
        let table = match kernel {
            KernelKind::Stokeslet => RadialTable::stokeslet_for(params.xi, params.r_c, tol),
            KernelKind::Stresslet => RadialTable::stresslet_for(params.xi, params.r_c, tol),
        };
        Ok(EwaldPlan {
            bx: *bx,
            kind: kernel,
            opts: options,
            real: vec![0.0; geom.len()],
            b: (0..ncomp).map(|_| vec![Complex64::default(); cl]).collect(),
            params,
            geom,
            window,
            fft,
            ks,
            own: PreparedPoints::default(),
            table,
            rscratch: RealScratch::default(),
            qbuf: Vec::new(),
            gbuf: Vec::new(),
            timings: PhaseTimings::default(),
        })
    }

    /// The chosen parameters and their predicted errors.
    pub fn params(&self) -> &EwaldParams {
        &self.params
    }

    /// The options the plan was made with.
    pub fn options(&self) -> &EwaldOptions {
        &self.opts
    }

    /// The kernel.
    pub fn kernel(&self) -> KernelKind {
        self.kind
    }

    /// The box.
    pub fn periodic_box(&self) -> &PeriodicBox {
        &self.bx
    }

    /// The splitting parameter `xi` (1/length).
    pub fn xi(&self) -> f64 {
        self.params.xi
    }

    /// The real-space cutoff `r_c` (length).
    pub fn r_c(&self) -> f64 {
        self.params.r_c
    }

    /// Phase timings of the last apply.
    pub fn timings(&self) -> PhaseTimings {
        self.timings
    }

    /// The cell list of the sources built by the last [`EwaldPlan::apply_part`] (or `apply_stokeslet`,
    /// `apply_stresslet`; not by `apply_prepared`, whose list is [`PreparedPoints::neighbours`]), for
    /// near-field corrections: iterate the source images within `r_c` of a point with
    /// [`CellList::for_each_neighbour`].
    pub fn neighbours(&self) -> &CellList {
        &self.own.cells
    }

    /// The real-space Stokeslet pair kernel of this plan, `S^R(r)` at its `xi` (the point contribution
    /// that the real-space sum adds for a pair at separation `r = x_target - x_source`).
    pub fn real_space_stokeslet(&self, r: [f64; 3]) -> [[f64; 3]; 3] {
        stokeslet::real_space(r, self.params.xi)
    }

    /// The real-space stresslet pair kernel of this plan applied, `sum_jk T^R_ijk(r) f_j n_k`.
    pub fn real_space_stresslet(&self, r: [f64; 3], f: [f64; 3], n: [f64; 3]) -> [f64; 3] {
        stresslet::real_space_apply(r, self.params.xi, f, n)
    }

    /// Bytes held by the plan's grids and scratch.
    pub fn memory_bytes(&self) -> usize {
        self.real.capacity() * 8
            + self.b.iter().map(|v| v.capacity()).sum::<usize>() * 16
            + self.own.memory_bytes()
            + self.rscratch.bytes()
            + (self.qbuf.capacity() + self.gbuf.capacity()) * 8
    }

    /// The periodic Stokeslet sum `out_t = sum_s sum_p S(x_t - x_s - p) f_s` (`k = 0` dropped) at the
    /// targets (`None`: at the sources, coincident pairs skipped, self term included), into `out`.
    pub fn apply_stokeslet(
        &mut self,
        sources: &[[f64; 3]],
        forces: &[[f64; 3]],
        targets: Option<&[[f64; 3]]>,
        out: &mut [[f64; 3]],
    ) -> Result<()> {
        self.apply_part(EwaldPart::Total, sources, forces, None, targets, out)
    }

    /// The periodic stresslet sum `out_t = sum_s sum_p T(x_t - x_s - p) : f_s n_s` (zero mode per the
    /// options) at the targets (`None`: at the sources), into `out`.
    pub fn apply_stresslet(
        &mut self,
        sources: &[[f64; 3]],
        forces: &[[f64; 3]],
        normals: &[[f64; 3]],
        targets: Option<&[[f64; 3]]>,
        out: &mut [[f64; 3]],
    ) -> Result<()> {
        self.apply_part(
            EwaldPart::Total,
            sources,
            forces,
            Some(normals),
            targets,
            out,
        )
    }

    /// One part of the sum (real space with self term, k space, or both); `normals` is required for the
    /// stresslet and refused for the Stokeslet.
    pub fn apply_part(
        &mut self,
        part: EwaldPart,
        sources: &[[f64; 3]],
        forces: &[[f64; 3]],
        normals: Option<&[[f64; 3]]>,
        targets: Option<&[[f64; 3]]>,
        out: &mut [[f64; 3]],
    ) -> Result<()> {
        let t_all = Instant::now();
        check_finite("sources", sources)?;
        if let Some(tg) = targets {
            check_finite("targets", tg)?;
        }
        let nt = targets.map_or(sources.len(), <[_]>::len);
        self.check_strengths(sources.len(), nt, forces, normals, out)?;
        self.timings = PhaseTimings::default();
        out.fill([0.0; 3]);
        if sources.is_empty() || nt == 0 {
            return Ok(());
        }
        let mut own = std::mem::take(&mut self.own);
        let mut tm = PhaseTimings::default();
        self.fill_prepared(
            &mut own,
            sources,
            targets,
            part != EwaldPart::Fourier,
            part != EwaldPart::Real,
            false,
            &mut tm,
        );
        self.run_prepared(part, &own, sources, forces, normals, out, &mut tm);
        self.own = own;
        tm.total = t_all.elapsed().as_secs_f64();
        self.timings = tm;
        Ok(())
    }

    /// Prepares `sources` and `targets` (`None`: the sources) for [`EwaldPlan::apply_prepared`]: sorts
    /// them into the cell list and computes their window weights ([`PreparedPoints`]). The phase
    /// timings record the cell lists under `real_space` and the weights under `weights`.
    pub fn prepare(
        &mut self,
        sources: &[[f64; 3]],
        targets: Option<&[[f64; 3]]>,
    ) -> Result<PreparedPoints> {
        let mut prep = PreparedPoints::default();
        self.prepare_into(&mut prep, sources, targets)?;
        Ok(prep)
    }

    /// As [`EwaldPlan::prepare`], for [`EwaldPlan::apply_prepared_part`] with `part` only:
    /// [`EwaldPart::Fourier`] leaves out the real-space cell lists (about `100` of the `24 P + 100` bytes
    /// per point), [`EwaldPart::Real`] the window weights. Applying another part with these points is
    /// refused.
    pub fn prepare_part(
        &mut self,
        part: EwaldPart,
        sources: &[[f64; 3]],
        targets: Option<&[[f64; 3]]>,
    ) -> Result<PreparedPoints> {
        let t_all = Instant::now();
        check_finite("sources", sources)?;
        if let Some(tg) = targets {
            check_finite("targets", tg)?;
        }
        let mut prep = PreparedPoints::default();
        let mut tm = PhaseTimings::default();
        let (real, kspace) = (part != EwaldPart::Fourier, part != EwaldPart::Real);
        self.fill_prepared(&mut prep, sources, targets, real, kspace, true, &mut tm);
        tm.total = t_all.elapsed().as_secs_f64();
        self.timings = tm;
        Ok(prep)
    }

    /// As [`EwaldPlan::prepare`], refilling `prep` and reusing its buffers (no allocation when the
    /// point counts do not grow).
    pub fn prepare_into(
        &mut self,
        prep: &mut PreparedPoints,
        sources: &[[f64; 3]],
        targets: Option<&[[f64; 3]]>,
    ) -> Result<()> {
        let t_all = Instant::now();
        check_finite("sources", sources)?;
        if let Some(tg) = targets {
            check_finite("targets", tg)?;
        }
        let mut tm = PhaseTimings::default();
        self.fill_prepared(prep, sources, targets, true, true, true, &mut tm);
        tm.total = t_all.elapsed().as_secs_f64();
        self.timings = tm;
        Ok(())
    }

    /// The Stokeslet sum (`normals = None`) or the stresslet sum (`normals` given) over the prepared
    /// sources at the prepared targets, into `out` (length [`PreparedPoints::n_targets`]): the same
    /// result, bit for bit, as [`EwaldPlan::apply_stokeslet`] / [`EwaldPlan::apply_stresslet`] on the
    /// points `prep` was made from. Does not allocate after its first call at a given size.
    pub fn apply_prepared(
        &mut self,
        prep: &PreparedPoints,
        strengths: &[[f64; 3]],
        normals: Option<&[[f64; 3]]>,
        out: &mut [[f64; 3]],
    ) -> Result<()> {
        self.apply_prepared_part(EwaldPart::Total, prep, strengths, normals, out)
    }

    /// One part of [`EwaldPlan::apply_prepared`] (as [`EwaldPlan::apply_part`]).
    pub fn apply_prepared_part(
        &mut self,
        part: EwaldPart,
        prep: &PreparedPoints,
        strengths: &[[f64; 3]],
        normals: Option<&[[f64; 3]]>,
        out: &mut [[f64; 3]],
    ) -> Result<()> {
        let t_all = Instant::now();
        let key = self.prep_key();
        if prep.key != Some(key) {
            return Err(FmmError::InvalidParameter {
                name: "prepared points",
                value: match prep.key {
                    None => "empty (not made by prepare)".into(),
                    Some(k) => format!("{k:?}"),
                },
                allowed: format!(
                    "points prepared by a plan with the same box, cutoff and grid: {key:?}"
                ),
            });
        }
        if (part != EwaldPart::Fourier && !prep.real) || (part != EwaldPart::Real && !prep.kspace) {
            return Err(FmmError::InvalidParameter {
                name: "prepared points",
                value: format!(
                    "prepared for the {} part only",
                    if prep.real { "real-space" } else { "k-space" }
                ),
                allowed: format!("points prepared for the {part:?} part (EwaldPlan::prepare)"),
            });
        }
        let ns = prep.sources.len();
        self.check_strengths(ns, prep.n_targets, strengths, normals, out)?;
        self.timings = PhaseTimings::default();
        out.fill([0.0; 3]);
        if ns == 0 || prep.n_targets == 0 {
            return Ok(());
        }
        let mut tm = PhaseTimings::default();
        self.run_prepared(part, prep, &prep.sources, strengths, normals, out, &mut tm);
        tm.total = t_all.elapsed().as_secs_f64();
        self.timings = tm;
        Ok(())
    }

    fn prep_key(&self) -> PrepKey {
        PrepKey {
            lengths: self.bx.lengths,
            r_c: self.params.r_c,
            grid: self.params.grid,
            support: self.params.support,
            beta: self.params.beta,
            window: self.params.window,
        }
    }

    /// Checks the strengths against the plan's kernel and the point counts.
    fn check_strengths(
        &self,
        ns: usize,
        nt: usize,
        forces: &[[f64; 3]],
        normals: Option<&[[f64; 3]]>,
        out: &[[f64; 3]],
    ) -> Result<()> {
        check_len("forces", forces, ns)?;
        check_finite("forces", forces)?;
        match (self.kind, normals) {
            (KernelKind::Stokeslet, Some(_)) => {
                return Err(FmmError::Unsupported(
                    "normals given to a Stokeslet plan".into(),
                ));
            }
            (KernelKind::Stresslet, None) => {
                return Err(FmmError::Unsupported(
                    "a stresslet plan needs normals".into(),
                ));
            }
            (KernelKind::Stresslet, Some(n)) => {
                check_len("normals", n, ns)?;
                check_finite("normals", n)?;
            }
            _ => {}
        }
        check_len("out", out, nt)
    }

    /// Sorts the points into the cell list (`real`) and computes their window weights (`kspace`);
    /// `keep_sources` stores a copy of the sources (for a prepared set used without them).
    #[allow(clippy::too_many_arguments)]
    fn fill_prepared(
        &self,
        prep: &mut PreparedPoints,
        sources: &[[f64; 3]],
        targets: Option<&[[f64; 3]]>,
        real: bool,
        kspace: bool,
        keep_sources: bool,
        tm: &mut PhaseTimings,
    ) {
        prep.key = Some(self.prep_key());
        prep.real = real;
        prep.kspace = kspace;
        prep.sources.clear();
        if keep_sources {
            prep.sources.extend_from_slice(sources);
        }
        prep.n_targets = targets.map_or(sources.len(), <[_]>::len);
        prep.separate_targets = targets.is_some();
        if sources.is_empty() || prep.n_targets == 0 {
            return;
        }
        if real {
            let t = Instant::now();
            prep.cells.build(&self.bx, self.params.r_c, sources);
            if let Some(tg) = targets {
                prep.tcells.build(&prep.cells, tg);
            }
            tm.real_space += t.elapsed().as_secs_f64();
        }
        if kspace {
            let t = Instant::now();
            prep.src_w
                .compute(&self.bx, &self.geom, &self.window, sources);
            if let Some(tg) = targets {
                prep.tgt_w.compute(&self.bx, &self.geom, &self.window, tg);
            }
            tm.weights += t.elapsed().as_secs_f64();
        }
    }

    /// The sum over prepared points (inputs checked; `sources` as given, for the zero mode).
    #[allow(clippy::too_many_arguments)]
    fn run_prepared(
        &mut self,
        part: EwaldPart,
        prep: &PreparedPoints,
        sources: &[[f64; 3]],
        forces: &[[f64; 3]],
        normals: Option<&[[f64; 3]]>,
        out: &mut [[f64; 3]],
        tm: &mut PhaseTimings,
    ) {
        let xi = self.params.xi;
        if part != EwaldPart::Fourier {
            let t = Instant::now();
            let st = match normals {
                None => Strengths::Stokeslet(forces),
                Some(n) => Strengths::Stresslet(forces, n),
            };
            real_space_sum(
                &prep.cells,
                prep.separate_targets.then_some(&prep.tcells),
                &self.table,
                xi,
                st,
                self.opts.simd,
                &mut self.rscratch,
                out,
            );
            tm.real_space += t.elapsed().as_secs_f64();
        }
        if part != EwaldPart::Real {
            let tgt_w = prep.separate_targets.then_some(&prep.tgt_w);
            self.kspace_part(&prep.src_w, tgt_w, forces, normals, out, tm);
            if let (Some(n), StressletZeroMode::MeanDipole) = (normals, self.opts.zero_mode) {
                let mut m = [0.0; 3];
                for s in 0..sources.len() {
                    let fn_ =
                        forces[s][0] * n[s][0] + forces[s][1] * n[s][1] + forces[s][2] * n[s][2];
                    for d in 0..3 {
                        m[d] += sources[s][d] * fn_;
                    }
                }
                let c = 8.0 * std::f64::consts::PI / self.bx.volume();
                for o in out.iter_mut() {
                    for d in 0..3 {
                        o[d] += c * m[d];
                    }
                }
            }
        }
    }

    fn kspace_part(
        &mut self,
        src_w: &PointWeights,
        tgt_w: Option<&PointWeights>,
        forces: &[[f64; 3]],
        normals: Option<&[[f64; 3]]>,
        out: &mut [[f64; 3]],
        tm: &mut PhaseTimings,
    ) {
        let g = self.geom;
        let ns = src_w.len();
        match normals {
            None => {
                // the three force components in the sorted order, loaded in one parallel pass
                let t = Instant::now();
                self.qbuf.resize(3 * ns, 0.0);
                let (q0, rest) = self.qbuf.split_at_mut(ns);
                let (q1, q2) = rest.split_at_mut(ns);
                q0.par_chunks_mut(LOAD_CHUNK)
                    .zip(q1.par_chunks_mut(LOAD_CHUNK))
                    .zip(q2.par_chunks_mut(LOAD_CHUNK))
                    .zip(src_w.order.par_chunks(LOAD_CHUNK))
                    .for_each(|(((a, b), c), ord)| {
                        for (k, &o) in ord.iter().enumerate() {
                            let f = forces[o as usize];
                            a[k] = f[0];
                            b[k] = f[1];
                            c[k] = f[2];
                        }
                    });
                tm.spreading += t.elapsed().as_secs_f64();
                for c in 0..3 {
                    let t = Instant::now();
                    let q = &self.qbuf[c * ns..(c + 1) * ns];
                    spread(&g, src_w, q, &mut self.real);
                    fold(&g, &mut self.real);
                    tm.spreading += t.elapsed().as_secs_f64();
                    let t = Instant::now();
                    self.fft.forward_zy(&g, &mut self.real, &mut self.b[c]);
                    tm.fft += t.elapsed().as_secs_f64();
                }
                // the x transforms, the multiplier and the inverse x transforms in one pass
                let t = Instant::now();
                let ks = &self.ks;
                let mut zy: Vec<&mut [Complex64]> = self.b.iter_mut().map(|v| &mut v[..]).collect();
                self.fft.x_fused(&mut zy, 3, |l0, ins, outs| {
                    ks.stokeslet_lines(l0, ins, outs)
                });
                tm.kspace += t.elapsed().as_secs_f64();
            }
            Some(n) => {
                // the z and y transforms of the six dipole components into `b`, then
                // one pass over them line chunk by line chunk (`Fft3d::x_fused`): their x transforms,
                // the multiplier and the inverse x transforms of the three velocity components,
                // written over `b[0..3]`; no spectrum is stored whole or transposed
                // the six components in the sorted order, loaded in one parallel pass (one random
                // access to the forces and normals per point instead of six)
                let t = Instant::now();
                self.qbuf.resize(6 * ns, 0.0);
                {
                    let mut comps: Vec<&mut [f64]> = self.qbuf.chunks_mut(ns).collect();
                    let [c0, c1, c2, c3, c4, c5] = &mut comps[..] else {
                        unreachable!("six chunks of ns")
                    };
                    c0.par_chunks_mut(LOAD_CHUNK)
                        .zip(c1.par_chunks_mut(LOAD_CHUNK))
                        .zip(c2.par_chunks_mut(LOAD_CHUNK))
                        .zip(c3.par_chunks_mut(LOAD_CHUNK))
                        .zip(c4.par_chunks_mut(LOAD_CHUNK))
                        .zip(c5.par_chunks_mut(LOAD_CHUNK))
                        .zip(src_w.order.par_chunks(LOAD_CHUNK))
                        .for_each(|((((((a0, a1), a2), a3), a4), a5), ord)| {
                            for (k, &o) in ord.iter().enumerate() {
                                let o = o as usize;
                                let q = stresslet::symmetric_dipole(forces[o], n[o]);
                                a0[k] = q[0];
                                a1[k] = q[1];
                                a2[k] = q[2];
                                a3[k] = q[3];
                                a4[k] = q[4];
                                a5[k] = q[5];
                            }
                        });
                }
                tm.spreading += t.elapsed().as_secs_f64();
                for c in 0..6 {
                    let t = Instant::now();
                    spread(&g, src_w, &self.qbuf[c * ns..(c + 1) * ns], &mut self.real);
                    fold(&g, &mut self.real);
                    tm.spreading += t.elapsed().as_secs_f64();
                    let t = Instant::now();
                    self.fft.forward_zy(&g, &mut self.real, &mut self.b[c]);
                    tm.fft += t.elapsed().as_secs_f64();
                }
                // the x transforms of the six, the multiplier and the inverse x transforms of the
                // three velocity components in one pass, written over `b[0..3]`
                let t = Instant::now();
                let ks = &self.ks;
                let mut zy: Vec<&mut [Complex64]> = self.b.iter_mut().map(|v| &mut v[..]).collect();
                self.fft.x_fused(&mut zy, 3, |l0, ins, outs| {
                    ks.stresslet_lines(l0, ins, outs)
                });
                tm.kspace += t.elapsed().as_secs_f64();
            }
        }
        let pw = tgt_w.unwrap_or(src_w);
        let nt = pw.len();
        self.gbuf.resize(3 * nt, 0.0);
        for j in 0..3 {
            let t = Instant::now();
            // the x transforms are done (`x_fused`)
            self.fft.inverse_zy(&g, &mut self.b[j], &mut self.real);
            tm.fft += t.elapsed().as_secs_f64();
            let t = Instant::now();
            unfold(&g, &mut self.real);
            gather(&g, pw, &self.real, &mut self.gbuf[j * nt..(j + 1) * nt]);
            tm.gathering += t.elapsed().as_secs_f64();
        }
        // back to the targets' order, the three components in one pass
        let t = Instant::now();
        let (g0, rest) = self.gbuf.split_at(nt);
        let (g1, g2) = rest.split_at(nt);
        for (k, &o) in pw.order.iter().enumerate() {
            let u = &mut out[o as usize];
            u[0] += g0[k];
            u[1] += g1[k];
            u[2] += g2[k];
        }
        tm.gathering += t.elapsed().as_secs_f64();
    }
}
