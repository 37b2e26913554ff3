//! The distributed spectral Ewald sum ([`DistEwaldPlan`]): the multi-rank sibling of
//! [`crate::ewald::EwaldPlan`], with the same parameters for the same tolerance and box, over any
//! [`Comm`] and with rayon threads inside each rank.
//!
//! ## Ownership contract
//!
//! Each rank hands in *any* subset of the points (for example the vertices of the objects it owns); the
//! sources and targets of all ranks together are the sum's point sets. The result for a target is returned
//! on the rank that handed the target in, in that rank's order (`out[i]` belongs to `targets[i]`, or to
//! `sources[i]` when the targets are the sources). Internally the points are owned by x-slabs: a point
//! with grid coordinate `t = (x mod L1)/h1` belongs to the rank whose FFT slab holds the plane
//! `floor(t)` ([`super::DistFft3d::local_x`]). Points that are already on their owner do not move.
//!
//! ## One apply (every step a collective, in this order on every rank)
//!
//! 1. Input checks on each rank, then [`Comm::agree`]: a bad length or a NaN on any rank stops every rank
//!    with the same error.
//! 2. Migration of the sources (and targets) to their slab owners (all-to-all-v).
//! 3. Real space: every source image within `r_c` (plus a round-off margin) of another slab is sent to that
//!    slab's owner as a ghost; each owner sums over its own sources and ghosts for its targets with the
//!    single-node real-space code (`DistEwaldPlan::real_space`; no ghosts when one rank owns every plane).
//! 4. k space (single-node spreading, gathering and window weights on one padded local grid per
//!    component): each owner spreads its sources onto its slab plus ghost planes, folds y and z, sends the
//!    ghost planes to their owners which add them ([`super::halo`]); distributed forward FFT per component;
//!    k-space scaling on the rank's spectrum rows; inverse FFT of the three velocity components; the ghost
//!    planes travel back; each owner unfolds and gathers at its targets.
//! 5. The results travel back to the ranks that handed the targets in.
//!
//! ## Determinism
//!
//! No step depends on thread scheduling (spreading is parallel over output planes, sums run in a fixed
//! order, received data are added in rank order), so the same rank and thread counts give bit-identical
//! results. Different rank counts change only the order of floating-point additions (the real-space
//! neighbour order, the fold of ghost planes), so the results agree with the single-node plan to
//! round-off: relative differences of order `eps` times the ratio of the parts to the total.

use rustfft::num_complex::Complex64;

use super::clock::Stamp;
use super::halo::PlaneHalo;
use super::migrate::Migration;
use super::slab_cells::SlabCells;
use super::slab_grid::{SlabGeometry, fold_yz, grid_coordinate, slab_weights, unfold_yz};
use super::slab_kspace::SlabKSpace;
use super::{DistError, DistFft3d, Result, SlabPartition};
use crate::StressletZeroMode;
use crate::comm::Comm;
use crate::direct::EwaldPart;
use crate::error::FmmError;
use crate::ewald::gather::gather;
use crate::ewald::params::{EwaldOptions, EwaldParams, select};
use crate::ewald::realspace::{CellList, RealScratch, Strengths, TargetCells, real_space_sum};
use crate::ewald::spread::{PointWeights, spread};
use crate::ewald::window::Window;
use crate::kernels::radial::RadialTable;
use crate::kernels::{KernelKind, stresslet};
use crate::periodic_box::PeriodicBox;

/// Seconds of the phases of this rank's last apply, wall clock ([`DistEwaldPlan::timings`]) or process
/// CPU time ([`DistEwaldPlan::cpu_timings`]); exchanges include waiting for other ranks.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DistTimings {
    /// Input checks and their agreement.
    pub checks: f64,
    /// Migration of sources and targets to their owners.
    pub migrate: f64,
    /// Exchange of the real-space ghost sources.
    pub ghosts: f64,
    /// Real-space sum (cell list build and pairs).
    pub real_space: f64,
    /// Window weights of sources and targets.
    pub weights: f64,
    /// Spreading and the y-z fold.
    pub spreading: f64,
    /// Ghost planes to their owners (fold) and back (unfold).
    pub halo: f64,
    /// Local work of the FFTs (line transforms, packing).
    pub fft_local: f64,
    /// The FFT transposes (all-to-all), including waiting.
    pub fft_exchange: f64,
    /// k-space scaling.
    pub kspace: f64,
    /// The y-z unfold and gathering.
    pub gathering: f64,
    /// Results back to the ranks that handed the targets in.
    pub return_results: f64,
    /// The whole apply.
    pub total: f64,
}

/// Bytes this rank sent to other ranks in its last apply, by phase (data sent to itself not counted).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct CommVolume {
    /// Migration of sources and targets to their owners (and the counts).
    pub migrate: usize,
    /// Real-space ghost sources.
    pub ghosts: usize,
    /// Ghost planes to their owners after spreading.
    pub fold: usize,
    /// FFT transposes, forward and inverse.
    pub fft: usize,
    /// Ghost planes back to the spreading ranks before gathering.
    pub unfold: usize,
    /// Results back to the ranks that handed the targets in.
    pub return_results: usize,
}

impl CommVolume {
    /// All phases together.
    pub fn total(&self) -> usize {
        self.migrate + self.ghosts + self.fold + self.fft + self.unfold + self.return_results
    }
}

