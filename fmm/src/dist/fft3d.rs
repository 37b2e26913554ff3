//! The slab-decomposed real-to-complex 3-D FFT over the ranks of a [`Comm`], built on realfft (z lines)
//! and rustfft (y and x lines), with rayon inside each rank and one all-to-all transpose per transform.
//!
//! ## Layouts
//!
//! The layouts are those of the single-node [`crate::ewald::fft3d::Fft3d`], cut into slabs
//! ([`SlabPartition`], uneven when the rank count does not divide the grid):
//!
//! - the real grid of an `M1 x M2 x M3` grid is split in x: rank `r` holds the planes `X_r` as
//!   `[x - X_r.start][y][z]`, z contiguous (no padding);
//! - the spectrum (`kz < M3/2 + 1`) is split in y: rank `r` holds the rows `Y_r` as
//!   `[y - Y_r.start][kz][x]`, x contiguous, which is the contiguous piece `y in Y_r` of the single-node
//!   spectrum `B[y][kz][x]`. Index `i` of a dimension is the wavenumber `i` for `i <= M/2` and `i - M`
//!   above.
//!
//! ## Algorithm
//!
//! Forward: each rank transforms its x-planes along z (real to complex) and y; packs `[y][kz][x_local]`
//! so that the block for rank `s` (rows `Y_s`) is contiguous; one all-to-all-v moves rank `r`'s block
//! `X_r x Y_s` to rank `s`; each rank unpacks into `[y_local][kz][x]` and transforms along x. The inverse
//! runs the same steps backwards. Transforms are unnormalised, as the single-node ones: `forward`
//! computes `G(k) = sum_m g_m e^{-i k.x_m}`, `inverse` computes `g_m = sum_k G(k) e^{+i k.x_m}`, so
//! `inverse(forward(g)) = M1 M2 M3 g`. Each line is transformed by the same plans in the same order as
//! on one node, so the result does not depend on the rank count (the transposes move data only).
//!
//! ## Communication volume
//!
//! A transform moves `16 (M3/2 + 1) (M1 M2 - sum_r |X_r| |Y_r|)` bytes between ranks
//! ([`DistFft3d::bytes_moved`]), about `16 M1 M2 (M3/2 + 1) (1 - 1/P)` on `P` ranks.

use std::cell::RefCell;
use std::ops::Range;
use std::sync::Arc;
use std::time::Duration;

use rayon::prelude::{IndexedParallelIterator, ParallelIterator, ParallelSlice, ParallelSliceMut};
use realfft::{ComplexToReal, RealFftPlanner, RealToComplex};
use rustfft::num_complex::Complex64;
use rustfft::{Fft, FftPlanner};

use super::clock::Stamp;
use super::{DistError, Result, SlabPartition};
use crate::comm::Comm;

thread_local! {
    static SCRATCH: RefCell<(Vec<Complex64>, Vec<Complex64>)> = const { RefCell::new((Vec::new(), Vec::new())) };
}

/// Runs `f` with two per-thread scratch buffers of the given lengths (grown on first use only).
fn with_scratch<R>(
    n1: usize,
    n2: usize,
    f: impl FnOnce(&mut [Complex64], &mut [Complex64]) -> R,
) -> R {
    SCRATCH.with(|s| {
        let mut s = s.borrow_mut();
        let (a, b) = &mut *s;
        if a.len() < n1 {
            a.resize(n1, Complex64::default());
        }
        if b.len() < n2 {
            b.resize(n2, Complex64::default());
        }
        f(&mut a[..n1], &mut b[..n2])
    })
}

/// Largest grid accepted: the index arithmetic and MPI's 32-bit counts stay far from overflow.
const MAX_POINTS: usize = 1 << 34;

/// Lines per parallel task in the x transforms.
const X_LINES: usize = 16;

/// x-rows per tile of the transposes between `[x][y][kz]` and `[y][kz][x]` (as the single-node FFT).
const XB: usize = 4;

