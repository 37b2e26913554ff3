//! The 3-D real-to-complex FFT of the grid, built on realfft (z lines) and rustfft (y and x lines), with
//! rayon over planes and lines.
//!
//! Layouts: the real grid is the padded spreading grid (x-planes, y-rows, z contiguous), of which the
//! main region is transformed. After the z (real-to-complex) and y transforms, plane by plane in the
//! complex buffer `A` (`[x][y][kz]`, `kz < M3/2 + 1`), the data are transposed into the spectrum
//! `B` (`[y][kz][x]`, x contiguous) and transformed along x. The inverse runs the same steps backwards.
//! Transforms are unnormalised: `forward` computes `sum_m g_m e^{-i k.x_m}`, `inverse` computes
//! `sum_k W_k e^{+i k.x_m}`.

use std::cell::RefCell;
use std::sync::Arc;

use rayon::prelude::{
    IndexedParallelIterator, IntoParallelIterator, ParallelIterator, ParallelSliceMut,
};
use realfft::{ComplexToReal, RealFftPlanner, RealToComplex};
use rustfft::num_complex::Complex64;
use rustfft::{Fft, FftPlanner};

use super::spread::GridGeometry;

thread_local! {
    static SCRATCH: RefCell<(Vec<Complex64>, Vec<Complex64>)> = const { RefCell::new((Vec::new(), Vec::new())) };
}

/// Runs `f` with two per-thread scratch buffers of at least the given lengths (grown on first use only).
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

/// FFT plans of one grid size.
pub struct Fft3d {
    m: [usize; 3],
    mzc: usize,
    r2c: Arc<dyn RealToComplex<f64>>,
    c2r: Arc<dyn ComplexToReal<f64>>,
    fy: Arc<dyn Fft<f64>>,
    iy: Arc<dyn Fft<f64>>,
    fx: Arc<dyn Fft<f64>>,
    ix: Arc<dyn Fft<f64>>,
}

impl std::fmt::Debug for Fft3d {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Fft3d({:?})", self.m)
    }
}

/// Base pointers of the grids of [`Fft3d::x_fused`], shared by its tasks, which touch disjoint lines.
struct Grids(Vec<*mut Complex64>);

// SAFETY: the pointers are only dereferenced inside `Fft3d::x_fused`, whose tasks read and write
// disjoint sets of elements (their own chunks of lines) while the grids are mutably borrowed by it.
unsafe impl Sync for Grids {}

/// Planes per parallel task in the inverse transpose (a cache line holds 4 complex numbers).
const XB: usize = 4;

/// x-lines per task in [`Fft3d::x_fused`] (16 lines of 16 bytes per x: a contiguous read of
/// 256 bytes from each x-row of the intermediate buffer).
pub const LINES: usize = 16;

impl Fft3d {
    /// Plans the transforms of an `m` grid.
    pub fn new(m: [usize; 3]) -> Self {
        let mut rp = RealFftPlanner::<f64>::new();
        let mut cp = FftPlanner::<f64>::new();
        Fft3d {
            m,
            mzc: m[2] / 2 + 1,
            r2c: rp.plan_fft_forward(m[2]),
            c2r: rp.plan_fft_inverse(m[2]),
            fy: cp.plan_fft_forward(m[1]),
            iy: cp.plan_fft_inverse(m[1]),
            fx: cp.plan_fft_forward(m[0]),
            ix: cp.plan_fft_inverse(m[0]),
        }
    }

    /// Length of the complex buffers `A` and `B`: `M1 M2 (M3/2 + 1)`.
    pub fn complex_len(&self) -> usize {
        self.m[0] * self.m[1] * self.mzc
    }

    /// Number of kz values, `M3/2 + 1`.
    pub fn mzc(&self) -> usize {
        self.mzc
    }

    /// Forward transform of the main region of the padded real grid (destroyed) into the spectrum `b`,
    /// using `a` as the intermediate buffer.
    pub fn forward(
        &self,
        g: &GridGeometry,
        real: &mut [f64],
        a: &mut [Complex64],
        b: &mut [Complex64],
    ) {
        let [m1, m2, _] = self.m;
        let mzc = self.mzc;
        self.forward_zy(g, real, a);
        let a = &*a;
        b.par_chunks_mut(mzc * m1).enumerate().for_each(|(y, bc)| {
            // tiles of XB x-rows: XB read streams, XB consecutive writes per kz
            for x0 in (0..m1).step_by(XB) {
                let nx = XB.min(m1 - x0);
                for kz in 0..mzc {
                    for i in 0..nx {
                        bc[kz * m1 + x0 + i] = a[((x0 + i) * m2 + y) * mzc + kz];
                    }
                }
            }
        });
        let fs = self.fx.get_inplace_scratch_len();
        b.par_chunks_mut(m1 * 16).for_each(|c| {
            with_scratch(0, fs, |_, scr| self.fx.process_with_scratch(c, scr));
        });
    }