/// A spectral Ewald plan distributed over the ranks of a communicator (module docs).
pub struct DistEwaldPlan {
    bx: PeriodicBox,
    kind: KernelKind,
    opts: EwaldOptions,
    params: EwaldParams,
    rank: usize,
    size: usize,
    xs: SlabPartition,
    fft: DistFft3d,
    geo: SlabGeometry,
    window: Window,
    ks: SlabKSpace,
    halo: PlaneHalo,
    /// Fallback real-space list (slabs whose list with its ghosts spans more than `L1 - r_c`).
    cells: SlabCells,
    /// The single-node real-space machinery (cell rows, tabulated radial factors, AVX-512 pair sums).
    rs: RealSpace,
    /// The radial factors of the real-space kernel at `xi` up to `r_c`.
    table: RadialTable,
    src_w: PointWeights,
    tgt_w: PointWeights,
    /// Sort keys of the weights (scratch).
    keys: Vec<(u64, u32)>,
    /// One sorted strength component (scratch).
    qbuf: Vec<f64>,
    /// One gathered component (scratch).
    gbuf: Vec<f64>,
    /// Local grid `[c][l][y][z]`.
    grid: Vec<f64>,
    /// Per component, this rank's spectrum rows.
    spec: Vec<Vec<Complex64>>,
    timings: DistTimings,
    cpu: DistTimings,
    volume: CommVolume,
}

impl std::fmt::Debug for DistEwaldPlan {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("DistEwaldPlan")
            .field("box", &self.bx)
            .field("kernel", &self.kind)
            .field("params", &self.params)
            .field("rank", &self.rank)
            .field("size", &self.size)
            .finish()
    }
}

/// The single-node real-space sum ([`crate::ewald::realspace`]) reused on a slab: the radial table of the
/// kernel, the source cell list, the target cells and the scratch.
#[derive(Default)]
struct RealSpace {
    list: CellList,
    tcells: TargetCells,
    scratch: RealScratch,
    f: Vec<[f64; 3]>,
    n: Vec<[f64; 3]>,
    pos: Vec<[f64; 3]>,
    tpos: Vec<[f64; 3]>,
}

/// Owned points of one apply: original positions, the real-space coordinates, strengths.
#[derive(Default)]
struct Owned {
    /// Positions as handed in (the window weights are computed from them, as on one node).
    pos: Vec<[f64; 3]>,
    /// `[x_r, y, z]`: x consistent with the slab (`t h`, `0 <= x_r < L1`), y and z wrapped.
    cell_pos: Vec<[f64; 3]>,
    /// `[f, n]` (`n` zero for the Stokeslet).
    strength: Vec<[f64; 6]>,
}

/// `x_r` with `x_r/h` the grid coordinate: the wrapped x, moved below 0 when the grid coordinate was
/// reduced from `M1` to 0 by round-off.
#[inline]
fn slab_x(x: f64, l: f64, h: f64, m: usize) -> f64 {
    let mut w = x.rem_euclid(l);
    if w / h >= m as f64 {
        w -= l;
    }
    w
}

impl DistEwaldPlan {
    /// Plans the sum of `kernel` in `bx` to the options' tolerance over the ranks of `comm` (a
    /// collective). The parameters are those of [`crate::ewald::EwaldPlan::new`] for the same options
    /// (with `n_sources_hint` the global number of sources); options that differ between ranks, or that
    /// the parameter selection refuses, stop every rank with the same error.
    pub fn new<C: Comm + ?Sized>(
        comm: &C,
        bx: &PeriodicBox,
        kernel: KernelKind,
        options: EwaldOptions,
    ) -> Result<Self> {
        let sel = select(bx, kernel, &options);
        comm.agree(sel.as_ref().map(|_| ()).map_err(|e| e.to_string()))?;
        let params = sel.map_err(DistError::Fmm)?;
        // Every rank must plan the same grid: compare with rank 0's parameters, bit for bit.
        let mine = [
            params.xi,
            params.r_c,
            params.grid[0] as f64,
            params.grid[1] as f64,
            params.grid[2] as f64,
            params.support as f64,
            params.beta,
            bx.lengths[0],
            bx.lengths[1],
            bx.lengths[2],
        ];
        let mut root = mine;
        comm.broadcast_f64(0, &mut root)?;
        let same = mine
            .iter()
            .zip(&root)
            .all(|(a, b)| a.to_bits() == b.to_bits());
        comm.agree(if same {
            Ok(())
        } else {
            Err(format!(
                "the box or the Ewald options differ from rank 0's: this rank has box {:?}, xi {}, r_c {}, \
                 grid {:?}, P {}; rank 0 has box {:?}, xi {}, r_c {}, grid {:?}, P {}",
                bx.lengths,
                params.xi,
                params.r_c,
                params.grid,
                params.support,
                &root[7..10],
                root[0],
                root[1],
                &root[2..5],
                root[5]
            ))
        })?;
        let (rank, size) = (comm.rank(), comm.size());
        let m = params.grid;
        let fft = DistFft3d::new(comm, m)?;
        let xs = fft.x_partition();
        let window = Window::with_kind(params.window, params.support, params.beta);
        let geo = SlabGeometry::new(bx, m, params.support, xs.start(rank), xs.len(rank));
        let ks = SlabKSpace::new(bx, m, params.xi, &window, fft.local_y());
        let halo = PlaneHalo::new(bx, m, params.support, &xs, rank);
        let ncomp = ncomp(kernel);
        // the single-node plan's table ([`crate::ewald::EwaldPlan::new`])
        let tol = options.tolerance;
        let table = match kernel {
            KernelKind::Stokeslet => RadialTable::stokeslet_for(params.xi, params.r_c, tol),
            KernelKind::Stresslet => RadialTable::stresslet_for(params.xi, params.r_c, tol),
        };
        Ok(DistEwaldPlan {
            bx: *bx,
            kind: kernel,
            opts: options,
            params,
            rank,
            size,
            xs,
            grid: vec![0.0; geo.nl * ncomp * geo.plane()],
            spec: (0..ncomp)
                .map(|_| vec![Complex64::default(); fft.spectrum_len()])
                .collect(),
            fft,
            geo,
            window,
            ks,
            halo,
            cells: SlabCells::default(),
            table,
            rs: RealSpace::default(),
            src_w: PointWeights::default(),
            tgt_w: PointWeights::default(),
            keys: Vec::new(),
            qbuf: Vec::new(),
            gbuf: Vec::new(),
            timings: DistTimings::default(),
            cpu: DistTimings::default(),
            volume: CommVolume::default(),
        })
    }

