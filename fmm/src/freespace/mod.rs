//! Free-space Stokeslet sums by spectral Ewald with a truncated Green's function (af Klinteberg,
//! Shamshirgar and Tornberg 2017, "Fast Ewald summation for free-space Stokes potentials", Res. Math.
//! Sci. 4:1; Vico, Greengard and Ferrando 2016, J. Comput. Phys. 323, 191-203).
//!
//! `u_i(x_t) = sum_s S_ij(x_t - x_s) f_j` with `S_ij(r) = delta_ij/r + r_i r_j/r^3` (no periodic images,
//! no `1/(8 pi mu)`), coincident pairs skipped, targets apart from the sources.
//!
//! ## Method
//!
//! Hasimoto's split `S = S^R(xi) + S^F(xi)` as in the periodic plan ([`crate::ewald`]):
//!
//! - the real-space part `S^R` (erfc-screened, short range) is summed within the cutoff `r_c` with the
//!   periodic plan's cell list and pair sums, in a periodic box of sides `L_d + r_c` around the points'
//!   bounding box (sides `L_d`), so that no periodic image is within the cutoff: a free-space sum;
//! - the smooth part `S^F = S * h` (`h` the screening function, transform
//!   `H(k) = (1 + k^2/(4 xi^2)) e^{-k^2/(4 xi^2)}`) is needed only at separations up to the diagonal `D`
//!   of the bounding box. There `S` may be replaced by the truncated Stokeslet `S_R` of
//!   [`truncated`] (`R = D + delta`), whose transform `(k k - k^2 I) B_R^(k)` is smooth and finite at
//!   `k = 0`. `S_R^F = S_R * h` equals `S^F` for `r < R - delta` and vanishes beyond `R + delta`, both to
//!   the Gaussian tails of `h` over the margin `delta` ([`params`]). Its periodic sum with period
//!   `T_d >= L_d + R + delta` then equals the free-space sum at every target (the images `p != 0` of the
//!   sources are at least `R + delta` away), and by Poisson summation that periodic sum is the lattice
//!   sum `(1/V_T) sum_k S_R^F^(k) f^(k) e^{i k x}` over `k = 2 pi n/T`, evaluated exactly as the periodic
//!   plan does it: spreading with the ES window, FFT, scaling by
//!   `W(k) = -H(k) B_R^(|k|) (k^2 I - k k)/(V_T F(k)^2)` (the periodic multiplier
//!   `8 pi H (k^2 I - k k)/k^4` with `-8 pi/k^4 -> B_R^`), inverse FFT and gathering. The `k = 0` mode
//!   is exactly zero (`k^2 I - k k = 0` while `B_R^(0) = pi R^4` is finite): unlike the periodic sum, a net
//!   force is not dropped; the long-range part sits in the modes `k ~ 1/R`.
//!
//! In a cube of side `L` the period is `T = (1 + sqrt 3) L + 2 delta`, about 20 times the grid points of
//! a periodic sum in the same box at the same resolution. (Vico's 4x oversampled precomputation, which
//! brings the padding down to 2x, is not done.)
//!
//! ## Errors and margins
//!
//! The parts' estimates (real space, Fourier truncation, window, Green's function truncation) and the
//! margin `delta` are derived in [`params`]; each is held to a quarter of the tolerance's square.
//!
//! Plan once, apply many: [`FreeSpacePlan::new`] takes the source and target positions (fixed for the
//! plan: the cell lists and window weights are computed once), chooses the parameters, plans the FFTs
//! and tabulates the multiplier; [`FreeSpacePlan::apply_stokeslet`] takes strengths and does not
//! allocate after its first call. Points that move within a box of the planned sides (planned with
//! [`FreeSpacePlan::parameters_in`] in a box larger than the points') are re-bound by
//! [`FreeSpacePlan::set_points`], which rebuilds only the cell lists and window weights. The stresslet
//! is not provided.