/// Plans, decomposition and work buffers of the distributed FFT of one grid size on one communicator.
///
/// Plan once ([`DistFft3d::new`], a collective), then call [`DistFft3d::forward`] and
/// [`DistFft3d::inverse`] (collectives) as often as needed; they allocate nothing of the grid's size (the
/// communicator may allocate a few counts per call).
pub struct DistFft3d {
    m: [usize; 3],
    mzc: usize,
    rank: usize,
    size: usize,
    xs: SlabPartition,
    ys: SlabPartition,
    r2c: Arc<dyn RealToComplex<f64>>,
    c2r: Arc<dyn ComplexToReal<f64>>,
    fy: Arc<dyn Fft<f64>>,
    iy: Arc<dyn Fft<f64>>,
    fx: Arc<dyn Fft<f64>>,
    ix: Arc<dyn Fft<f64>>,
    /// `[x_local][y][kz]`: the local planes after the z and y transforms.
    a: Vec<Complex64>,
    /// `[y][kz][x_local]`: the forward send buffer and the inverse receive buffer.
    s: Vec<Complex64>,
    /// Blocks by rank `r` of `[y_local][kz][x in X_r]`: the forward receive and the inverse send buffer.
    r: Vec<Complex64>,
    /// Entries this rank sends to each rank in the forward transform (received in the inverse).
    to_counts: Vec<usize>,
    /// Entries this rank receives from each rank in the forward transform (sent in the inverse).
    from_counts: Vec<usize>,
    timings: FftTimings,
}

/// Wall-clock split of this rank's last transform: local work (line transforms, packing, checks) and
/// the all-to-all exchange (including the wait for the slowest rank).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FftTimings {
    /// Line transforms, packing and unpacking, and the input checks, on this rank.
    pub local: Duration,
    /// The all-to-all exchange and the agreement on the input checks, including waiting for other ranks.
    pub exchange: Duration,
    /// Process CPU seconds of the local work ([`super::process_cpu_seconds`]).
    pub cpu_local: f64,
    /// Process CPU seconds of the exchange.
    pub cpu_exchange: f64,
}

/// Where the rows of this rank's real slab lie in a caller's buffer: x-plane `xl` starts at
/// `xl * plane`, and row `y` of it at `first + y * row` (`M3` contiguous values). The public transforms
/// use the contiguous layout `[x_local][y][z]`; the distributed Ewald plan transforms the main region of
/// its padded local grid in place ([`super::slab_grid::SlabGeometry::fft_layout`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct RealLayout {
    /// Values per x-plane.
    pub plane: usize,
    /// Values per y-row.
    pub row: usize,
    /// Offset of row 0 in a plane.
    pub first: usize,
}

impl FftTimings {
    /// The split of a transform stamped at its start `t0`, before the exchange `t3` and after it `t4`
    /// (now is its end): the input checks with their agreement and the local work before and after
    /// the exchange are local, the all-to-all is the exchange.
    fn from_stamps(t0: Stamp, t3: Stamp, t4: Stamp) -> Self {
        let (w0, c0) = t0.elapsed();
        let (w3, c3) = t3.elapsed();
        let (w4, c4) = t4.elapsed();
        let secs = |v: f64| Duration::from_secs_f64(v.max(0.0));
        FftTimings {
            local: secs(w0 - w3 + w4),
            exchange: secs(w3 - w4),
            cpu_local: c0 - c3 + c4,
            cpu_exchange: c3 - c4,
        }
    }
}

impl std::fmt::Debug for DistFft3d {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "DistFft3d({:?}, rank {} of {})",
            self.m, self.rank, self.size
        )
    }
}

impl DistFft3d {
    /// Plans the distributed transforms of an `m = [M1, M2, M3]` grid over the ranks of `comm`
    /// (a collective: every rank calls it with the same `m`). Any `M >= 1` works, and any rank count:
    /// ranks beyond `M1` (or `M2`) simply own no x-plane (or spectrum row).
    pub fn new<C: Comm + ?Sized>(comm: &C, m: [usize; 3]) -> Result<Self> {
        let ok = m.iter().all(|&v| v >= 1)
            && m.iter()
                .try_fold(1usize, |a, &v| a.checked_mul(v))
                .is_some_and(|n| n <= MAX_POINTS);
        let local: Result<()> = if ok {
            Ok(())
        } else {
            Err(DistError::InvalidGrid { m, max: MAX_POINTS })
        };
        comm.agree(local.map_err(|e| e.to_string()))?;
        let (rank, size) = (comm.rank(), comm.size());
        let mzc = m[2] / 2 + 1;
        let xs = SlabPartition::new(m[0], size);
        let ys = SlabPartition::new(m[1], size);
        let (nxl, nyl) = (xs.len(rank), ys.len(rank));
        let to_counts = (0..size).map(|s| nxl * ys.len(s) * mzc).collect();
        let from_counts = (0..size).map(|r| xs.len(r) * nyl * mzc).collect();
        let mut rp = RealFftPlanner::<f64>::new();
        let mut cp = FftPlanner::<f64>::new();
        Ok(DistFft3d {
            m,
            mzc,
            rank,
            size,
            xs,
            ys,
            r2c: rp.plan_fft_forward(m[2]),
            c2r: rp.plan_fft_inverse(m[2]),
            fy: cp.plan_fft_forward(m[1]),
            iy: cp.plan_fft_inverse(m[1]),
            fx: cp.plan_fft_forward(m[0]),
            ix: cp.plan_fft_inverse(m[0]),
            a: vec![Complex64::default(); nxl * m[1] * mzc],
            // The exchange buffers are not needed on one rank.
            s: vec![Complex64::default(); if size > 1 { m[1] * mzc * nxl } else { 0 }],
            r: vec![Complex64::default(); if size > 1 { nyl * mzc * m[0] } else { 0 }],
            to_counts,
            from_counts,
            timings: FftTimings::default(),
        })
    }

