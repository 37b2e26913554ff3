//! k-space scaling of the gridded spectrum: the Fourier multiplier of the kernel times the deconvolution
//! by the window's transform (once for spreading, once for gathering), `W(k) = G^F(k) g^(k)/(V F(k)^2)`
//! with `F(k) = F1(k1 h1) F2(k2 h2) F3(k3 h3)` in grid units (see `plan.rs` for the derivation). The
//! `k = 0` mode and the Nyquist modes are set to zero.

use rayon::prelude::{IndexedParallelIterator, ParallelIterator, ParallelSlice, ParallelSliceMut};
use rustfft::num_complex::Complex64;

use super::window::Window;
use crate::kernels::stresslet;
use crate::periodic_box::PeriodicBox;

/// Per-dimension wavenumbers and scaling factors of one grid.
#[derive(Clone, Debug)]
pub struct KSpace {
    m: [usize; 3],
    mzc: usize,
    /// Wavenumbers per dimension (the last of length `m_z/2 + 1`).
    pub(crate) k: [Vec<f64>; 3],
    /// `e^{-k_d^2/(4 xi^2)}/F_d(k_d h_d)^2`, zero at the Nyquist index.
    pub(crate) e: [Vec<f64>; 3],
    xi: f64,
    inv_v: f64,
}

impl KSpace {
    /// The factors of an `m` grid in `bx` for splitting `xi` and window `win`.
    pub fn new(bx: &PeriodicBox, m: [usize; 3], xi: f64, win: &Window) -> Self {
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
        KSpace {
            m,
            mzc,
            k,
            e,
            xi,
            inv_v: 1.0 / bx.volume(),
        }
    }

    /// `8 pi (1 + k^2/(4 xi^2)) e1 e2 e3/(k^4 V)` and `k`, `k^2` at the mode `(y, kz, x)`.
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

    /// Scales the three force spectra in place into the velocity spectra of the Stokeslet:
    /// `W = c(k) (k^2 I - k k) g^`.
    pub fn scale_stokeslet(&self, b: &mut [Vec<Complex64>]) {
        let [m1, _, _] = self.m;
        let mzc = self.mzc;
        let (b0, rest) = b.split_at_mut(1);
        let (b1, b2) = rest.split_at_mut(1);
        let cs = mzc * m1;
        b0[0]
            .par_chunks_mut(cs)
            .zip(b1[0].par_chunks_mut(cs))
            .zip(b2[0].par_chunks_mut(cs))
            .enumerate()
            .for_each(|(y, ((c0, c1), c2))| {
                for z in 0..mzc {
                    for x in 0..m1 {
                        let i = z * m1 + x;
                        let (c, k, k2) = self.coef(x, y, z);
                        let g = [c0[i], c1[i], c2[i]];
                        let kg = g[0] * k[0] + g[1] * k[1] + g[2] * k[2];
                        c0[i] = (g[0] * k2 - kg * k[0]) * c;
                        c1[i] = (g[1] * k2 - kg * k[1]) * c;
                        c2[i] = (g[2] * k2 - kg * k[2]) * c;
                    }
                }
            });
    }

    /// Scales the six symmetric dipole spectra `[xx, yy, zz, xy, xz, yz]` into the three velocity spectra
    /// of the stresslet (in `b[0..3]`): `W = i c(k) [k^2 (2 q k + tr(q) k) - 2 k (k.q.k)]`.
    pub fn scale_stresslet(&self, b: &mut [Vec<Complex64>]) {
        let [m1, _, _] = self.m;
        let mzc = self.mzc;
        let (b0, rest) = b.split_at_mut(1);
        let (b1, rest) = rest.split_at_mut(1);
        let (b2, rest) = rest.split_at_mut(1);
        let (b3, rest) = rest.split_at_mut(1);
        let (b4, b5) = rest.split_at_mut(1);
        let cs = mzc * m1;
        b0[0]
            .par_chunks_mut(cs)
            .zip(b1[0].par_chunks_mut(cs))
            .zip(b2[0].par_chunks_mut(cs))
            .zip(b3[0].par_chunks(cs))
            .zip(b4[0].par_chunks(cs))
            .zip(b5[0].par_chunks(cs))
            .enumerate()
            .for_each(|(y, (((((c0, c1), c2), c3), c4), c5))| {
                for z in 0..mzc {
                    for x in 0..m1 {
                        let i = z * m1 + x;
                        let (c, k, k2) = self.coef(x, y, z);
                        let q = [c0[i], c1[i], c2[i], c3[i], c4[i], c5[i]];
                        let re = stresslet::fourier_sym_unscaled(k, k2, q.map(|v| v.re));
                        let im = stresslet::fourier_sym_unscaled(k, k2, q.map(|v| v.im));
                        // i c (re + i im) = c (-im + i re)
                        c0[i] = Complex64::new(-im[0] * c, re[0] * c);
                        c1[i] = Complex64::new(-im[1] * c, re[1] * c);
                        c2[i] = Complex64::new(-im[2] * c, re[2] * c);
                    }
                }
            });
    }