pub mod params;
pub mod truncated;

use std::time::Instant;

use rayon::prelude::{IndexedParallelIterator, ParallelIterator, ParallelSliceMut};
use rustfft::num_complex::Complex64;

pub use params::{FreeSpaceErrorEstimate, FreeSpaceOptions, FreeSpaceParams};

use crate::error::{FmmError, Result, check_finite, check_len};
use crate::ewald::PhaseTimings;
use crate::ewald::fft3d::Fft3d;
use crate::ewald::gather::{gather, unfold};
use crate::ewald::kspace::KSpace;
use crate::ewald::realspace::{CellList, RealScratch, Strengths, TargetCells, real_space_sum};
use crate::ewald::spread::{GridGeometry, PointWeights, fold, spread};
use crate::ewald::window::Window;
use crate::kernels::radial::RadialTable;
use crate::periodic_box::PeriodicBox;

/// Targets sampled to count the real-space pairs for the cost model.
const SAMPLE_TARGETS: usize = 48;
/// Sources sampled (at most) to count the real-space pairs.
const SAMPLE_SOURCES: usize = 24_000;

/// A free-space spectral Ewald plan for the Stokeslet over fixed sources and targets (module docs).
pub struct FreeSpacePlan {
    opts: FreeSpaceOptions,
    params: FreeSpaceParams,
    n_sources: usize,
    n_targets: usize,
    geom: GridGeometry,
    fft: Fft3d,
    /// `-H(k) B_R^(|k|) e(k)/V_T` per mode, layout `[y][kz][x]` as the spectra.
    mult: Vec<f64>,
    k: [Vec<f64>; 3],
    real: Vec<f64>,
    a: Vec<Complex64>,
    b: Vec<Vec<Complex64>>,
    cells: CellList,
    tcells: TargetCells,
    table: RadialTable,
    rscratch: RealScratch,
    src_w: PointWeights,
    tgt_w: PointWeights,
    qbuf: Vec<f64>,
    gbuf: Vec<f64>,
    timings: PhaseTimings,
}

impl std::fmt::Debug for FreeSpacePlan {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FreeSpacePlan")
            .field("params", &self.params)
            .field("n_sources", &self.n_sources)
            .field("n_targets", &self.n_targets)
            .finish()
    }
}

impl FreeSpacePlan {
    /// Plans the free-space Stokeslet sum from `sources` to `targets` (both fixed for the plan) to the
    /// options' tolerance: chooses the parameters ([`params`]), builds the cell lists and window weights,
    /// plans the FFTs and tabulates the multiplier. Refuses non-finite positions and empty point sets.
    pub fn new(
        sources: &[[f64; 3]],
        targets: &[[f64; 3]],
        options: FreeSpaceOptions,
    ) -> Result<Self> {
        let params = Self::parameters(sources, targets, &options)?;
        Self::with_parameters(sources, targets, options, params)
    }

    /// The parameters [`FreeSpacePlan::new`] would choose, without building the plan (for a caller that
    /// compares the modelled cost with another method's).
    pub fn parameters(
        sources: &[[f64; 3]],
        targets: &[[f64; 3]],
        options: &FreeSpaceOptions,
    ) -> Result<FreeSpaceParams> {
        check_points(sources, targets)?;
        let (lo, hi) = bounding_box(sources, targets);
        Self::parameters_in(sources, targets, lo, hi, options)
    }