    /// The time split of this rank's last [`DistFft3d::forward`] or [`DistFft3d::inverse`].
    pub fn last_timings(&self) -> FftTimings {
        self.timings
    }

    /// The grid size `[M1, M2, M3]`.
    pub fn m(&self) -> [usize; 3] {
        self.m
    }

    /// The number of kz values, `M3/2 + 1`.
    pub fn mzc(&self) -> usize {
        self.mzc
    }

    /// The x-planes of the real grid held by this rank.
    pub fn local_x(&self) -> Range<usize> {
        self.xs.range(self.rank)
    }

    /// The y rows of the spectrum held by this rank.
    pub fn local_y(&self) -> Range<usize> {
        self.ys.range(self.rank)
    }

    /// The partition of the real grid's x-planes over the ranks.
    pub fn x_partition(&self) -> SlabPartition {
        self.xs
    }

    /// The partition of the spectrum's y rows over the ranks.
    pub fn y_partition(&self) -> SlabPartition {
        self.ys
    }

    /// Length of this rank's real slab, `|X_rank| M2 M3`.
    pub fn real_len(&self) -> usize {
        self.xs.len(self.rank) * self.m[1] * self.m[2]
    }

    /// Length of this rank's spectrum slab, `|Y_rank| (M3/2 + 1) M1`.
    pub fn spectrum_len(&self) -> usize {
        self.ys.len(self.rank) * self.mzc * self.m[0]
    }

    /// Bytes this rank sends to other ranks in one transform (forward or inverse alike by symmetry of
    /// the totals; this is the forward figure).
    pub fn bytes_sent(&self) -> usize {
        let own = self.to_counts.get(self.rank).copied().unwrap_or(0);
        16 * (self.to_counts.iter().sum::<usize>() - own)
    }

    /// Bytes moved between ranks by all ranks together in one transform,
    /// `16 (M3/2 + 1) (M1 M2 - sum_r |X_r| |Y_r|)`.
    pub fn bytes_moved(&self) -> usize {
        let own: usize = (0..self.size)
            .map(|r| self.xs.len(r) * self.ys.len(r))
            .sum();
        16 * self.mzc * (self.m[0] * self.m[1] - own)
    }

    /// Forward transform (a collective) of this rank's real slab `real` (`[x_local][y][z]`, destroyed:
    /// the z transforms use it as scratch) into this rank's spectrum slab `spectrum` (`[y_local][kz][x]`).
    /// Wrong lengths or a non-finite entry on any rank return the same error on every rank.
    pub fn forward<C: Comm + ?Sized>(
        &mut self,
        comm: &C,
        real: &mut [f64],
        spectrum: &mut [Complex64],
    ) -> Result<()> {
        let layout = self.contiguous();
        self.forward_impl(comm, real, layout, spectrum, true)
    }

    /// The contiguous layout `[x_local][y][z]` of the public transforms.
    fn contiguous(&self) -> RealLayout {
        RealLayout {
            plane: self.m[1] * self.m[2],
            row: self.m[2],
            first: 0,
        }
    }

    /// [`DistFft3d::forward`] of the owned planes `real` (`nxl` planes in `layout`, destroyed) without
    /// the input checks and their agreement, for callers whose buffers have this plan's sizes by
    /// construction and hold finite values (the distributed Ewald plan, whose inputs were checked):
    /// saves a pass over the slab and a collective per transform.
    pub(crate) fn forward_trusted<C: Comm + ?Sized>(
        &mut self,
        comm: &C,
        real: &mut [f64],
        layout: RealLayout,
        spectrum: &mut [Complex64],
    ) -> Result<()> {
        self.forward_impl(comm, real, layout, spectrum, false)
    }

