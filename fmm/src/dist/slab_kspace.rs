//! k-space scaling of one rank's spectrum rows (the y rows `Y_r` of the slab-decomposed spectrum
//! `[y - Y_r.start][kz][x]` of [`super::DistFft3d`]): the same multiplier as the single-node
//! [`crate::ewald::kspace::KSpace`], `W(k) = G^F(k) g^(k)/(V F(k)^2)` with the Hasimoto-screened Fourier
//! multiplier `8 pi (1 + k^2/(4 xi^2)) e^{-k^2/(4 xi^2)}/k^4` times `(k^2 I - k k)` (Stokeslet) or
//! `i [k^2 (2 q k + tr(q) k) - 2 k (k.q.k)]` (stresslet, af Klinteberg and Tornberg 2014), and the
//! deconvolution by the window transform `F(k) = F1(k1 h1) F2(k2 h2) F3(k3 h3)` (DESIGN.md section 4).
//! The `k = 0` mode and the Nyquist modes are set to zero.

use std::ops::Range;

use rayon::prelude::{IndexedParallelIterator, IntoParallelRefMutIterator, ParallelIterator};
use rustfft::num_complex::Complex64;

use crate::ewald::window::EsWindow;
use crate::kernels::stresslet;
use crate::periodic_box::PeriodicBox;

/// Per-dimension wavenumbers and factors of one grid, for the rows `y` of one rank.
#[derive(Clone, Debug)]
pub(crate) struct SlabKSpace {
    m1: usize,
    mzc: usize,
    y: Range<usize>,
    k: [Vec<f64>; 3],
    /// `e^{-k_d^2/(4 xi^2)}/F_d(k_d h_d)^2`, zero at the Nyquist index.
    e: [Vec<f64>; 3],
    xi: f64,
    inv_v: f64,
}

impl SlabKSpace {
    /// The factors of an `m` grid in `bx` for splitting `xi` and window `win`, for spectrum rows `y`.
    pub fn new(bx: &PeriodicBox, m: [usize; 3], xi: f64, win: &EsWindow, y: Range<usize>) -> Self {
        let mzc = m[2] / 2 + 1;
        let lens = [m[0], m[1], mzc];
        let mut k: [Vec<f64>; 3] = Default::default();
        let mut e: [Vec<f64>; 3] = Default::default();
        for d in 0..3 {
            let h = bx.lengths[d] / m[d] as f64;
            for i in 0..lens[d] {
                let n = if i <= m[d] / 2 {
                    i as i64
                } else {
                    i as i64 - m[d] as i64
                };
                let kd = 2.0 * std::f64::consts::PI * n as f64 / bx.lengths[d];
                let f = win.transform(kd * h);
                k[d].push(kd);
                let nyq = m[d].is_multiple_of(2) && i == m[d] / 2;
                e[d].push(if nyq {
                    0.0
                } else {
                    (-kd * kd / (4.0 * xi * xi)).exp() / (f * f)
                });
            }
        }
        SlabKSpace {
            m1: m[0],
            mzc,
            y,
            k,
            e,
            xi,
            inv_v: 1.0 / bx.volume(),
        }
    }

    /// The scalar factor, `k` and `k^2` at the mode `(x, y, kz)` (global indices).
    #[inline]
    fn coef(&self, x: usize, y: usize, z: usize) -> (f64, [f64; 3], f64) {
        let kv = [self.k[0][x], self.k[1][y], self.k[2][z]];
        let k2 = kv[0] * kv[0] + kv[1] * kv[1] + kv[2] * kv[2];
        if k2 == 0.0 {
            return (0.0, kv, 1.0);
        }
        let s = k2 / (4.0 * self.xi * self.xi);
        let c = 8.0
            * std::f64::consts::PI
            * (1.0 + s)
            * self.e[0][x]
            * self.e[1][y]
            * self.e[2][z]
            * self.inv_v
            / (k2 * k2);
        (c, kv, k2)
    }

    /// Scales the force spectra `b[0..3]` (Stokeslet) or the symmetric dipole spectra
    /// `b[0..6] = [xx, yy, zz, xy, xz, yz]` (stresslet) in place into the three velocity spectra `b[0..3]`.
    pub fn scale(&self, b: &mut [Vec<Complex64>]) {
        let cs = self.mzc * self.m1;
        let ncomp = b.len();
        let n_rows = self.y.len();
        if n_rows == 0 {
            return;
        }
        // one task per local y row, holding that row of every component
        let mut rows: Vec<Vec<&mut [Complex64]>> = (0..n_rows).map(|_| Vec::new()).collect();
        for comp in b.iter_mut() {
            for (r, chunk) in rows.iter_mut().zip(comp.chunks_mut(cs)) {
                r.push(chunk);
            }
        }
        let y0 = self.y.start;
        rows.par_iter_mut().enumerate().for_each(|(yl, row)| {
            let y = y0 + yl;
            for z in 0..self.mzc {
                for x in 0..self.m1 {
                    let i = z * self.m1 + x;
                    let (c, k, k2) = self.coef(x, y, z);
                    if ncomp == 3 {
                        let g = [row[0][i], row[1][i], row[2][i]];
                        let kg = g[0] * k[0] + g[1] * k[1] + g[2] * k[2];
                        for d in 0..3 {
                            row[d][i] = (g[d] * k2 - kg * k[d]) * c;
                        }
                    } else {
                        let q: [Complex64; 6] = std::array::from_fn(|j| row[j][i]);
                        let re = stresslet::fourier_sym_unscaled(k, k2, q.map(|v| v.re));
                        let im = stresslet::fourier_sym_unscaled(k, k2, q.map(|v| v.im));
                        // i c (re + i im) = c (-im + i re)
                        for d in 0..3 {
                            row[d][i] = Complex64::new(-im[d] * c, re[d] * c);
                        }
                    }
                }
            }
        });
    }
}