    /// The parameters for the points planned in the box `[lo, hi]`, which must hold every source and
    /// target (a box larger than the points' own lets the plan be reused by [`FreeSpacePlan::set_points`]
    /// while the points move inside it). The errors and the grid depend on the box only, the choice among
    /// them on the box and the points' pair counts (cost model).
    pub fn parameters_in(
        sources: &[[f64; 3]],
        targets: &[[f64; 3]],
        lo: [f64; 3],
        hi: [f64; 3],
        options: &FreeSpaceOptions,
    ) -> Result<FreeSpaceParams> {
        check_points(sources, targets)?;
        let (plo, phi) = bounding_box(sources, targets);
        if (0..3).any(|d| {
            !(lo[d].is_finite() && hi[d].is_finite() && lo[d] <= plo[d] && phi[d] <= hi[d])
        }) {
            return Err(FmmError::InvalidParameter {
                name: "planning box",
                value: format!("[{lo:?}, {hi:?}]"),
                allowed: format!(
                    "finite corners around the points' bounding box [{plo:?}, {phi:?}]"
                ),
            });
        }
        let hist = PairHistogram::new(sources, targets, lo, hi);
        let pairs = |r: f64| hist.mean_within(r);
        params::select(
            &params::PointSet {
                lo,
                hi,
                n_sources: sources.len(),
                n_targets: targets.len(),
                pairs: &pairs,
            },
            options,
        )
    }

    /// A plan with the given parameters (an expert's override of [`FreeSpacePlan::parameters`]; the
    /// boxes must hold the points as [`params`] describes, which is not checked).
    pub fn with_parameters(
        sources: &[[f64; 3]],
        targets: &[[f64; 3]],
        opts: FreeSpaceOptions,
        params: FreeSpaceParams,
    ) -> Result<Self> {
        if !(3..=16).contains(&params.support) {
            return Err(FmmError::InvalidParameter {
                name: "support",
                value: params.support.to_string(),
                allowed: "an integer in [3, 16]".into(),
            });
        }
        if params.grid.iter().any(|&m| !(8..=4096).contains(&m)) {
            return Err(FmmError::InvalidParameter {
                name: "grid",
                value: format!("{:?}", params.grid),
                allowed: "sizes in [8, 4096]".into(),
            });
        }
        let fft_box = PeriodicBox::new(params.fft_box)?;
        let real_box = PeriodicBox::new(params.real_box)?;
        let geom = GridGeometry::new(&fft_box, params.grid, params.support);
        let window = Window::new(params.support, params.beta);
        let fft = Fft3d::new(params.grid);
        let (mult, k) = multiplier(&fft_box, &params, &window, fft.mzc());
        let cl = fft.complex_len();
        let mut cells = CellList::default();
        cells.build(&real_box, params.r_c, sources);
        let mut tcells = TargetCells::default();
        tcells.build(&cells, targets);
        let mut src_w = PointWeights::default();
        src_w.compute(&fft_box, &geom, &window, sources);
        let mut tgt_w = PointWeights::default();
        tgt_w.compute(&fft_box, &geom, &window, targets);
        Ok(FreeSpacePlan {
            table: RadialTable::stokeslet(params.xi, params.r_c),
            opts,
            n_sources: sources.len(),
            n_targets: targets.len(),
            real: vec![0.0; geom.len()],
            a: vec![Complex64::default(); cl],
            b: (0..3).map(|_| vec![Complex64::default(); cl]).collect(),
            geom,
            fft,
            mult,
            k,
            cells,
            tcells,
            rscratch: RealScratch::default(),
            qbuf: Vec::with_capacity(sources.len()),
            gbuf: Vec::with_capacity(targets.len()),
            src_w,
            tgt_w,
            params,
            timings: PhaseTimings::default(),
        })
    }