    /// The chosen parameters (the same on every rank, and the same as the single-node plan's).
    pub fn params(&self) -> &EwaldParams {
        &self.params
    }

    /// The kernel.
    pub fn kernel(&self) -> KernelKind {
        self.kind
    }

    /// The box.
    pub fn periodic_box(&self) -> &PeriodicBox {
        &self.bx
    }

    /// The x-planes of the grid owned by this rank (points with `floor((x mod L1)/h1)` in this range are
    /// owned here).
    pub fn local_planes(&self) -> std::ops::Range<usize> {
        self.xs.range(self.rank)
    }

    /// The partition of the grid's x-planes over the ranks.
    pub fn partition(&self) -> SlabPartition {
        self.xs
    }

    /// The phase timings of this rank's last apply.
    pub fn timings(&self) -> DistTimings {
        self.timings
    }

    /// The process CPU seconds of the phases of this rank's last apply (with one rank per process: the
    /// rank's; [`super::process_cpu_seconds`]).
    pub fn cpu_timings(&self) -> DistTimings {
        self.cpu
    }

    /// Adds the wall and CPU seconds since `t` to the phase `field` of both records.
    #[inline]
    fn lap(&mut self, t: &Stamp, field: fn(&mut DistTimings) -> &mut f64) {
        let (w, c) = t.elapsed();
        *field(&mut self.timings) += w;
        *field(&mut self.cpu) += c;
    }

    /// The bytes this rank sent to other ranks in its last apply, by phase.
    pub fn comm_volume(&self) -> CommVolume {
        self.volume
    }

    /// Bytes held by this rank's grids (local spreading grid, real slabs and spectra).
    pub fn memory_bytes(&self) -> usize {
        self.grid.capacity() * 8 + self.spec.iter().map(|v| v.capacity() * 16).sum::<usize>()
    }

    /// The rank owning a point (its x-slab).
    #[inline]
    fn owner_of(&self, x: &[f64; 3]) -> usize {
        let t = grid_coordinate(x[0], self.bx.lengths[0], self.geo.h[0], self.geo.m[0]);
        self.xs.owner((t as usize).min(self.geo.m[0] - 1))
    }

    /// The periodic Stokeslet sum `out_t = sum_s sum_p S(x_t - x_s - p) f_s` (`k = 0` dropped) over the
    /// sources of all ranks, at this rank's targets (`None`: at this rank's sources; coincident pairs
    /// skipped, self term included), into `out` (a collective; ownership contract in the module docs).
    /// Either every rank gives targets or none does.
    pub fn apply_stokeslet<C: Comm + ?Sized>(
        &mut self,
        comm: &C,
        sources: &[[f64; 3]],
        forces: &[[f64; 3]],
        targets: Option<&[[f64; 3]]>,
        out: &mut [[f64; 3]],
    ) -> Result<()> {
        self.apply_part(comm, EwaldPart::Total, sources, forces, None, targets, out)
    }

    /// The periodic stresslet sum `out_t = sum_s sum_p T(x_t - x_s - p) : f_s n_s` (zero mode per the
    /// options, as [`crate::ewald::EwaldPlan::apply_stresslet`]) over the sources of all ranks, at this
    /// rank's targets (`None`: at its sources), into `out` (a collective).
    pub fn apply_stresslet<C: Comm + ?Sized>(
        &mut self,
        comm: &C,
        sources: &[[f64; 3]],
        forces: &[[f64; 3]],
        normals: &[[f64; 3]],
        targets: Option<&[[f64; 3]]>,
        out: &mut [[f64; 3]],
    ) -> Result<()> {
        self.apply_part(
            comm,
            EwaldPart::Total,
            sources,
            forces,
            Some(normals),
            targets,
            out,
        )
    }