    fn forward_impl<C: Comm + ?Sized>(
        &mut self,
        comm: &C,
        real: &mut [f64],
        layout: RealLayout,
        spectrum: &mut [Complex64],
        checked: bool,
    ) -> Result<()> {
        let t0 = Stamp::now();
        if checked {
            let local = self.check_forward(real, spectrum);
            comm.agree(local.map_err(|e| e.to_string()))?;
        }
        debug_assert_eq!(real.len(), self.xs.len(self.rank) * layout.plane);
        debug_assert_eq!(spectrum.len(), self.spectrum_len());
        let [_, m2, m3] = self.m;
        let mzc = self.mzc;
        let nxl = self.xs.len(self.rank);
        if nxl > 0 {
            let (r2c, fy) = (&self.r2c, &self.fy);
            let RealLayout { plane, row, first } = layout;
            real.par_chunks_mut(plane)
                .zip(self.a.par_chunks_mut(m2 * mzc))
                .for_each(|(rp, ap)| {
                    let rs = r2c.get_scratch_len();
                    let fs = fy.get_inplace_scratch_len();
                    with_scratch(m2 * mzc, rs.max(fs), |tmp, scr| {
                        for y in 0..m2 {
                            let o = first + y * row;
                            let input = &mut rp[o..o + m3];
                            let out = &mut ap[y * mzc..(y + 1) * mzc];
                            // Lengths come from the plan's sizes, so realfft cannot refuse them.
                            let _ = r2c.process_with_scratch(input, out, &mut scr[..rs]);
                        }
                        // y transforms: tiled transposes to [kz][y] and back (as the single-node FFT)
                        transpose::transpose(ap, tmp, mzc, m2);
                        fy.process_with_scratch(tmp, &mut scr[..fs]);
                        transpose::transpose(tmp, ap, m2, mzc);
                    });
                });
            // Pack [x_local][y][kz] into [y][kz][x_local]: rank s's block (rows Y_s) is contiguous. On
            // one rank this is already the spectrum's layout, and there is nothing to exchange.
            let a = &self.a;
            let pack = |dst: &mut [Complex64]| {
                dst.par_chunks_mut(mzc * nxl)
                    .enumerate()
                    .for_each(|(y, sc)| {
                        // tiles of XB x-rows: XB read streams, XB consecutive writes per kz
                        for x0 in (0..nxl).step_by(XB) {
                            let nx = XB.min(nxl - x0);
                            for kz in 0..mzc {
                                for i in 0..nx {
                                    sc[kz * nxl + x0 + i] = a[((x0 + i) * m2 + y) * mzc + kz];
                                }
                            }
                        }
                    });
            };
            if self.size == 1 {
                pack(spectrum);
            } else {
                pack(&mut self.s);
            }
        }
        let t3 = Stamp::now();
        if self.size > 1 {
            comm.all_to_all_v_c64(&self.s, &self.to_counts, &mut self.r, &self.from_counts)?;
        }
        let t4 = Stamp::now();
        if self.size > 1 {
            self.unpack_forward(spectrum);
        }
        let fs = self.fx.get_inplace_scratch_len();
        let fx = &self.fx;
        if !spectrum.is_empty() {
            spectrum.par_chunks_mut(self.m[0] * X_LINES).for_each(|c| {
                with_scratch(0, fs, |_, scr| fx.process_with_scratch(c, scr));
            });
        }
        self.timings = FftTimings::from_stamps(t0, t3, t4);
        Ok(())
    }

    /// Inverse transform (a collective) of this rank's spectrum slab `spectrum` (`[y_local][kz][x]`,
    /// destroyed) into this rank's real slab `real` (`[x_local][y][z]`). The imaginary parts of the
    /// `kz = 0` and (even `M3`) Nyquist entries are ignored, as a real result requires. Wrong lengths or a
    /// non-finite entry on any rank return the same error on every rank.
    pub fn inverse<C: Comm + ?Sized>(
        &mut self,
        comm: &C,
        spectrum: &mut [Complex64],
        real: &mut [f64],
    ) -> Result<()> {
        let layout = self.contiguous();
        self.inverse_impl(comm, spectrum, real, layout, true)
    }