    /// Re-binds the plan to moved points (any numbers of sources and targets): rebuilds the cell lists
    /// and the window weights and keeps the grid, the FFT plans and the multiplier table. The result is
    /// bit for bit that of a new plan with the same parameters ([`FreeSpacePlan::with_parameters`]) over
    /// these points. Refuses non-finite or empty point sets and points whose bounding box is larger, in
    /// some dimension, than the planned box `[params.lo, params.hi]` (the sum would then see periodic
    /// images; make a new plan). Where the box lies does not matter (the grids are periodic).
    pub fn set_points(&mut self, sources: &[[f64; 3]], targets: &[[f64; 3]]) -> Result<()> {
        check_points(sources, targets)?;
        if !self.fits(sources, targets) {
            let (lo, hi) = bounding_box(sources, targets);
            return Err(FmmError::InvalidParameter {
                name: "points",
                value: format!("bounding box [{lo:?}, {hi:?}]"),
                allowed: format!(
                    "a box of sides at most the planned {:?}",
                    std::array::from_fn::<f64, 3, _>(|d| self.params.hi[d] - self.params.lo[d])
                ),
            });
        }
        let p = &self.params;
        let fft_box = PeriodicBox::new(p.fft_box)?;
        let real_box = PeriodicBox::new(p.real_box)?;
        let window = Window::new(p.support, p.beta);
        self.cells.build(&real_box, p.r_c, sources);
        self.tcells.build(&self.cells, targets);
        self.src_w.compute(&fft_box, &self.geom, &window, sources);
        self.tgt_w.compute(&fft_box, &self.geom, &window, targets);
        self.n_sources = sources.len();
        self.n_targets = targets.len();
        Ok(())
    }

    /// Whether the points' bounding box fits the planned box (sides no larger), so that
    /// [`FreeSpacePlan::set_points`] accepts them.
    pub fn fits(&self, sources: &[[f64; 3]], targets: &[[f64; 3]]) -> bool {
        let (lo, hi) = bounding_box(sources, targets);
        (0..3).all(|d| hi[d] - lo[d] <= self.params.hi[d] - self.params.lo[d])
    }

    /// The chosen parameters and their predicted errors.
    pub fn params(&self) -> &FreeSpaceParams {
        &self.params
    }

    /// The options the plan was made with.
    pub fn options(&self) -> &FreeSpaceOptions {
        &self.opts
    }

    /// Number of sources.
    pub fn n_sources(&self) -> usize {
        self.n_sources
    }

    /// Number of targets.
    pub fn n_targets(&self) -> usize {
        self.n_targets
    }

    /// Phase timings of the last apply (wall-clock seconds; `weights` stays zero: computed at plan time).
    pub fn timings(&self) -> PhaseTimings {
        self.timings
    }

    /// Bytes held by the grids, the multiplier, the cell lists and the window weights.
    pub fn memory_bytes(&self) -> usize {
        self.real.capacity() * 8
            + (self.a.capacity() + self.b.iter().map(Vec::capacity).sum::<usize>()) * 16
            + self.mult.capacity() * 8
            + self.cells.bytes()
            + self.tcells.bytes()
            + self.src_w.bytes()
            + self.tgt_w.bytes()
            + self.rscratch.bytes()
    }

    /// The free-space Stokeslet sum `out_t = sum_s S(x_t - x_s) f_s` at the plan's targets (coincident
    /// pairs skipped), into `out` (length [`FreeSpacePlan::n_targets`]).
    pub fn apply_stokeslet(&mut self, forces: &[[f64; 3]], out: &mut [[f64; 3]]) -> Result<()> {
        let t_all = Instant::now();
        check_len("forces", forces, self.n_sources)?;
        check_finite("forces", forces)?;
        check_len("out", out, self.n_targets)?;
        out.fill([0.0; 3]);
        let mut tm = PhaseTimings::default();
        let t = Instant::now();
        real_space_sum(
            &self.cells,
            Some(&self.tcells),
            &self.table,
            self.params.xi,
            Strengths::Stokeslet(forces),
            self.opts.simd,
            &mut self.rscratch,
            out,
        );
        tm.real_space = t.elapsed().as_secs_f64();
        self.kspace_part(forces, out, &mut tm);
        tm.total = t_all.elapsed().as_secs_f64();
        self.timings = tm;
        Ok(())
    }