    fn check_local(
        &self,
        sources: &[[f64; 3]],
        forces: &[[f64; 3]],
        normals: Option<&[[f64; 3]]>,
        targets: Option<&[[f64; 3]]>,
        out: &[[f64; 3]],
    ) -> Result<()> {
        match (self.kind, normals) {
            (KernelKind::Stokeslet, Some(_)) => {
                return Err(
                    FmmError::Unsupported("normals given to a Stokeslet plan".into()).into(),
                );
            }
            (KernelKind::Stresslet, None) => {
                return Err(FmmError::Unsupported("a stresslet plan needs normals".into()).into());
            }
            _ => {}
        }
        check_len("forces", forces.len(), sources.len())?;
        if let Some(n) = normals {
            check_len("normals", n.len(), sources.len())?;
        }
        let nt = targets.map_or(sources.len(), |t| t.len());
        check_len("out", out.len(), nt)?;
        if u32::try_from(sources.len().max(nt)).is_err() {
            return Err(DistError::TooManyPoints {
                n: sources.len().max(nt),
            });
        }
        check_finite("sources", sources)?;
        check_finite("forces", forces)?;
        if let Some(n) = normals {
            check_finite("normals", n)?;
        }
        if let Some(t) = targets {
            check_finite("targets", t)?;
        }
        Ok(())
    }

    /// One part of the sum over the sources of all ranks at this rank's targets (a collective, as
    /// [`DistEwaldPlan::apply_stokeslet`] / [`DistEwaldPlan::apply_stresslet`]), mirroring
    /// [`crate::ewald::EwaldPlan::apply_part`]: [`EwaldPart::Real`] is the real-space images within
    /// `r_c` with the Stokeslet's self term, [`EwaldPart::Fourier`] the k-space sum (with the
    /// stresslet's `MeanDipole` zero mode when the options ask for it), [`EwaldPart::Total`] both.
    /// `normals` is required for the stresslet and refused for the Stokeslet. The part must be the
    /// same on every rank. `Real + Fourier` equals `Total` to round-off (the two parts are added in a
    /// different order).
    #[allow(clippy::too_many_arguments)]
    pub fn apply_part<C: Comm + ?Sized>(
        &mut self,
        comm: &C,
        part: EwaldPart,
        sources: &[[f64; 3]],
        forces: &[[f64; 3]],
        normals: Option<&[[f64; 3]]>,
        targets: Option<&[[f64; 3]]>,
        out: &mut [[f64; 3]],
    ) -> Result<()> {
        let t_all = Stamp::now();
        self.timings = DistTimings::default();
        self.cpu = DistTimings::default();
        self.volume = CommVolume::default();
        let local = self.check_local(sources, forces, normals, targets, out);
        comm.agree(local.map_err(|e| e.to_string()))?;
        // targets on every rank or on none: [given, not given] maximised over ranks; the part the
        // same on every rank: [code, -code] maximised
        let code = match part {
            EwaldPart::Real => 0.0,
            EwaldPart::Fourier => 1.0,
            EwaldPart::Total => 2.0,
        };
        let mut flags = [
            targets.is_some() as u8 as f64,
            targets.is_none() as u8 as f64,
            code,
            -code,
        ];
        comm.all_reduce_max(&mut flags);
        if flags[2] != -flags[3] {
            return Err(DistError::Inconsistent(
                "`part` differs between ranks: every rank must ask for the same part (Real, Fourier \
                 or Total)"
                    .into(),
            ));
        }
        if flags[..2] == [1.0, 1.0] {
            return Err(DistError::Inconsistent(
                "`targets` given on some ranks and not on others: give targets on every rank (an empty \
                 list where a rank has none) or on none"
                    .into(),
            ));
        }
        self.lap(&t_all, |x| &mut x.checks);
        let stresslet = normals.is_some();
        let (l1, h1, m1) = (self.bx.lengths[0], self.geo.h[0], self.geo.m[0]);

        // 2. migration to the slab owners
        let t = Stamp::now();
        let dest: Vec<usize> = sources.iter().map(|x| self.owner_of(x)).collect();
        let mut src_mig = Migration::plan(comm, &dest)?;
        let width = if stresslet { 9 } else { 6 };
        let mut rbuf = Vec::new();
        self.volume.migrate += src_mig.forward(
            comm,
            width,
            |i, rec| {
                rec[..3].copy_from_slice(&sources[i]);
                rec[3..6].copy_from_slice(&forces[i]);
                if let Some(n) = normals {
                    rec[6..9].copy_from_slice(&n[i]);
                }
            },
            &mut rbuf,
        )? + 8 * (self.size - 1);
        let bx = self.bx;
        let to_cell = |p: [f64; 3]| -> [f64; 3] {
            let w = bx.wrap(p);
            [slab_x(p[0], l1, h1, m1), w[1], w[2]]
        };
        let mut src = Owned::default();
        for rec in rbuf.chunks_exact(width) {
            let p = [rec[0], rec[1], rec[2]];
            src.pos.push(p);
            src.cell_pos.push(to_cell(p));
            let mut s = [0.0; 6];
            s[..width - 3].copy_from_slice(&rec[3..width]);
            src.strength.push(s);
        }
        let mut tgt_mig = None;
        let mut tgt_pos = Vec::new();
        let mut tgt_cell = Vec::new();
        if let Some(tg) = targets {
            let dest: Vec<usize> = tg.iter().map(|x| self.owner_of(x)).collect();
            let mut mig = Migration::plan(comm, &dest)?;
            self.volume.migrate +=
                mig.forward(comm, 3, |i, rec| rec.copy_from_slice(&tg[i]), &mut rbuf)?
                    + 8 * (self.size - 1);
            for rec in rbuf.chunks_exact(3) {
                let p = [rec[0], rec[1], rec[2]];
                tgt_pos.push(p);
                tgt_cell.push(to_cell(p));
            }
            tgt_mig = Some(mig);
        }
        self.lap(&t, |x| &mut x.migrate);
        let (t_pos, t_cell) = match targets {
            Some(_) => (&tgt_pos, &tgt_cell),
            None => (&src.pos, &src.cell_pos),
        };
        let n_tgt = t_pos.len();

        // 3. real space with ghost sources
        let mut u = vec![[0.0; 3]; n_tgt];
        if part != EwaldPart::Fourier {
            self.real_space(
                comm,
                &src,
                stresslet,
                t_cell,
                targets.is_some(),
                &mut rbuf,
                &mut u,
            )?;
        }

        // 4. k space
        if part != EwaldPart::Real {
            self.kspace(comm, &src, targets.map(|_| t_pos.as_slice()), &mut u)?;

            // zero mode of the stresslet
            if let (Some(n), StressletZeroMode::MeanDipole) = (normals, self.opts.zero_mode) {
                let mut m = [0.0; 3];
                for s in 0..sources.len() {
                    let fn_ =
                        forces[s][0] * n[s][0] + forces[s][1] * n[s][1] + forces[s][2] * n[s][2];
                    for d in 0..3 {
                        m[d] += sources[s][d] * fn_;
                    }
                }
                comm.all_reduce_sum(&mut m);
                let c = 8.0 * std::f64::consts::PI / self.bx.volume();
                for v in u.iter_mut() {
                    for d in 0..3 {
                        v[d] += c * m[d];
                    }
                }
            }
        }

        // 5. results back
        let t = Stamp::now();
        let flat: Vec<f64> = u.iter().flatten().copied().collect();
        let mig = tgt_mig.as_mut().unwrap_or(&mut src_mig);
        self.volume.return_results += mig.backward(comm, 3, &flat, |i, rec| {
            out[i] = [rec[0], rec[1], rec[2]];
        })?;
        self.lap(&t, |x| &mut x.return_results);
        self.lap(&t_all, |x| &mut x.total);
        Ok(())
    }

