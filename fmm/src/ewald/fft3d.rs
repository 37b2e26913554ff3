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

use rayon::prelude::{IndexedParallelIterator, ParallelIterator, ParallelSliceMut};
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

/// Planes per parallel task in the inverse transpose (a cache line holds 4 complex numbers).
const XB: usize = 4;

/// x-lines per task in [`Fft3d::forward_x_visit`] (16 lines of 16 bytes per x: a contiguous read of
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

    /// The last stage of [`Fft3d::forward`] for several grids at once, without writing their spectra:
    /// the x transforms of the lines `l = y mzc + kz` of each `zy[j]` (made by [`Fft3d::forward_zy`])
    /// are done in a per-thread buffer, [`LINES`] lines at a time, and handed to
    /// `visit(l0, lines, outs)`, where `lines[(j * n + i) * m1 + x]` is mode `x` of line `l0 + i` of
    /// grid `j` (`n = outs[0].len() / m1` lines) and `outs` are the matching chunks of the three
    /// spectra `out` (layout `[y][kz][x]`, as `forward`'s `b`).
    pub fn forward_x_visit<F>(&self, zy: &[&[Complex64]], out: &mut [Vec<Complex64>], visit: F)
    where
        F: Fn(usize, &[Complex64], [&mut [Complex64]; 3]) + Sync,
    {
        let [m1, m2, _] = self.m;
        let mzc = self.mzc;
        let nl = m2 * mzc;
        let k = zy.len();
        let fs = self.fx.get_inplace_scratch_len();
        let (o0, rest) = out.split_at_mut(1);
        let (o1, o2) = rest.split_at_mut(1);
        let cs = LINES * m1;
        o0[0]
            .par_chunks_mut(cs)
            .zip(o1[0].par_chunks_mut(cs))
            .zip(o2[0].par_chunks_mut(cs))
            .enumerate()
            .for_each(|(c, ((c0, c1), c2))| {
                let l0 = c * LINES;
                let n = c0.len() / m1;
                with_scratch(k * n * m1, fs, |lines, scr| {
                    for (j, src) in zy.iter().enumerate() {
                        let dst = &mut lines[j * n * m1..(j + 1) * n * m1];
                        for x in 0..m1 {
                            let row = &src[x * nl + l0..x * nl + l0 + n];
                            for (i, v) in row.iter().enumerate() {
                                dst[i * m1 + x] = *v;
                            }
                        }
                        self.fx.process_with_scratch(dst, scr);
                    }
                    visit(l0, lines, [c0, c1, c2]);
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
        let [m1, m2, m3] = self.m;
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