    fn kspace_part(&mut self, forces: &[[f64; 3]], out: &mut [[f64; 3]], tm: &mut PhaseTimings) {
        let g = self.geom;
        self.qbuf.resize(self.src_w.len(), 0.0);
        for c in 0..3 {
            let t = Instant::now();
            for (q, &o) in self.qbuf.iter_mut().zip(&self.src_w.order) {
                *q = forces[o as usize][c];
            }
            spread(&g, &self.src_w, &self.qbuf, &mut self.real);
            fold(&g, &mut self.real);
            tm.spreading += t.elapsed().as_secs_f64();
            let t = Instant::now();
            self.fft
                .forward(&g, &mut self.real, &mut self.a, &mut self.b[c]);
            tm.fft += t.elapsed().as_secs_f64();
        }
        let t = Instant::now();
        self.scale();
        tm.kspace += t.elapsed().as_secs_f64();
        self.gbuf.resize(self.tgt_w.len(), 0.0);
        for j in 0..3 {
            let t = Instant::now();
            self.fft
                .inverse(&g, &mut self.b[j], &mut self.a, &mut self.real);
            tm.fft += t.elapsed().as_secs_f64();
            let t = Instant::now();
            unfold(&g, &mut self.real);
            gather(&g, &self.tgt_w, &self.real, &mut self.gbuf);
            for (v, &o) in self.gbuf.iter().zip(&self.tgt_w.order) {
                out[o as usize][j] += *v;
            }
            tm.gathering += t.elapsed().as_secs_f64();
        }
    }

    /// `W = c(k) (k^2 I - k k) g^` in place on the three force spectra.
    fn scale(&mut self) {
        let m1 = self.params.grid[0];
        let mzc = self.fft.mzc();
        let cs = mzc * m1;
        let (b0, rest) = self.b.split_at_mut(1);
        let (b1, b2) = rest.split_at_mut(1);
        let (mult, k) = (&self.mult, &self.k);
        b0[0]
            .par_chunks_mut(cs)
            .zip(b1[0].par_chunks_mut(cs))
            .zip(b2[0].par_chunks_mut(cs))
            .zip(mult.par_chunks(cs))
            .enumerate()
            .for_each(|(y, (((c0, c1), c2), cm))| {
                let ky = k[1][y];
                for z in 0..mzc {
                    let kz = k[2][z];
                    for x in 0..m1 {
                        let i = z * m1 + x;
                        let kv = [k[0][x], ky, kz];
                        let k2 = kv[0] * kv[0] + kv[1] * kv[1] + kv[2] * kv[2];
                        let c = cm[i];
                        let gv = [c0[i], c1[i], c2[i]];
                        let kg = gv[0] * kv[0] + gv[1] * kv[1] + gv[2] * kv[2];
                        c0[i] = (gv[0] * k2 - kg * kv[0]) * c;
                        c1[i] = (gv[1] * k2 - kg * kv[1]) * c;
                        c2[i] = (gv[2] * k2 - kg * kv[2]) * c;
                    }
                }
            });
    }
}

use rayon::prelude::ParallelSlice;

/// Refuses non-finite positions and empty point sets.
fn check_points(sources: &[[f64; 3]], targets: &[[f64; 3]]) -> Result<()> {
    check_finite("sources", sources)?;
    check_finite("targets", targets)?;
    for (name, set) in [("sources", sources), ("targets", targets)] {
        if set.is_empty() {
            return Err(FmmError::InvalidParameter {
                name,
                value: "0 points".into(),
                allowed: "at least one point".into(),
            });
        }
    }
    Ok(())
}

/// The bounding box `(lo, hi)` of the sources and targets together (infinite corners, `lo > hi`, when
/// both are empty).
pub fn bounding_box(sources: &[[f64; 3]], targets: &[[f64; 3]]) -> ([f64; 3], [f64; 3]) {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for p in sources.iter().chain(targets) {
        for d in 0..3 {
            lo[d] = lo[d].min(p[d]);
            hi[d] = hi[d].max(p[d]);
        }
    }
    (lo, hi)
}