    /// Adds the real-space part at this rank's targets `t_cell` (slab coordinates; `separate == false`:
    /// the owned sources) to `u`: the ghost source images within `r_c` of the slab are exchanged, then
    /// summed by the single-node code ([`crate::ewald::realspace`]: cell rows, tabulated radial factors,
    /// AVX-512 where the CPU has it). When one rank owns every plane its list is periodic in x as on one
    /// node and there are no ghosts. Otherwise the list holds the slab's sources and ghosts moved by
    /// `-x_lo` (`x_lo = x0 h - r_c`), which span less than `L1 - r_c` in x for every slab at least
    /// `3 r_c` narrower than the box, so the x-periodicity of the single-node list adds no pair; wider
    /// slabs take the slab list [`SlabCells`] (exact kernel per pair).
    #[allow(clippy::too_many_arguments)]
    fn real_space<C: Comm + ?Sized>(
        &mut self,
        comm: &C,
        src: &Owned,
        stresslet: bool,
        t_cell: &[[f64; 3]],
        separate: bool,
        rbuf: &mut Vec<f64>,
        u: &mut [[f64; 3]],
    ) -> Result<()> {
        let (l1, h1, m1) = (self.bx.lengths[0], self.geo.h[0], self.geo.m[0]);
        let rc = self.params.r_c;
        let xi = self.params.xi;
        let simd = self.opts.simd;
        // the same on every rank: whether one rank owns every x-plane (the others then own no point)
        let whole = (0..self.size).any(|r| self.xs.len(r) == m1);
        if whole {
            let t = Stamp::now();
            let rs = &mut self.rs;
            split_strengths(&src.strength, &mut rs.f, &mut rs.n);
            let st = if stresslet {
                Strengths::Stresslet(&rs.f, &rs.n)
            } else {
                Strengths::Stokeslet(&rs.f)
            };
            rs.list.build(&self.bx, rc, &src.cell_pos);
            let tc = if separate {
                rs.tcells.build(&rs.list, t_cell);
                Some(&rs.tcells)
            } else {
                None
            };
            real_space_sum(&rs.list, tc, &self.table, xi, st, simd, &mut rs.scratch, u);
            self.lap(&t, |x| &mut x.real_space);
            return Ok(());
        }
        let t = Stamp::now();
        let kmax = (rc / l1).ceil() as i64 + 1;
        let mut gdest = Vec::new();
        let mut gitem: Vec<(u32, f64)> = Vec::new();
        for (i, p) in src.cell_pos.iter().enumerate() {
            for k in -kmax..=kmax {
                let x = p[0] + k as f64 * l1;
                let lo = ((x - rc) / h1 - 1e-9).floor().max(0.0);
                let hi = ((x + rc) / h1 + 1e-9).floor().min((m1 - 1) as f64);
                if lo > hi {
                    continue;
                }
                for d in self.xs.owner(lo as usize)..=self.xs.owner(hi as usize) {
                    if d == self.rank && k == 0 {
                        continue;
                    }
                    gdest.push(d);
                    gitem.push((i as u32, x));
                }
            }
        }
        let mut gmig = Migration::plan(comm, &gdest)?;
        let gw = if stresslet { 9 } else { 6 };
        self.volume.ghosts += gmig.forward(
            comm,
            gw,
            |j, rec| {
                let (i, x) = gitem[j];
                let i = i as usize;
                let p = src.cell_pos[i];
                rec[..3].copy_from_slice(&[x, p[1], p[2]]);
                rec[3..gw].copy_from_slice(&src.strength[i][..gw - 3]);
            },
            rbuf,
        )? + 8 * (self.size - 1);
        self.lap(&t, |x| &mut x.ghosts);
        let t = Stamp::now();
        let own = self.xs.range(self.rank);
        let margin = 1e-9 * h1;
        let x_range = (
            own.start as f64 * h1 - rc - margin,
            own.end as f64 * h1 + rc + margin,
        );
        if x_range.1 - x_range.0 + rc + margin < l1 {
            let rs = &mut self.rs;
            let x_lo = x_range.0;
            let shift = |p: &[f64; 3]| [p[0] - x_lo, p[1], p[2]];
            rs.pos.clear();
            rs.pos.extend(src.cell_pos.iter().map(shift));
            rs.f.clear();
            rs.n.clear();
            split_strengths(&src.strength, &mut rs.f, &mut rs.n);
            for rec in rbuf.chunks_exact(gw) {
                rs.pos.push([rec[0] - x_lo, rec[1], rec[2]]);
                rs.f.push([rec[3], rec[4], rec[5]]);
                if stresslet {
                    rs.n.push([rec[6], rec[7], rec[8]]);
                }
            }
            rs.tpos.clear();
            rs.tpos.extend(t_cell.iter().map(shift));
            let st = if stresslet {
                Strengths::Stresslet(&rs.f, &rs.n)
            } else {
                Strengths::Stokeslet(&rs.f)
            };
            rs.list.build(&self.bx, rc, &rs.pos);
            rs.tcells.build(&rs.list, &rs.tpos);
            real_space_sum(
                &rs.list,
                Some(&rs.tcells),
                &self.table,
                xi,
                st,
                simd,
                &mut rs.scratch,
                u,
            );
        } else {
            let mut all_pos = src.cell_pos.clone();
            let mut all_str = src.strength.clone();
            for rec in rbuf.chunks_exact(gw) {
                all_pos.push([rec[0], rec[1], rec[2]]);
                let mut s = [0.0; 6];
                s[..gw - 3].copy_from_slice(&rec[3..gw]);
                all_str.push(s);
            }
            self.cells.build(&self.bx, rc, x_range, &all_pos, &all_str);
            self.cells.sum(xi, stresslet, &self.table, t_cell, u);
        }
        self.lap(&t, |x| &mut x.real_space);
        Ok(())
    }