    /// [`DistFft3d::inverse`] into the rows of the owned planes `real` in `layout` (only the rows are
    /// written) without the input checks and their agreement (as [`DistFft3d::forward_trusted`]).
    pub(crate) fn inverse_trusted<C: Comm + ?Sized>(
        &mut self,
        comm: &C,
        spectrum: &mut [Complex64],
        real: &mut [f64],
        layout: RealLayout,
    ) -> Result<()> {
        self.inverse_impl(comm, spectrum, real, layout, false)
    }

    fn inverse_impl<C: Comm + ?Sized>(
        &mut self,
        comm: &C,
        spectrum: &mut [Complex64],
        real: &mut [f64],
        layout: RealLayout,
        checked: bool,
    ) -> Result<()> {
        let t0 = Stamp::now();
        if checked {
            let local = self.check_inverse(spectrum, real);
            comm.agree(local.map_err(|e| e.to_string()))?;
        }
        debug_assert_eq!(real.len(), self.xs.len(self.rank) * layout.plane);
        debug_assert_eq!(spectrum.len(), self.spectrum_len());
        let [m1, m2, m3] = self.m;
        let mzc = self.mzc;
        if !spectrum.is_empty() {
            let fs = self.ix.get_inplace_scratch_len();
            let ix = &self.ix;
            spectrum.par_chunks_mut(m1 * X_LINES).for_each(|c| {
                with_scratch(0, fs, |_, scr| ix.process_with_scratch(c, scr));
            });
        }
        if self.size > 1 {
            self.pack_inverse(spectrum);
        }
        let t3 = Stamp::now();
        if self.size > 1 {
            comm.all_to_all_v_c64(&self.r, &self.from_counts, &mut self.s, &self.to_counts)?;
        }
        let t4 = Stamp::now();
        let nxl = self.xs.len(self.rank);
        if nxl == 0 {
            self.timings = FftTimings::from_stamps(t0, t3, t4);
            return Ok(());
        }
        // On one rank the spectrum is already in the [y][kz][x_local] layout of the receive buffer.
        let s: &[Complex64] = if self.size == 1 { spectrum } else { &self.s };
        // [y][kz][x_local] into [x_local][y][kz], XB x-planes per task (contiguous reads of XB values)
        self.a
            .par_chunks_mut(XB * m2 * mzc)
            .enumerate()
            .for_each(|(c, ac)| {
                let x0 = c * XB;
                let nx = ac.len() / (m2 * mzc);
                for y in 0..m2 {
                    for kz in 0..mzc {
                        let o = (y * mzc + kz) * nxl + x0;
                        for (i, v) in s[o..o + nx].iter().enumerate() {
                            ac[(i * m2 + y) * mzc + kz] = *v;
                        }
                    }
                }
            });
        let (c2r, iy) = (&self.c2r, &self.iy);
        let RealLayout { plane, row, first } = layout;
        real.par_chunks_mut(plane)
            .zip(self.a.par_chunks_mut(m2 * mzc))
            .for_each(|(rp, ap)| {
                let rs = c2r.get_scratch_len();
                let fs = iy.get_inplace_scratch_len();
                with_scratch(m2 * mzc, rs.max(fs), |tmp, scr| {
                    transpose::transpose(ap, tmp, mzc, m2);
                    iy.process_with_scratch(tmp, &mut scr[..fs]);
                    transpose::transpose(tmp, ap, m2, mzc);
                    for y in 0..m2 {
                        let line = &mut ap[y * mzc..(y + 1) * mzc];
                        line[0].im = 0.0;
                        if m3.is_multiple_of(2) {
                            line[mzc - 1].im = 0.0;
                        }
                        let o = first + y * row;
                        let out = &mut rp[o..o + m3];
                        // Lengths come from the plan's sizes and the imaginary parts that realfft
                        // checks were just zeroed, so it cannot refuse them.
                        let _ = c2r.process_with_scratch(line, out, &mut scr[..rs]);
                    }
                });
            });
        self.timings = FftTimings::from_stamps(t0, t3, t4);
        Ok(())
    }

    /// `r` blocks (by source rank) of `[y_local][kz][x in X_r]` into the spectrum `[y_local][kz][x]`.
    fn unpack_forward(&self, spectrum: &mut [Complex64]) {
        let m1 = self.m[0];
        let lines = self.ys.len(self.rank) * self.mzc;
        if lines == 0 {
            return;
        }
        let (r, xs) = (&self.r, &self.xs);
        spectrum
            .par_chunks_mut(m1)
            .enumerate()
            .for_each(|(line, out)| {
                for src in 0..self.size {
                    let xr = xs.range(src);
                    let n = xr.len();
                    let base = lines * xr.start + line * n;
                    out[xr].copy_from_slice(&r[base..base + n]);
                }
            });
    }