/// The scalar multiplier `c(k) = -H(k) B_R^(|k|) e1 e2 e3/V_T` of every mode (layout `[y][kz][x]`) and
/// the per-dimension wavenumbers, with `e_d = e^{-k_d^2/(4 xi^2)}/F_d(k_d h_d)^2` (zero at the Nyquist
/// index) of the periodic plan ([`crate::ewald::kspace::KSpace`]).
fn multiplier(
    bx: &PeriodicBox,
    p: &FreeSpaceParams,
    win: &Window,
    mzc: usize,
) -> (Vec<f64>, [Vec<f64>; 3]) {
    let m = p.grid;
    let xi = p.xi;
    let KSpace { k, e, .. } = KSpace::new(bx, m, xi, win);
    debug_assert_eq!(k[2].len(), mzc);
    let inv_v = 1.0 / bx.volume();
    let cs = mzc * m[0];
    let mut mult = vec![0.0; m[1] * cs];
    mult.par_chunks_mut(cs).enumerate().for_each(|(y, ch)| {
        for z in 0..mzc {
            for x in 0..m[0] {
                let k2 = k[0][x] * k[0][x] + k[1][y] * k[1][y] + k[2][z] * k[2][z];
                let s = k2 / (4.0 * xi * xi);
                let ee = e[0][x] * e[1][y] * e[2][z];
                ch[z * m[0] + x] = if ee == 0.0 {
                    0.0
                } else {
                    -(1.0 + s)
                        * ee
                        * truncated::biharmonic_truncated(k2.sqrt(), p.truncation_radius)
                        * inv_v
                };
            }
        }
    });
    (mult, k)
}

/// Histogram of target-source distances on a sample, in logarithmic bins: the mean number of sources
/// within `r` of a target, for the cost model.
struct PairHistogram {
    r0: f64,
    inv_dl: f64,
    cum: Vec<f64>,
}

impl PairHistogram {
    const BINS: usize = 96;

    fn new(sources: &[[f64; 3]], targets: &[[f64; 3]], lo: [f64; 3], hi: [f64; 3]) -> Self {
        let diag = (0..3)
            .map(|d| (hi[d] - lo[d]).powi(2))
            .sum::<f64>()
            .sqrt()
            .max(f64::MIN_POSITIVE);
        let r0 = 1e-5 * diag;
        let dl = (diag / r0).ln() / Self::BINS as f64;
        let ts = targets.len().div_ceil(SAMPLE_TARGETS);
        let ss = sources.len().div_ceil(SAMPLE_SOURCES);
        let mut hist = vec![0.0; Self::BINS + 1];
        let mut nt = 0usize;
        for t in targets.iter().step_by(ts) {
            nt += 1;
            for s in sources.iter().step_by(ss) {
                let r =
                    ((t[0] - s[0]).powi(2) + (t[1] - s[1]).powi(2) + (t[2] - s[2]).powi(2)).sqrt();
                let b = if r <= r0 {
                    0
                } else {
                    (((r / r0).ln() / dl) as usize + 1).min(Self::BINS)
                };
                hist[b] += 1.0;
            }
        }
        // counts per target and per source of the full set
        let w = ss as f64 / nt.max(1) as f64;
        let mut cum = vec![0.0; Self::BINS + 1];
        let mut acc = 0.0;
        for (c, h) in cum.iter_mut().zip(&hist) {
            acc += h * w;
            *c = acc;
        }
        PairHistogram {
            r0,
            inv_dl: 1.0 / dl,
            cum,
        }
    }

    /// Mean number of sources within `r` of a target (bin resolution, rounded up).
    fn mean_within(&self, r: f64) -> f64 {
        if r <= self.r0 {
            return self.cum[0];
        }
        let b = (((r / self.r0).ln() * self.inv_dl) as usize + 1).min(Self::BINS);
        self.cum[b]
    }
}