    /// Adds the k-space part at the owned targets (`None`: the owned sources) to `u`.
    fn kspace<C: Comm + ?Sized>(
        &mut self,
        comm: &C,
        src: &Owned,
        targets: Option<&[[f64; 3]]>,
        u: &mut [[f64; 3]],
    ) -> Result<()> {
        let g = self.geo;
        let ncomp = ncomp(self.kind);
        let t = Stamp::now();
        slab_weights(&g, &self.window, &src.pos, &mut self.keys, &mut self.src_w);
        if let Some(tg) = targets {
            slab_weights(&g, &self.window, tg, &mut self.keys, &mut self.tgt_w);
        }
        self.lap(&t, |x| &mut x.weights);

        // each component spread by the single-node code on its own padded local grid, then folded in
        // y and z
        let t = Stamp::now();
        let lg = g.local_grid();
        let clen = g.nl * g.plane();
        let glen = ncomp * clen;
        self.qbuf.resize(self.src_w.len(), 0.0);
        if clen > 0 {
            for c in 0..ncomp {
                for (q, &o) in self.qbuf.iter_mut().zip(&self.src_w.order) {
                    let s = &src.strength[o as usize];
                    *q = match self.kind {
                        KernelKind::Stokeslet => s[c],
                        KernelKind::Stresslet => {
                            stresslet::symmetric_dipole([s[0], s[1], s[2]], [s[3], s[4], s[5]])[c]
                        }
                    };
                }
                let gc = &mut self.grid[c * clen..(c + 1) * clen];
                spread(&lg, &self.src_w, &self.qbuf, gc);
                fold_yz(&g, gc);
            }
        }
        self.lap(&t, |x| &mut x.spreading);

        let t = Stamp::now();
        self.halo.fold(comm, &g, &mut self.grid[..glen], ncomp)?;
        self.volume.fold += self.halo.bytes_sent_fold(self.rank, ncomp);
        self.lap(&t, |x| &mut x.halo);

        // the FFTs read and write the main region of the owned planes of each component in place
        let layout = g.fft_layout();
        let owned = (g.off * g.plane(), (g.off + g.nxl) * g.plane());
        let own_planes = |c: usize| -> std::ops::Range<usize> {
            if clen == 0 {
                0..0
            } else {
                c * clen + owned.0..c * clen + owned.1
            }
        };
        for c in 0..ncomp {
            let r = own_planes(c);
            self.fft
                .forward_trusted(comm, &mut self.grid[r], layout, &mut self.spec[c])?;
            let ft = self.fft.last_timings();
            self.timings.fft_local += ft.local.as_secs_f64();
            self.timings.fft_exchange += ft.exchange.as_secs_f64();
            self.cpu.fft_local += ft.cpu_local;
            self.cpu.fft_exchange += ft.cpu_exchange;
            self.volume.fft += self.fft.bytes_sent();
        }
        let t = Stamp::now();
        self.ks.scale(&mut self.spec);
        self.lap(&t, |x| &mut x.kspace);
        for c in 0..3 {
            let r = own_planes(c);
            self.fft
                .inverse_trusted(comm, &mut self.spec[c], &mut self.grid[r], layout)?;
            let ft = self.fft.last_timings();
            self.timings.fft_local += ft.local.as_secs_f64();
            self.timings.fft_exchange += ft.exchange.as_secs_f64();
            self.cpu.fft_local += ft.cpu_local;
            self.cpu.fft_exchange += ft.cpu_exchange;
            self.volume.fft += self.fft.bytes_sent();
        }

        let t = Stamp::now();
        let glen3 = 3 * clen;
        self.halo.unfold(comm, &g, &mut self.grid[..glen3], 3)?;
        self.volume.unfold += self.halo.bytes_sent_unfold(self.rank, 3);
        self.lap(&t, |x| &mut x.halo);

        let t = Stamp::now();
        unfold_yz(&g, &mut self.grid[..glen3]);
        let pw = if targets.is_some() {
            &self.tgt_w
        } else {
            &self.src_w
        };
        self.gbuf.resize(pw.len(), 0.0);
        if clen > 0 {
            for c in 0..3 {
                gather(
                    &lg,
                    pw,
                    &self.grid[c * clen..(c + 1) * clen],
                    &mut self.gbuf,
                );
                for (v, &o) in self.gbuf.iter().zip(&pw.order) {
                    u[o as usize][c] += *v;
                }
            }
        }
        self.lap(&t, |x| &mut x.gathering);
        Ok(())
    }
}