    /// The first two stages of [`Fft3d::forward`]: the z (real-to-complex) and y transforms of the main
    /// region of the padded real grid (destroyed) into `a`, laid out `[x][y][kz]`.
    pub fn forward_zy(&self, g: &GridGeometry, real: &mut [f64], a: &mut [Complex64]) {
        let [m1, m2, m3] = self.m;
        let mzc = self.mzc;
        let plane_p = g.plane();
        let (off, m3p) = (g.off, g.mp[2]);
        let main = &mut real[off * plane_p..(off + m1) * plane_p];
        main.par_chunks_mut(plane_p)
            .zip(a.par_chunks_mut(m2 * mzc))
            .for_each(|(rp, ap)| {
                let rs = self.r2c.get_scratch_len();
                let fs = self.fy.get_inplace_scratch_len();
                with_scratch(m2 * mzc, rs.max(fs), |tmp, scr| {
                    for y in 0..m2 {
                        let o = (y + off) * m3p + off;
                        let input = &mut rp[o..o + m3];
                        let out = &mut ap[y * mzc..(y + 1) * mzc];
                        self.r2c
                            .process_with_scratch(input, out, &mut scr[..rs])
                            .expect("sizes match the plan");
                    }
                    // y transform: transpose to [kz][y] (tiled, the `transpose` crate), transform the
                    // rows, transpose back
                    transpose::transpose(ap, tmp, mzc, m2);
                    self.fy.process_with_scratch(tmp, &mut scr[..fs]);
                    transpose::transpose(tmp, ap, m2, mzc);
                });
            });
    }

    /// The x stages of a forward transform, a k-space map and an inverse transform in one pass over
    /// memory, for grids made by [`Fft3d::forward_zy`] (layout `[x][y][kz]`): for each chunk of
    /// [`LINES`] x-lines `l = y mzc + kz`, the lines of every `zy[j]` are copied into a per-thread
    /// buffer and transformed along x, `visit(l0, ins, outs)` maps them to `outs.len()/(n m1)` output
    /// spectra (`ins[(j * n + i) * m1 + x]` is mode `x` of line `l0 + i` of grid `j`, `n` lines in the
    /// chunk, `outs` the same layout), and the outputs are inverse transformed along x and written over
    /// the lines of `zy[0..nout]`, ready for [`Fft3d::inverse_zy`]. Neither the spectra nor their
    /// transposes are stored whole: each grid is read once and each output written once.
    pub fn x_fused<F>(&self, zy: &mut [&mut [Complex64]], nout: usize, visit: F)
    where
        F: Fn(usize, &[Complex64], &mut [Complex64]) + Sync,
    {
        let [m1, m2, _] = self.m;
        let nl = m2 * self.mzc;
        let k = zy.len();
        assert!(nout <= k, "x_fused: {nout} outputs written over {k} grids");
        assert!(
            zy.iter().all(|v| v.len() == m1 * nl),
            "x_fused: every grid has M1 M2 (M3/2 + 1) = {} modes",
            m1 * nl
        );
        let fs = self
            .fx
            .get_inplace_scratch_len()
            .max(self.ix.get_inplace_scratch_len());
        let grids = Grids(zy.iter_mut().map(|v| v.as_mut_ptr()).collect());
        let grids = &grids;
        (0..nl.div_ceil(LINES)).into_par_iter().for_each(|c| {
            let l0 = c * LINES;
            let n = LINES.min(nl - l0);
            with_scratch((k + nout) * n * m1, fs, |buf, scr| {
                let (ins, outs) = buf.split_at_mut(k * n * m1);
                for j in 0..k {
                    let dst = &mut ins[j * n * m1..(j + 1) * n * m1];
                    for x in 0..m1 {
                        // SAFETY: grid j has m1 nl elements (asserted), and x nl + l0 + n <= m1 nl;
                        // the lines l0..l0 + n are this task's alone (tasks own disjoint chunks of
                        // lines), so no other task writes the elements read here, and no reference
                        // to the grids is alive during the pass (`zy` is borrowed mutably).
                        let row =
                            unsafe { std::slice::from_raw_parts(grids.0[j].add(x * nl + l0), n) };
                        for (i, v) in row.iter().enumerate() {
                            dst[i * m1 + x] = *v;
                        }
                    }
                    self.fx.process_with_scratch(dst, scr);
                }
                visit(l0, ins, outs);
                for j in 0..nout {
                    let src = &mut outs[j * n * m1..(j + 1) * n * m1];
                    self.ix.process_with_scratch(src, scr);
                    for x in 0..m1 {
                        // SAFETY: as for the reads above: in bounds, and these elements (lines
                        // l0..l0 + n of grid j) are read and written by this task only.
                        let row = unsafe {
                            std::slice::from_raw_parts_mut(grids.0[j].add(x * nl + l0), n)
                        };
                        for (i, v) in row.iter_mut().enumerate() {
                            *v = src[i * m1 + x];
                        }
                    }
                }
            });
        });
    }