    /// The Stokeslet's velocity spectra on the x-lines `l0..l0 + n` (`l = y mzc + kz`) from the three
    /// force spectra, the map of [`Self::scale_stokeslet`] on those lines: `ins[(j * n + i) * m1 + x]`
    /// is mode `x` of line `l0 + i` of force component `j`, and `outs` (the same layout) receives the
    /// velocity components (the visitor of [`super::fft3d::Fft3d::x_fused`]). The per-line factors are
    /// taken out of the x loop.
    pub fn stokeslet_lines(&self, l0: usize, ins: &[Complex64], outs: &mut [Complex64]) {
        let m1 = self.m[0];
        let mzc = self.mzc;
        let n = outs.len() / (3 * m1);
        debug_assert_eq!(ins.len(), 3 * n * m1);
        let f0 = 8.0 * std::f64::consts::PI * self.inv_v;
        let i4x = 1.0 / (4.0 * self.xi * self.xi);
        let (o0, rest) = outs.split_at_mut(n * m1);
        let (o1, o2) = rest.split_at_mut(n * m1);
        for i in 0..n {
            let l = l0 + i;
            let (y, z) = (l / mzc, l % mzc);
            let (ky, kz) = (self.k[1][y], self.k[2][z]);
            let kyz2 = ky * ky + kz * kz;
            let eyz = f0 * self.e[1][y] * self.e[2][z];
            let q: [&[Complex64]; 3] =
                std::array::from_fn(|j| &ins[(j * n + i) * m1..(j * n + i + 1) * m1]);
            let r = i * m1..(i + 1) * m1;
            let (o0, o1, o2) = (&mut o0[r.clone()], &mut o1[r.clone()], &mut o2[r]);
            for x in 0..m1 {
                let kx = self.k[0][x];
                let k2 = kx * kx + kyz2;
                let c = if k2 == 0.0 {
                    0.0
                } else {
                    (1.0 + k2 * i4x) * eyz * self.e[0][x] / (k2 * k2)
                };
                let g = [q[0][x], q[1][x], q[2][x]];
                let kg = g[0] * kx + g[1] * ky + g[2] * kz;
                o0[x] = (g[0] * k2 - kg * kx) * c;
                o1[x] = (g[1] * k2 - kg * ky) * c;
                o2[x] = (g[2] * k2 - kg * kz) * c;
            }
        }
    }