/// Appends the forces `[0..3]` and the normals `[3..6]` of `strength` to `f` and `n` (cleared first).
fn split_strengths(strength: &[[f64; 6]], f: &mut Vec<[f64; 3]>, n: &mut Vec<[f64; 3]>) {
    f.clear();
    n.clear();
    f.extend(strength.iter().map(|s| [s[0], s[1], s[2]]));
    n.extend(strength.iter().map(|s| [s[3], s[4], s[5]]));
}

/// Grid components spread by a kernel: the force (3) or the symmetric dipole (6).
fn ncomp(kind: KernelKind) -> usize {
    match kind {
        KernelKind::Stokeslet => 3,
        KernelKind::Stresslet => 6,
    }
}

fn check_len(name: &'static str, got: usize, expected: usize) -> Result<()> {
    if got == expected {
        Ok(())
    } else {
        Err(DistError::LengthMismatch {
            name,
            got,
            expected,
        })
    }
}

fn check_finite(name: &'static str, v: &[[f64; 3]]) -> Result<()> {
    match v.iter().position(|p| !p.iter().all(|c| c.is_finite())) {
        None => Ok(()),
        Some(index) => Err(DistError::NonFinitePoint {
            name,
            index,
            value: v[index],
        }),
    }
}

/// Gathers every rank's `local` vectors to rank 0 (a collective): `Some(v)` on rank 0 with `v[r]` rank
/// `r`'s vectors in its order (for example the results of [`DistEwaldPlan::apply_stokeslet`], to be
/// matched with the points each rank handed in), `None` on the other ranks.
pub fn gather_to_root<C: Comm + ?Sized>(
    comm: &C,
    local: &[[f64; 3]],
) -> Result<Option<Vec<Vec<[f64; 3]>>>> {
    let flat: Vec<f64> = local.iter().flatten().copied().collect();
    Ok(comm.gather_f64(&flat)?.map(|all| {
        all.into_iter()
            .map(|v| v.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect())
            .collect()
    }))
}

#[cfg(test)]
mod tests {
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    use super::DistEwaldPlan;
    use crate::comm::SerialComm;
    use crate::direct::EwaldPart;
    use crate::{EwaldOptions, EwaldPlan, KernelKind, PeriodicBox};

    fn random(n: usize, scale: [f64; 3], lo: f64, hi: f64, rng: &mut ChaCha8Rng) -> Vec<[f64; 3]> {
        (0..n)
            .map(|_| std::array::from_fn(|d| scale[d] * rng.gen_range(lo..hi)))
            .collect()
    }

    /// Sources (positions in `[lo, hi)` times the box lengths, forces, normals) and `nt` targets in a
    /// box of lengths `l`, from `seed`.
    struct Case {
        bx: PeriodicBox,
        x: Vec<[f64; 3]>,
        f: Vec<[f64; 3]>,
        nrm: Vec<[f64; 3]>,
        t: Vec<[f64; 3]>,
    }

    fn case(l: [f64; 3], seed: u64, n: usize, nt: usize, lo: f64, hi: f64) -> Case {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let x = random(n, l, lo, hi, &mut rng);
        let f = random(n, [1.0; 3], -1.0, 1.0, &mut rng);
        let nrm = random(n, [1.0; 3], -1.0, 1.0, &mut rng);
        let t = random(nt, l, 0.0, 1.0, &mut rng);
        Case {
            bx: PeriodicBox::new(l).unwrap(),
            x,
            f,
            nrm,
            t,
        }
    }

    /// The single-node and the distributed plan (tolerance 1e-5) of `kind` for `n` sources and
    /// `targets`.
    fn plans(
        comm: &SerialComm,
        bx: &PeriodicBox,
        kind: KernelKind,
        n: usize,
        targets: Option<&[[f64; 3]]>,
    ) -> (EwaldPlan, DistEwaldPlan) {
        let mut opts = EwaldOptions::new(1e-5, n);
        opts.n_targets_hint = targets.map(|t| t.len());
        let serial = EwaldPlan::new(bx, kind, opts.clone()).unwrap();
        let dist = DistEwaldPlan::new(comm, bx, kind, opts).unwrap();
        (serial, dist)
    }