    /// Inverse transform of the spectrum `b` (destroyed) into the main region of the padded real grid,
    /// using `a` as the intermediate buffer. The padding is left untouched.
    pub fn inverse(
        &self,
        g: &GridGeometry,
        b: &mut [Complex64],
        a: &mut [Complex64],
        real: &mut [f64],
    ) {
        let [m1, m2, _] = self.m;
        let mzc = self.mzc;
        let fs = self.ix.get_inplace_scratch_len();
        b.par_chunks_mut(m1 * 16).for_each(|c| {
            with_scratch(0, fs, |_, scr| self.ix.process_with_scratch(c, scr));
        });
        let bb = &*b;
        a.par_chunks_mut(XB * m2 * mzc)
            .enumerate()
            .for_each(|(c, ac)| {
                let x0 = c * XB;
                let nx = ac.len() / (m2 * mzc);
                for y in 0..m2 {
                    for kz in 0..mzc {
                        let src = &bb[(y * mzc + kz) * m1 + x0..(y * mzc + kz) * m1 + x0 + nx];
                        for (i, v) in src.iter().enumerate() {
                            ac[(i * m2 + y) * mzc + kz] = *v;
                        }
                    }
                }
            });
        self.inverse_zy(g, a, real);
    }

    /// The last two stages of [`Fft3d::inverse`]: the inverse y and z (complex-to-real) transforms of
    /// `a` (destroyed), laid out `[x][y][kz]` with the x transforms done, into the main region of the
    /// padded real grid. The padding is left untouched.
    pub fn inverse_zy(&self, g: &GridGeometry, a: &mut [Complex64], real: &mut [f64]) {
        let [m1, m2, m3] = self.m;
        let mzc = self.mzc;
        let plane_p = g.plane();
        let (off, m3p) = (g.off, g.mp[2]);
        let main = &mut real[off * plane_p..(off + m1) * plane_p];
        main.par_chunks_mut(plane_p)
            .zip(a.par_chunks_mut(m2 * mzc))
            .for_each(|(rp, ap)| {
                let rs = self.c2r.get_scratch_len();
                let fs = self.iy.get_inplace_scratch_len();
                with_scratch(m2 * mzc, rs.max(fs), |tmp, scr| {
                    transpose::transpose(ap, tmp, mzc, m2);
                    self.iy.process_with_scratch(tmp, &mut scr[..fs]);
                    transpose::transpose(tmp, ap, m2, mzc);
                    for y in 0..m2 {
                        let line = &mut ap[y * mzc..(y + 1) * mzc];
                        line[0].im = 0.0;
                        if m3 % 2 == 0 {
                            line[mzc - 1].im = 0.0;
                        }
                        let o = (y + off) * m3p + off;
                        let out = &mut rp[o..o + m3];
                        self.c2r
                            .process_with_scratch(line, out, &mut scr[..rs])
                            .expect("sizes match the plan");
                    }
                });
            });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::periodic_box::PeriodicBox;
    use rand::{Rng, SeedableRng};

    /// The fused x pass with the identity map between a forward z-y and an inverse y-z transform is
    /// the unnormalised inverse of the forward transform: `M1 M2 M3` times the grid, to round-off
    /// (`1e-12` relative to that factor: a few hundred roundings of `1e-16` in each of the transforms
    /// of lengths 9, 10 and 12). Three grids in, two written back; odd and even sizes.
    #[test]
    fn fused_identity_is_inverse_of_forward() {
        let bx = PeriodicBox::new([1.0, 1.5, 2.0]).unwrap();
        for m in [[9, 10, 12], [8, 7, 11]] {
            let g = GridGeometry::new(&bx, m, 4);
            let fft = Fft3d::new(m);
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
            let grids: Vec<Vec<f64>> = (0..3)
                .map(|_| (0..g.len()).map(|_| rng.gen_range(-1.0..1.0)).collect())
                .collect();
            let mut zy: Vec<Vec<Complex64>> = grids
                .iter()
                .map(|r| {
                    let mut r = r.clone();
                    let mut a = vec![Complex64::default(); fft.complex_len()];
                    fft.forward_zy(&g, &mut r, &mut a);
                    a
                })
                .collect();
            let mut refs: Vec<&mut [Complex64]> = zy.iter_mut().map(|v| &mut v[..]).collect();
            fft.x_fused(&mut refs, 2, |_, ins, outs| {
                let len = outs.len();
                outs.copy_from_slice(&ins[..len]);
            });
            let total = (m[0] * m[1] * m[2]) as f64;
            for j in 0..2 {
                let mut back = vec![0.0; g.len()];
                fft.inverse_zy(&g, &mut zy[j], &mut back);
                let plane = g.plane();
                for x in 0..m[0] {
                    for y in 0..m[1] {
                        for z in 0..m[2] {
                            let i = (x + g.off) * plane + (y + g.off) * g.mp[2] + z + g.off;
                            assert!(
                                (back[i] - total * grids[j][i]).abs() <= 1e-12 * total,
                                "grid {j} at {x} {y} {z}: {} against {}",
                                back[i],
                                total * grids[j][i]
                            );
                        }
                    }
                }
            }
        }
    }
}