    /// The stresslet's velocity spectra on the x-lines `l0..l0 + n` (`l = y mzc + kz`) from the
    /// spectra of the six symmetric dipole components (layout `[xx, yy, zz, xy, xz, yz]`), the map of
    /// [`Self::scale_stresslet`] on those lines: `ins[(j * n + i) * m1 + x]` is mode `x` of line
    /// `l0 + i` of component `j`, and `outs[(e * n + i) * m1 + x]` receives velocity component `e`
    /// there (the visitor of [`super::fft3d::Fft3d::x_fused`]). The per-line factors are taken out of
    /// the x loop.
    pub fn stresslet_lines(&self, l0: usize, ins: &[Complex64], outs: &mut [Complex64]) {
        let m1 = self.m[0];
        let mzc = self.mzc;
        let n = outs.len() / (3 * m1);
        debug_assert_eq!(ins.len(), 6 * n * m1);
        let f0 = 8.0 * std::f64::consts::PI * self.inv_v;
        let i4x = 1.0 / (4.0 * self.xi * self.xi);
        let (o0, rest) = outs.split_at_mut(n * m1);
        let (o1, o2) = rest.split_at_mut(n * m1);
        for i in 0..n {
            let l = l0 + i;
            let (y, z) = (l / mzc, l % mzc);
            let (ky, kz) = (self.k[1][y], self.k[2][z]);
            let kyz2 = ky * ky + kz * kz;
            let eyz = f0 * self.e[1][y] * self.e[2][z];
            let q: [&[Complex64]; 6] =
                std::array::from_fn(|j| &ins[(j * n + i) * m1..(j * n + i + 1) * m1]);
            let r = i * m1..(i + 1) * m1;
            let (o0, o1, o2) = (&mut o0[r.clone()], &mut o1[r.clone()], &mut o2[r]);
            for x in 0..m1 {
                let kx = self.k[0][x];
                let k2 = kx * kx + kyz2;
                let cf = if k2 == 0.0 {
                    0.0
                } else {
                    (1.0 + k2 * i4x) * eyz * self.e[0][x] / (k2 * k2)
                };
                let k = [kx, ky, kz];
                let re = stresslet::fourier_sym_unscaled(k, k2, q.map(|c| c[x].re));
                let im = stresslet::fourier_sym_unscaled(k, k2, q.map(|c| c[x].im));
                // i cf (re + i im) = cf (-im + i re)
                o0[x] = Complex64::new(-im[0] * cf, re[0] * cf);
                o1[x] = Complex64::new(-im[1] * cf, re[1] * cf);
                o2[x] = Complex64::new(-im[2] * cf, re[2] * cf);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::fft3d::LINES;
    use super::*;
    use rand::{Rng, SeedableRng};

    /// The line-by-line maps of the fused pass equal the all-at-once scalings, for both kernels (the
    /// same arithmetic on the same modes, factored differently: equal to round-off, `1e-13` of the
    /// largest output).
    #[test]
    fn lines_equal_scaled() {
        let bx = PeriodicBox::new([1.0, 1.5, 2.0]).unwrap();
        let m = [8, 10, 12];
        let ks = KSpace::new(&bx, m, 6.0, &Window::new(6, 13.8));
        let len = m[0] * m[1] * (m[2] / 2 + 1);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        for ncomp in [3, 6] {
            let q: Vec<Vec<Complex64>> = (0..ncomp)
                .map(|_| {
                    (0..len)
                        .map(|_| Complex64::new(rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0)))
                        .collect()
                })
                .collect();
            let mut all = q.clone();
            if ncomp == 3 {
                ks.scale_stokeslet(&mut all);
            } else {
                ks.scale_stresslet(&mut all);
            }
            // spectra in the layout `[y][kz][x]`, so that a chunk of lines is contiguous in each
            let m1 = m[0];
            let nl = len / m1;
            let mut acc = vec![vec![Complex64::default(); len]; 3];
            for l0 in (0..nl).step_by(LINES) {
                let n = LINES.min(nl - l0);
                let mut ins = Vec::new();
                for comp in &q {
                    ins.extend_from_slice(&comp[l0 * m1..(l0 + n) * m1]);
                }
                let mut outs = vec![Complex64::default(); 3 * n * m1];
                if ncomp == 3 {
                    ks.stokeslet_lines(l0, &ins, &mut outs);
                } else {
                    ks.stresslet_lines(l0, &ins, &mut outs);
                }
                for (e, a) in acc.iter_mut().enumerate() {
                    a[l0 * m1..(l0 + n) * m1].copy_from_slice(&outs[e * n * m1..(e + 1) * n * m1]);
                }
            }
            let scale = all[..3]
                .iter()
                .flatten()
                .map(|v| v.norm())
                .fold(0.0, f64::max);
            for j in 0..3 {
                for i in 0..len {
                    assert!(
                        (all[j][i] - acc[j][i]).norm() <= 1e-13 * scale,
                        "{ncomp} components, spectrum {j}, mode {i}"
                    );
                }
            }
        }
    }
}