    /// The spectrum `[y_local][kz][x]` into `r` blocks (by destination rank) of `[y_local][kz][x in X_r]`.
    fn pack_inverse(&mut self, spectrum: &[Complex64]) {
        let m1 = self.m[0];
        let lines = self.ys.len(self.rank) * self.mzc;
        if lines == 0 {
            return;
        }
        let mut rest = &mut self.r[..];
        let mut blocks = Vec::new();
        for dst in 0..self.size {
            let (b, t) = rest.split_at_mut(lines * self.xs.len(dst));
            blocks.push((self.xs.range(dst), b));
            rest = t;
        }
        blocks.into_iter().for_each(|(xr, b)| {
            let n = xr.len();
            if n == 0 {
                return;
            }
            b.par_chunks_mut(n)
                .zip(spectrum.par_chunks(m1))
                .for_each(|(o, line)| {
                    o.copy_from_slice(&line[xr.clone()]);
                });
        });
    }

    fn check_forward(&self, real: &[f64], spectrum: &[Complex64]) -> Result<()> {
        check_len("real", real.len(), self.real_len())?;
        check_len("spectrum", spectrum.len(), self.spectrum_len())?;
        let [_, m2, m3] = self.m;
        let x0 = self.xs.start(self.rank);
        if let Some(i) = first_non_finite(real, |v: &f64| v.is_finite()) {
            let (x, y, z) = (i / (m2 * m3), (i / m3) % m2, i % m3);
            return Err(DistError::NonFinite {
                name: "real",
                index: [x0 + x, y, z],
                value: format!("{:e}", real[i]),
            });
        }
        Ok(())
    }