    fn rel_diff(a: &[[f64; 3]], b: &[[f64; 3]]) -> f64 {
        let (mut d2, mut b2) = (0.0, 0.0);
        for (x, y) in a.iter().zip(b) {
            for c in 0..3 {
                d2 += (x[c] - y[c]).powi(2);
                b2 += y[c] * y[c];
            }
        }
        (d2 / b2).sqrt()
    }

    #[test]
    fn one_rank_matches_the_single_node_plan() {
        // Same parameters, so only the order of additions differs (module docs): round-off, ~1e-15.
        let comm = SerialComm::new();
        let n = 3000;
        let Case { bx, x, f, nrm, t } = case([1.0, 2.0, 3.0], 5, n, 1001, -0.3, 1.3);
        for kind in [KernelKind::Stokeslet, KernelKind::Stresslet] {
            for targets in [None, Some(t.as_slice())] {
                let (mut serial, mut dist) = plans(&comm, &bx, kind, n, targets);
                assert_eq!(serial.params().grid, dist.params().grid);
                let nt = targets.map_or(n, |t| t.len());
                let (mut a, mut b) = (vec![[0.0; 3]; nt], vec![[0.0; 3]; nt]);
                match kind {
                    KernelKind::Stokeslet => {
                        serial.apply_stokeslet(&x, &f, targets, &mut a).unwrap();
                        dist.apply_stokeslet(&comm, &x, &f, targets, &mut b)
                            .unwrap();
                    }
                    KernelKind::Stresslet => {
                        serial
                            .apply_stresslet(&x, &f, &nrm, targets, &mut a)
                            .unwrap();
                        dist.apply_stresslet(&comm, &x, &f, &nrm, targets, &mut b)
                            .unwrap();
                    }
                }
                let e = rel_diff(&b, &a);
                assert!(e < 1e-12, "{kind:?}, targets {}: {e:e}", targets.is_some());
            }
        }
    }

    #[test]
    fn real_plus_fourier_is_the_total_and_each_part_matches_the_single_node_plan() {
        // The parts add the same terms as the whole in the same order (k-space values added to the
        // real-space ones), so Real + Fourier == Total to round-off (1e-14); each part against the
        // single-node plan's part with the same parameters as in `one_rank_matches_the_single_node_plan`
        // (1e-12; relative to the part itself).
        let comm = SerialComm::new();
        let n = 2000;
        let Case { bx, x, f, nrm, t } = case([1.0, 1.5, 1.0], 11, n, 501, -0.2, 1.2);
        for kind in [KernelKind::Stokeslet, KernelKind::Stresslet] {
            for targets in [None, Some(t.as_slice())] {
                let (mut serial, mut dist) = plans(&comm, &bx, kind, n, targets);
                let normals = (kind == KernelKind::Stresslet).then_some(nrm.as_slice());
                let nt = targets.map_or(n, |t| t.len());
                let mut got = Vec::new();
                for part in [EwaldPart::Real, EwaldPart::Fourier, EwaldPart::Total] {
                    let (mut a, mut b) = (vec![[0.0; 3]; nt], vec![[0.0; 3]; nt]);
                    serial
                        .apply_part(part, &x, &f, normals, targets, &mut a)
                        .unwrap();
                    dist.apply_part(&comm, part, &x, &f, normals, targets, &mut b)
                        .unwrap();
                    let e = rel_diff(&b, &a);
                    assert!(e < 1e-12, "{kind:?} {part:?}: {e:e}");
                    got.push(b);
                }
                let sum: Vec<[f64; 3]> = got[0]
                    .iter()
                    .zip(&got[1])
                    .map(|(r, k)| [r[0] + k[0], r[1] + k[1], r[2] + k[2]])
                    .collect();
                let e = rel_diff(&sum, &got[2]);
                assert!(e < 1e-14, "{kind:?}, real + fourier vs total: {e:e}");
            }
        }
    }

    #[test]
    fn bad_input_is_refused_with_a_clear_error() {
        let comm = SerialComm::new();
        let bx = PeriodicBox::cube(1.0).unwrap();
        let mut plan = DistEwaldPlan::new(
            &comm,
            &bx,
            KernelKind::Stokeslet,
            EwaldOptions::new(1e-4, 10),
        )
        .unwrap();
        let x = vec![[0.1, 0.2, 0.3], [0.5, 0.5, 0.5]];
        let mut f = vec![[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
        let mut out = vec![[0.0; 3]; 2];
        f[1][2] = f64::NAN;
        let e = plan
            .apply_stokeslet(&comm, &x, &f, None, &mut out)
            .unwrap_err();
        assert_eq!(
            e.to_string(),
            "rank 0 of 1 failed: `forces` is not finite at point 1: [0.0, 1.0, NaN]"
        );
        f[1][2] = 0.0;
        let e = plan
            .apply_stokeslet(&comm, &x, &f[..1], None, &mut out)
            .unwrap_err();
        assert!(e.to_string().contains("`forces` has 1 entries"), "{e}");
        let e = plan
            .apply_stresslet(&comm, &x, &f, &f, None, &mut out)
            .unwrap_err();
        assert!(
            e.to_string().contains("normals given to a Stokeslet plan"),
            "{e}"
        );
        let e = DistEwaldPlan::new(
            &comm,
            &bx,
            KernelKind::Stokeslet,
            EwaldOptions::new(0.5, 10),
        )
        .unwrap_err();
        assert!(e.to_string().contains("tolerance"), "{e}");
    }
}