    fn check_inverse(&self, spectrum: &[Complex64], real: &[f64]) -> Result<()> {
        check_len("spectrum", spectrum.len(), self.spectrum_len())?;
        check_len("real", real.len(), self.real_len())?;
        let (m1, mzc) = (self.m[0], self.mzc);
        let y0 = self.ys.start(self.rank);
        if let Some(i) = first_non_finite(spectrum, |v: &Complex64| {
            v.re.is_finite() && v.im.is_finite()
        }) {
            let (y, kz, x) = (i / (mzc * m1), (i / m1) % mzc, i % m1);
            return Err(DistError::NonFinite {
                name: "spectrum",
                index: [x, y0 + y, kz],
                value: format!("{:e}", spectrum[i]),
            });
        }
        Ok(())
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

/// The first index (in storage order) whose entry fails `finite`, searched in parallel.
fn first_non_finite<T: Sync>(data: &[T], finite: impl Fn(&T) -> bool + Sync) -> Option<usize> {
    const CHUNK: usize = 1 << 14;
    data.par_chunks(CHUNK)
        .enumerate()
        .filter_map(|(c, ch)| ch.iter().position(|v| !finite(v)).map(|i| c * CHUNK + i))
        .min()
}

#[cfg(test)]
mod tests {
    use std::f64::consts::PI;

    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;
    use rustfft::num_complex::Complex64;

    use super::DistFft3d;
    use crate::comm::SerialComm;
    use crate::dist::DistError;
    use crate::ewald::fft3d::Fft3d;
    use crate::ewald::spread::GridGeometry;
    use crate::periodic_box::PeriodicBox;

    fn random_grid(m: [usize; 3], seed: u64) -> Vec<f64> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        (0..m[0] * m[1] * m[2])
            .map(|_| rng.gen_range(-1.0..1.0))
            .collect()
    }

    /// The naive DFT `G(kx, ky, kz) = sum_m g_m e^{-2 pi i (kx x/M1 + ky y/M2 + kz z/M3)}` in the
    /// spectrum layout `[ky][kz][kx]`, with the phases reduced exactly in integers.
    fn naive_dft(m: [usize; 3], g: &[f64]) -> Vec<Complex64> {
        let mzc = m[2] / 2 + 1;
        let tw = |d: usize| -> Vec<Complex64> {
            (0..m[d])
                .map(|j| Complex64::from_polar(1.0, -2.0 * PI * j as f64 / m[d] as f64))
                .collect()
        };
        let (t1, t2, t3) = (tw(0), tw(1), tw(2));
        let mut out = vec![Complex64::default(); m[1] * mzc * m[0]];
        for ky in 0..m[1] {
            for kz in 0..mzc {
                for kx in 0..m[0] {
                    let mut s = Complex64::default();
                    for x in 0..m[0] {
                        for y in 0..m[1] {
                            let p = t1[kx * x % m[0]] * t2[ky * y % m[1]];
                            for z in 0..m[2] {
                                s += g[(x * m[1] + y) * m[2] + z] * p * t3[kz * z % m[2]];
                            }
                        }
                    }
                    out[(ky * mzc + kz) * m[0] + kx] = s;
                }
            }
        }
        out
    }

    fn max_abs_diff(a: &[Complex64], b: &[Complex64]) -> f64 {
        a.iter()
            .zip(b)
            .map(|(x, y)| (x - y).norm())
            .fold(0.0, f64::max)
    }

    #[test]
    fn forward_matches_naive_dft_on_awkward_grids() {
        let comm = SerialComm::new();
        for (m, seed) in [
            ([6, 10, 9], 1),
            ([5, 7, 8], 2),
            ([1, 3, 2], 3),
            ([4, 1, 1], 4),
        ] {
            let g = random_grid(m, seed);
            let mut fft = DistFft3d::new(&comm, m).unwrap();
            let mut real = g.clone();
            let mut spec = vec![Complex64::default(); fft.spectrum_len()];
            fft.forward(&comm, &mut real, &mut spec).unwrap();
            let want = naive_dft(m, &g);
            // |g| <= 1 and N <= 540 terms: each naive term carries at most ~4 eps of relative error
            // (three table twiddles and a product), so the naive sum is within N 4 eps ~ 2.4e-13 of the
            // exact DFT; the FFT's error is O(eps log N) times the RMS, far smaller. 1e-12 is 4x that bound.
            let err = max_abs_diff(&spec, &want);
            assert!(err < 1e-12, "grid {m:?}: max |FFT - DFT| = {err:e}");
        }
    }

    #[test]
    fn inverse_of_forward_is_n_times_identity() {
        let comm = SerialComm::new();
        for m in [[6, 10, 9], [8, 6, 10], [3, 5, 1]] {
            let g = random_grid(m, 7);
            let n = (m[0] * m[1] * m[2]) as f64;
            let mut fft = DistFft3d::new(&comm, m).unwrap();
            let mut real = g.clone();
            let mut spec = vec![Complex64::default(); fft.spectrum_len()];
            fft.forward(&comm, &mut real, &mut spec).unwrap();
            fft.inverse(&comm, &mut spec, &mut real).unwrap();
            // Round trip of an FFT: O(eps log2 N) relative error per entry, with |g| <= 1 and
            // log2 N < 10 this is ~1e-15; 1e-13 leaves a wide margin for the 1/N rescaling.
            let err = real
                .iter()
                .zip(&g)
                .map(|(r, g)| (r / n - g).abs())
                .fold(0.0, f64::max);
            assert!(err < 1e-13, "grid {m:?}: round-trip error {err:e}");
        }
    }

    #[test]
    fn inverse_of_a_real_field_ignores_the_imaginary_parts_it_must() {
        // A real field's kz = 0 (and even-M3 Nyquist) entries have zero imaginary part. Any imaginary part
        // there is ignored: the inverse of a spectrum perturbed there equals the inverse of the true one.
        let comm = SerialComm::new();
        let m = [4, 6, 8];
        let mut fft = DistFft3d::new(&comm, m).unwrap();
        let g = random_grid(m, 11);
        let mut real = g.clone();
        let mut spec = vec![Complex64::default(); fft.spectrum_len()];
        fft.forward(&comm, &mut real, &mut spec).unwrap();
        let mzc = fft.mzc();
        let mut pert = spec.clone();
        let mut delta = vec![Complex64::default(); spec.len()];
        for (i, d) in delta.iter_mut().enumerate() {
            let kz = (i / m[0]) % mzc;
            if kz == 0 || kz == mzc - 1 {
                *d = Complex64::new(0.0, 1.0);
            }
        }
        // delta = i at every (ky, kx) of kz = 0 and kz = M3/2: its inverse in x and y is
        // i M1 M2 at (x, y) = (0, 0) and zero elsewhere, a purely imaginary change of exactly the entries
        // whose imaginary part the real inverse must ignore.
        for (p, d) in pert.iter_mut().zip(&delta) {
            *p += d;
        }
        let mut r1 = vec![0.0; g.len()];
        let mut r2 = vec![0.0; g.len()];
        fft.inverse(&comm, &mut spec, &mut r1).unwrap();
        fft.inverse(&comm, &mut pert, &mut r2).unwrap();
        // Both inverses are the same real field up to the round-off of an FFT of O(N) values.
        let err = r1
            .iter()
            .zip(&r2)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(err < 1e-11, "error {err:e}");
    }

    #[test]
    fn matches_the_single_node_fft_layout() {
        // The distributed spectrum on one rank is the single-node spectrum B[y][kz][x], and the inverse
        // is the single-node inverse: both run the same plans on the same lines, with only data moves in
        // between, so they agree to the last bit; a tolerance of 1e-14 relative keeps the test about
        // layout, not about bits.
        let comm = SerialComm::new();
        let m = [6, 10, 9];
        let bx = PeriodicBox::new([1.0, 2.0, 3.0]).unwrap();
        let geo = GridGeometry::new(&bx, m, 4);
        let g = random_grid(m, 5);
        let serial = Fft3d::new(m);
        let mut padded = vec![0.0; geo.len()];
        for x in 0..m[0] {
            for y in 0..m[1] {
                for z in 0..m[2] {
                    let o = ((x + geo.off) * geo.mp[1] + y + geo.off) * geo.mp[2] + z + geo.off;
                    padded[o] = g[(x * m[1] + y) * m[2] + z];
                }
            }
        }
        let mut a = vec![Complex64::default(); serial.complex_len()];
        let mut b = vec![Complex64::default(); serial.complex_len()];
        serial.forward(&geo, &mut padded, &mut a, &mut b);
        let mut fft = DistFft3d::new(&comm, m).unwrap();
        let mut real = g.clone();
        let mut spec = vec![Complex64::default(); fft.spectrum_len()];
        fft.forward(&comm, &mut real, &mut spec).unwrap();
        let scale = b.iter().map(|v| v.norm()).fold(0.0, f64::max);
        assert!(max_abs_diff(&spec, &b) <= 1e-14 * scale);
        serial.inverse(&geo, &mut b, &mut a, &mut padded);
        fft.inverse(&comm, &mut spec, &mut real).unwrap();
        for x in 0..m[0] {
            for y in 0..m[1] {
                for z in 0..m[2] {
                    let o = ((x + geo.off) * geo.mp[1] + y + geo.off) * geo.mp[2] + z + geo.off;
                    let d = (padded[o] - real[(x * m[1] + y) * m[2] + z]).abs();
                    assert!(d <= 1e-14 * scale, "({x},{y},{z}): {d:e}");
                }
            }
        }
    }

    #[test]
    fn bad_input_is_refused_with_a_clear_error() {
        let comm = SerialComm::new();
        let e = DistFft3d::new(&comm, [4, 0, 4]).unwrap_err();
        assert!(
            e.to_string().contains("invalid grid size `m` = [4, 0, 4]"),
            "{e}"
        );
        let m = [3, 4, 5];
        let mut fft = DistFft3d::new(&comm, m).unwrap();
        let mut spec = vec![Complex64::default(); fft.spectrum_len()];
        let mut short = vec![0.0; 59];
        let e = fft.forward(&comm, &mut short, &mut spec).unwrap_err();
        assert_eq!(
            e.to_string(),
            "rank 0 of 1 failed: length mismatch: `real` has 59 entries, this rank's part needs 60"
        );
        let mut real = vec![0.0; 60];
        real[(2 * 4 + 1) * 5 + 3] = f64::NAN;
        let e = fft.forward(&comm, &mut real, &mut spec).unwrap_err();
        assert_eq!(
            e.to_string(),
            "rank 0 of 1 failed: `real` is not finite at global grid index [2, 1, 3]: NaN"
        );
        spec[7] = Complex64::new(f64::INFINITY, 0.0);
        let e = fft.inverse(&comm, &mut spec, &mut real).unwrap_err();
        // entry 7 of [y][kz][x] with M1 = 3, 3 kz values: y 0, kz 2, x 1
        assert!(
            e.to_string()
                .contains("`spectrum` is not finite at global grid index [1, 0, 2]"),
            "{e}"
        );
        assert!(matches!(e, DistError::Comm(_)));
    }

    #[test]
    fn communication_volume_of_one_rank_is_zero() {
        let comm = SerialComm::new();
        let fft = DistFft3d::new(&comm, [8, 8, 8]).unwrap();
        assert_eq!((fft.bytes_sent(), fft.bytes_moved()), (0, 0));
        assert_eq!((fft.local_x(), fft.local_y()), (0..8, 0..8));
    }
}
