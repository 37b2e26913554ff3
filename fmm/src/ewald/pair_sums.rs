//! The inner loops of the real-space sum: the sources near one target cell staged in contiguous arrays,
//! then, per target, a filter collecting the staged sources within `r_c` and an evaluation of the
//! tabulated real-space kernel ([`crate::kernels::radial::RadialTable`]) at them.
//!
//! Two implementations of the filter and the evaluation: portable scalar code, and AVX-512 (a filter of
//! 16 single-precision lanes with a margin on the cutoff and `vpcompressd` of the indices, then 8
//! double-precision lanes, `vgatherdpd` for the positions and strengths, the table coefficients of each
//! lane loaded as rows and transposed in registers, fused multiply-adds for the Horner steps) chosen at
//! run time by `is_x86_feature_detected!`. The evaluations test `r^2 < r_c^2` in double precision, as
//! the scalar filter does, so both sum over the same pairs. They add the same
//! terms in a different order (16 partial sums instead of one) and with fused multiply-adds, so they agree
//! to rounding, about `1e-16` times the sum of the magnitudes of the terms, not bit for bit; the test
//! `simd_matches_scalar` holds them to `1e-14` of that sum.
//!
//! The AVX-512 evaluations take two blocks of 8 pairs per loop iteration into two sets of accumulators:
//! one block's chain of dependent steps (index load, gathers, square root and division, table lines,
//! transposes, Horner steps, contraction) is long against the CPU's window of instructions in flight,
//! and two independent chains side by side keep more of its units busy (measured at N = 1e6, tolerance
//! 1e-6, 1 thread, loaded machine, least of 3 runs: real space Stokeslet 0.975 -> 0.809 s, stresslet
//! 1.487 -> 1.429 s). The single-precision filter takes twice the lanes of the double-precision one it
//! replaced (same measurement: Stokeslet 0.719 -> 0.703 s, stresslet 1.182 -> 1.083 s, the stresslet's
//! larger cutoff giving it more candidates to sweep).

use crate::kernels::radial::RadialTable;
#[cfg(target_arch = "x86_64")]
use crate::kernels::radial::{CUBIC, DEGREE};

/// Padding of the staged arrays and of the pair buffers, one SIMD vector of `f64`.
pub(crate) const LANES: usize = 8;

/// Staged entries filtered and evaluated per block (bounds the pair buffers and the staged indices); a
/// multiple of [`LANES32`].
const BLOCK: usize = 4096;

/// Lanes of the single-precision prefilter of the AVX-512 code.
const LANES32: usize = 16;

/// Relative margin of the single-precision prefilter on `r_c^2`: its squared distances, from positions
/// within a few `r_c` of the staging origin rounded to `f32` (relative error `6e-8` each), are within
/// `1e-6` of `r_c^2` near the cutoff, so every pair within `r_c` passes, and the double-precision test
/// of the evaluation drops the few beyond it.
const PREFILTER_MARGIN: f32 = 1e-4;

/// A staged source far from every target (its squared distance is about `1e60`, beyond any cutoff).
const FAR: f64 = 1e30;

/// The strengths of one staged stresslet source as a record of 8 doubles `[f1, f2, f3, n1, n2, n3, 0,
/// 0]`, aligned to a cache line, so that the AVX-512 code loads those of 8 pairs as 8 rows and
/// transposes them in registers instead of gathering six arrays (measured at N = 1e6, tolerance 1e-6,
/// 1 thread, loaded machine: real space 2.25 -> 2.14 s of CPU).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[repr(C, align(64))]
pub(crate) struct Record(pub(crate) [f64; 8]);

/// The strengths of all sources in the sorted order of the cell list, as they are staged.
#[derive(Clone, Copy)]
pub(crate) enum SortedStrengths<'a> {
    /// `f1, f2, f3`.
    Stokeslet(&'a [Vec<f64>; 3]),
    /// One [`Record`] per source.
    Stresslet(&'a [Record]),
}

/// Staged sources (positions moved by their image shift, strengths) and the pair buffers of one target.
#[derive(Clone, Debug, Default)]
pub(crate) struct Stage {
    /// Staged positions `x_s - shift`, padded with [`FAR`] to a multiple of [`LANES`].
    pub(crate) pos: [Vec<f64>; 3],
    /// The staged positions relative to [`Self::origin`] in single precision, for the prefilter of
    /// the AVX-512 code, padded with [`FAR`] to a multiple of [`LANES32`].
    pos32: [Vec<f32>; 3],
    /// Origin of [`Self::pos32`] (the centre of the staged block's targets).
    origin: [f64; 3],
    /// Staged strengths of the Stokeslet, `f1, f2, f3` in `q[0..3]`, padded with 0 (the stresslet's
    /// are in [`Self::rec`]).
    pub(crate) q: [Vec<f64>; 3],
    /// The stresslet's staged strengths as records (empty for the Stokeslet), padded with zeros.
    pub(crate) rec: Vec<Record>,
    /// Separations `r = x_t - x_s` of the pairs within the cutoff in one block (length
    /// `BLOCK + LANES`).
    r: [Vec<f64>; 3],
    /// `|r|^2` of the pairs.
    r2: Vec<f64>,
    /// Staged index of each pair's source, relative to the block's start.
    idx: Vec<i32>,
}

impl Stage {
    /// Empties the staged sources; `origin` is a point near the targets that will sweep them.
    pub(crate) fn clear(&mut self, origin: [f64; 3]) {
        self.origin = origin;
        self.pos.iter_mut().for_each(Vec::clear);
        self.pos32.iter_mut().for_each(Vec::clear);
        self.q.iter_mut().for_each(Vec::clear);
        self.rec.clear();
    }

    /// Stages the sources `k0..k1` of the sorted positions `soa`, moved by `-shift`, and strengths.
    #[inline]
    pub(crate) fn push_row(
        &mut self,
        soa: &[Vec<f64>; 3],
        strengths: SortedStrengths<'_>,
        k0: usize,
        k1: usize,
        shift: [f64; 3],
    ) {
        for d in 0..3 {
            let s = shift[d];
            let o = s + self.origin[d];
            self.pos[d].extend(soa[d][k0..k1].iter().map(|&x| x - s));
            self.pos32[d].extend(soa[d][k0..k1].iter().map(|&x| (x - o) as f32));
        }
        match strengths {
            SortedStrengths::Stokeslet(f) => {
                for c in 0..3 {
                    self.q[c].extend_from_slice(&f[c][k0..k1]);
                }
            }
            SortedStrengths::Stresslet(rec) => self.rec.extend_from_slice(&rec[k0..k1]),
        }
    }

    /// Pads the staged arrays to a multiple of [`LANES`] and sizes the pair buffers.
    pub(crate) fn finish(&mut self) {
        let n = self.pos[0].len();
        let np = n.div_ceil(LANES) * LANES;
        for d in 0..3 {
            self.pos[d].resize(np, FAR);
            self.pos32[d].resize(n.div_ceil(LANES32) * LANES32, FAR as f32);
        }
        if self.rec.is_empty() {
            for c in 0..3 {
                self.q[c].resize(np, 0.0);
            }
        } else {
            self.rec.resize(np, Record::default());
        }
        if self.r2.len() < BLOCK + LANES32 {
            for d in 0..3 {
                self.r[d].resize(BLOCK + LANES32, 0.0);
            }
            self.r2.resize(BLOCK + LANES32, 0.0);
            self.idx.resize(BLOCK + LANES32, 0);
        }
    }

    /// Number of staged entries, padding included.
    #[inline]
    fn len(&self) -> usize {
        self.pos[0].len()
    }
}

/// What the evaluation of one target needs besides the staged sources.
#[derive(Clone, Copy)]
pub(crate) struct PairKernel<'a> {
    /// Radial factors of the kernel.
    pub(crate) table: &'a RadialTable,
    /// Squared cutoff.
    pub(crate) rc2: f64,
    /// Squared distance at or below which a pair is coincident.
    pub(crate) thr2: f64,
    /// The Stokeslet's self coefficient, added times `f` at coincident pairs.
    pub(crate) selfc: f64,
    /// Whether the kernel is the stresslet (else the Stokeslet).
    pub(crate) stresslet: bool,
    /// Whether to use the AVX-512 code (checked by [`avx512_available`]).
    pub(crate) simd: bool,
}

/// Whether the running CPU has the AVX-512F and FMA instructions that [`PairKernel::simd`] needs.
pub(crate) fn avx512_available() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx512f") && std::arch::is_x86_feature_detected!("fma")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

impl PairKernel<'_> {
    /// The real-space sum at target `t` over the staged sources (module docs).
    #[inline]
    pub(crate) fn target(&self, st: &mut Stage, t: [f64; 3]) -> [f64; 3] {
        let mut u = [0.0; 3];
        let len = st.len();
        let mut k0 = 0;
        while k0 < len {
            let k1 = (k0 + BLOCK).min(len);
            let v = self.block(st, t, k0, k1);
            for d in 0..3 {
                u[d] += v[d];
            }
            k0 = k1;
        }
        u
    }

    /// The sum at `t` over the staged block `k0..k1` (`k0` and `k1` multiples of [`LANES`]).
    #[inline]
    fn block(&self, st: &mut Stage, t: [f64; 3], k0: usize, k1: usize) -> [f64; 3] {
        #[cfg(target_arch = "x86_64")]
        if self.simd {
            // SAFETY: `simd` is only set when `avx512_available()` returned true on this CPU, so the
            // target features of the called functions are present; their memory accesses are proved
            // in bounds at each access inside (from `Stage::finish`'s padding and lengths, and the
            // degree `D` passed being the table's).
            unsafe {
                let n = avx512::filter32(st, t, self.rc2, k0, k1);
                return match (self.stresslet, self.table.degree() == CUBIC) {
                    (true, true) => avx512::stresslet::<CUBIC>(st, t, n, k0, self),
                    (true, false) => avx512::stresslet::<DEGREE>(st, t, n, k0, self),
                    (false, true) => avx512::stokeslet::<CUBIC>(st, t, n, k0, self),
                    (false, false) => avx512::stokeslet::<DEGREE>(st, t, n, k0, self),
                };
            }
        }
        let n = filter_scalar(st, t, self.rc2, k0, k1);
        if self.stresslet {
            stresslet_scalar(st, n, k0, self)
        } else {
            stokeslet_scalar(st, n, k0, self)
        }
    }
}

/// Collects the staged sources `k0..k1` within `rc2` of `t` into the pair buffers (no branch per
/// entry, indices relative to `k0`); returns their count.
fn filter_scalar(st: &mut Stage, t: [f64; 3], rc2: f64, k0: usize, k1: usize) -> usize {
    let n = k1 - k0;
    let (xs, ys, zs) = (&st.pos[0][k0..k1], &st.pos[1][k0..k1], &st.pos[2][k0..k1]);
    let [bx, by, bz] = &mut st.r;
    let (bx, by, bz) = (&mut bx[..n + 1], &mut by[..n + 1], &mut bz[..n + 1]);
    let (b2, bi) = (&mut st.r2[..n + 1], &mut st.idx[..n + 1]);
    let mut m = 0;
    for k in 0..n {
        let rx = t[0] - xs[k];
        let ry = t[1] - ys[k];
        let rz = t[2] - zs[k];
        let r2 = rx * rx + ry * ry + rz * rz;
        bx[m] = rx;
        by[m] = ry;
        bz[m] = rz;
        b2[m] = r2;
        bi[m] = k as i32;
        m += (r2 < rc2) as usize;
    }
    m
}

/// The Stokeslet `S^R f` summed over the first `n` pairs of the block at `k0` (scalar).
fn stokeslet_scalar(st: &Stage, n: usize, k0: usize, k: &PairKernel<'_>) -> [f64; 3] {
    let mut u = [0.0; 3];
    for p in 0..n {
        let j = k0 + st.idx[p] as usize;
        let r = [st.r[0][p], st.r[1][p], st.r[2][p]];
        let r2 = st.r2[p];
        let f = [st.q[0][j], st.q[1][j], st.q[2][j]];
        if r2 <= k.thr2 {
            for d in 0..3 {
                u[d] += k.selfc * f[d];
            }
            continue;
        }
        let rn = r2.sqrt();
        let ir = 1.0 / rn;
        let (a, b) = k.table.eval(rn);
        let al = a * ir;
        let rf = b * ir * ir * ir * (r[0] * f[0] + r[1] * f[1] + r[2] * f[2]);
        for d in 0..3 {
            u[d] += al * f[d] + rf * r[d];
        }
    }
    u
}

/// The stresslet `T^R : f n` summed over the first `n` pairs of the block at `k0` (scalar);
/// coincident pairs add nothing.
fn stresslet_scalar(st: &Stage, n: usize, k0: usize, k: &PairKernel<'_>) -> [f64; 3] {
    let mut u = [0.0; 3];
    for p in 0..n {
        let r2 = st.r2[p];
        if r2 <= k.thr2 {
            continue;
        }
        let j = k0 + st.idx[p] as usize;
        let r = [st.r[0][p], st.r[1][p], st.r[2][p]];
        let q = &st.rec[j].0;
        let f = [q[0], q[1], q[2]];
        let nv = [q[3], q[4], q[5]];
        let rn = r2.sqrt();
        let ir = 1.0 / rn;
        let (ct, d) = k.table.eval(rn);
        let ir2 = ir * ir;
        let c = ct * ir2 * ir2 * ir;
        let rf = r[0] * f[0] + r[1] * f[1] + r[2] * f[2];
        let rnn = r[0] * nv[0] + r[1] * nv[1] + r[2] * nv[2];
        let fnn = f[0] * nv[0] + f[1] * nv[1] + f[2] * nv[2];
        let a = c * rf * rnn + d * fnn;
        for e in 0..3 {
            u[e] += a * r[e] + d * (f[e] * rnn + nv[e] * rf);
        }
    }
    u
}

#[cfg(target_arch = "x86_64")]
mod avx512 {
    //! AVX-512F versions of the filter and the evaluations (module docs of the parent).

    use std::arch::x86_64::{
        __m256i, __m512d, __m512i, __mmask8, __mmask16, _CMP_GT_OQ, _CMP_LE_OQ, _CMP_LT_OQ,
        _mm256_max_epi32, _mm256_min_epi32, _mm256_set1_epi32, _mm256_setzero_si256,
        _mm256_storeu_si256, _mm512_add_epi32, _mm512_add_pd, _mm512_castsi512_si256,
        _mm512_cmp_ps_mask, _mm512_cvtepi32_pd, _mm512_cvttpd_epi32, _mm512_div_pd,
        _mm512_fmadd_pd, _mm512_fmadd_ps, _mm512_i32gather_pd, _mm512_loadu_pd, _mm512_loadu_ps,
        _mm512_mask_add_pd, _mm512_mask_cmp_pd_mask, _mm512_mask3_fmadd_pd,
        _mm512_maskz_compress_epi32, _mm512_maskz_loadu_epi32, _mm512_mul_pd, _mm512_mul_ps,
        _mm512_permutex2var_pd, _mm512_reduce_add_pd, _mm512_set1_epi32, _mm512_set1_pd,
        _mm512_set1_ps, _mm512_setr_epi32, _mm512_setr_epi64, _mm512_setzero_pd,
        _mm512_shuffle_f64x2, _mm512_sqrt_pd, _mm512_storeu_si512, _mm512_sub_pd, _mm512_sub_ps,
        _mm512_unpackhi_pd, _mm512_unpacklo_pd,
    };

    use super::{LANES, PairKernel, Stage};
    use crate::kernels::radial::{CUBIC, STRIDE};

    /// The single-precision prefilter: collects the staged indices `k0..k1` (relative to `k0`) whose
    /// `f32` squared distance from `t` is below `rc2 (1 + PREFILTER_MARGIN)`, 16 lanes at a time, and
    /// returns their count: every source within `r_c` of `t` and a few beyond it, which the evaluations
    /// drop by the double-precision test `r^2 < r_c^2` ([`super::filter_scalar`]'s test).
    ///
    /// # Safety
    /// The CPU must support AVX-512F. `st` must have been made by [`Stage::finish`]; `k0` a multiple
    /// of [`super::LANES32`], `k1 - k0 <= BLOCK`.
    #[target_feature(enable = "avx512f,avx2,fma")]
    pub(super) unsafe fn filter32(
        st: &mut Stage,
        t: [f64; 3],
        rc2: f64,
        k0: usize,
        k1: usize,
    ) -> usize {
        debug_assert!(k0.is_multiple_of(super::LANES32) && k1 - k0 <= super::BLOCK);
        debug_assert!(st.r2.len() >= super::BLOCK + super::LANES32);
        let o = st.origin;
        let (tx, ty, tz) = (
            _mm512_set1_ps((t[0] - o[0]) as f32),
            _mm512_set1_ps((t[1] - o[1]) as f32),
            _mm512_set1_ps((t[2] - o[2]) as f32),
        );
        let vrc2 = _mm512_set1_ps(rc2 as f32 * (1.0 + super::PREFILTER_MARGIN));
        let (xs, ys, zs) = (
            st.pos32[0].as_ptr(),
            st.pos32[1].as_ptr(),
            st.pos32[2].as_ptr(),
        );
        let bi = st.idx.as_mut_ptr();
        let mut ramp = _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
        let sixteen = _mm512_set1_epi32(super::LANES32 as i32);
        let mut m = 0usize;
        let mut k = k0;
        while k < k1 {
            // SAFETY: k + 16 <= the single-precision staged length (k0 a multiple of 16, k < k1 <= the
            // staged length, which `Stage::finish` pads to a multiple of 16 there), so the 16-lane
            // loads at k are in bounds; m <= k - k0 (at most 16 accepted per 16 entries), so the
            // 16-lane store at m ends at m + 16 <= BLOCK + 16 = the index buffer's length. Lanes at or
            // beyond the double-precision staged length hold FAR and are never accepted, so every
            // index stored is below it.
            unsafe {
                let rx = _mm512_sub_ps(tx, _mm512_loadu_ps(xs.add(k)));
                let ry = _mm512_sub_ps(ty, _mm512_loadu_ps(ys.add(k)));
                let rz = _mm512_sub_ps(tz, _mm512_loadu_ps(zs.add(k)));
                let r2 = _mm512_fmadd_ps(rz, rz, _mm512_fmadd_ps(ry, ry, _mm512_mul_ps(rx, rx)));
                let mask = _mm512_cmp_ps_mask::<_CMP_LT_OQ>(r2, vrc2);
                let ci = _mm512_maskz_compress_epi32(mask, ramp);
                _mm512_storeu_si512(bi.add(m) as *mut __m512i, ci);
                m += mask.count_ones() as usize;
            }
            ramp = _mm512_add_epi32(ramp, sixteen);
            k += super::LANES32;
        }
        m
    }

    /// The pair block at `p` (lanes `p..p + 8`, those at or beyond `n` masked out) of target `t`
    /// and the staged block at `k0`: `(valid lanes, r components, r^2, staged indices)`.
    ///
    /// # Safety
    /// AVX-512F; `p < n <=` the filled length of the index buffer (length `>= p + 8`), whose
    /// entries are below the staged length minus `k0`.
    #[target_feature(enable = "avx512f,avx2,fma")]
    #[inline]
    unsafe fn load_pairs(
        st: &Stage,
        t: [f64; 3],
        k0: usize,
        p: usize,
        n: usize,
    ) -> (__mmask8, [__m512d; 3], __m512d, __m256i) {
        let valid: __mmask8 = if n - p >= LANES {
            0xff
        } else {
            (1u8 << (n - p)) - 1
        };
        // SAFETY: the masked load touches only the lanes below n (filled by the filter); invalid
        // lanes read index 0, a staged entry (n > 0 here), so every gathered index is below the
        // staged length minus k0.
        unsafe {
            let idx = _mm512_castsi512_si256(_mm512_maskz_loadu_epi32(
                valid as __mmask16,
                st.idx.as_ptr().add(p),
            ));
            let g = |d: usize| {
                _mm512_sub_pd(
                    _mm512_set1_pd(t[d]),
                    _mm512_i32gather_pd::<8>(idx, st.pos[d].as_ptr().add(k0)),
                )
            };
            let r = [g(0), g(1), g(2)];
            let r2 = _mm512_fmadd_pd(
                r[2],
                r[2],
                _mm512_fmadd_pd(r[1], r[1], _mm512_mul_pd(r[0], r[0])),
            );
            (valid, r, r2, idx)
        }
    }

    /// `(1/|r|, f0(|r|), f1(|r|))` of the table of degree `D` at `r2 = |r|^2` (lanes with `r2 = 0`
    /// give `1/0` and are masked out by the caller).
    ///
    /// Each lane's interval coefficients are loaded as aligned 8-lane rows (two for degree 6, the
    /// table's [`STRIDE`] layout; one for a cubic table) and transposed in registers
    /// ([`transpose8`]), instead of one gather per coefficient: 16 loads and 48 shuffles against 14
    /// gathers of 8 lanes, which cost about one cycle per element on this machine's CPU (8 loads and
    /// 24 shuffles for a cubic table). The Horner steps are those of [`RadialTable::eval`].
    ///
    /// # Safety
    /// AVX-512F; `D` is the table's degree.
    #[target_feature(enable = "avx512f,avx2,fma")]
    #[inline]
    unsafe fn radial<const D: usize>(
        k: &PairKernel<'_>,
        r2: __m512d,
    ) -> (__m512d, __m512d, __m512d) {
        debug_assert_eq!(k.table.degree(), D);
        let stride = if D == CUBIC { LANES } else { STRIDE };
        let (coef, inv_h, last) = k.table.raw();
        let rn = _mm512_sqrt_pd(r2);
        let ir = _mm512_div_pd(_mm512_set1_pd(1.0), rn);
        let t = _mm512_mul_pd(rn, _mm512_set1_pd(inv_h));
        // interval index clamped to [0, last] (t >= 0; a conversion out of range gives i32::MIN)
        let i = _mm256_max_epi32(
            _mm256_min_epi32(_mm512_cvttpd_epi32(t), _mm256_set1_epi32(last as i32)),
            _mm256_setzero_si256(),
        );
        let fi = _mm512_cvtepi32_pd(i);
        let u = _mm512_sub_pd(
            _mm512_add_pd(t, t),
            _mm512_add_pd(_mm512_add_pd(fi, fi), _mm512_set1_pd(1.0)),
        );
        let mut iv = [0i32; LANES];
        // SAFETY: `iv` holds 8 i32 = 32 bytes, the width of the unaligned store.
        unsafe { _mm256_storeu_si256(iv.as_mut_ptr() as *mut __m256i, i) };
        // SAFETY: 0 <= iv[l] <= last, so the rows at iv[l] * stride (and iv[l] * stride + 8 for
        // degree 6) end at (last + 1) * stride = coef.len() (`RadialTable::raw`, `D` the table's
        // degree).
        let (a, b) = unsafe {
            let row = |l: usize, h: usize| {
                _mm512_loadu_pd(coef.as_ptr().add(iv[l] as usize * stride + 8 * h))
            };
            let a = transpose8(std::array::from_fn(|l| row(l, 0)));
            let b = if D == CUBIC {
                a
            } else {
                transpose8(std::array::from_fn(|l| row(l, 1)))
            };
            (a, b)
        };
        // coefficient j of factor f is column 2 j + f of the interval: of `a` for 2 j + f < 8
        let col = |c: usize| if c < LANES { a[c] } else { b[c - LANES] };
        let mut p0 = col(2 * D);
        let mut p1 = col(2 * D + 1);
        for c in (0..D).rev() {
            p0 = _mm512_fmadd_pd(p0, u, col(2 * c));
            p1 = _mm512_fmadd_pd(p1, u, col(2 * c + 1));
        }
        (ir, p0, p1)
    }

    /// The transpose of the 8 x 8 matrix whose rows are `r`: element `l` of the result's vector `c` is
    /// element `c` of `r[l]` (8 unpacks, 8 two-source permutes, 8 128-bit lane shuffles).
    ///
    /// # Safety
    /// AVX-512F.
    #[target_feature(enable = "avx512f,avx2,fma")]
    #[inline]
    unsafe fn transpose8(r: [__m512d; 8]) -> [__m512d; 8] {
        // t[2p] = (r[2p][0], r[2p+1][0], r[2p][2], r[2p+1][2], .. 4 .., .. 6 ..); t[2p+1] the odd columns
        let t: [__m512d; 8] = std::array::from_fn(|j| {
            let (x, y) = (r[j & !1], r[j | 1]);
            if j % 2 == 0 {
                _mm512_unpacklo_pd(x, y)
            } else {
                _mm512_unpackhi_pd(x, y)
            }
        });
        // v[4h + 2o + s]: rows 4h..4h+4 of columns (2s + o, 2s + o + 4)
        let lo = _mm512_setr_epi64(0, 1, 8, 9, 4, 5, 12, 13);
        let hi = _mm512_setr_epi64(2, 3, 10, 11, 6, 7, 14, 15);
        let v: [__m512d; 8] = std::array::from_fn(|j| {
            let (h, o, s) = (j / 4, (j / 2) % 2, j % 2);
            let (x, y) = (t[4 * h + o], t[4 * h + 2 + o]);
            _mm512_permutex2var_pd(x, if s == 0 { lo } else { hi }, y)
        });
        // column c = 2s + o + 4e: the lower (e = 0) or upper (e = 1) halves of v[2o + s] and v[4 + 2o + s]
        std::array::from_fn(|c| {
            let (e, s, o) = (c / 4, (c / 2) % 2, c % 2);
            let (x, y) = (v[2 * o + s], v[4 + 2 * o + s]);
            if e == 0 {
                _mm512_shuffle_f64x2::<0b01_00_01_00>(x, y)
            } else {
                _mm512_shuffle_f64x2::<0b11_10_11_10>(x, y)
            }
        })
    }

    /// Horizontal sums of three accumulators.
    #[target_feature(enable = "avx512f,avx2,fma")]
    #[inline]
    unsafe fn sums(acc: [__m512d; 3]) -> [f64; 3] {
        [
            _mm512_reduce_add_pd(acc[0]),
            _mm512_reduce_add_pd(acc[1]),
            _mm512_reduce_add_pd(acc[2]),
        ]
    }

    /// [`super::stokeslet_scalar`] with 8 lanes.
    ///
    /// # Safety
    /// AVX-512F and FMA; `n` pairs filled by [`filter`] on `st`; `D` the degree of `k.table`.
    #[target_feature(enable = "avx512f,avx2,fma")]
    pub(super) unsafe fn stokeslet<const D: usize>(
        st: &Stage,
        t: [f64; 3],
        n: usize,
        k0: usize,
        k: &PairKernel<'_>,
    ) -> [f64; 3] {
        let thr2 = _mm512_set1_pd(k.thr2);
        let rc2 = _mm512_set1_pd(k.rc2);
        let selfc = _mm512_set1_pd(k.selfc);
        // the sum over the pair block at `p` added to `acc`
        macro_rules! step {
            ($p:expr, $acc:expr) => {
                // SAFETY: p < n; each valid lane's index is below k1 - k0 (the filter's ramp) and the
                // invalid lanes' is 0, so the gathers at base k0 stay below k1 <= the staged length.
                unsafe {
                    let (valid, r, r2, idx) = load_pairs(st, t, k0, $p, n);
                    let f = [
                        _mm512_i32gather_pd::<8>(idx, st.q[0].as_ptr().add(k0)),
                        _mm512_i32gather_pd::<8>(idx, st.q[1].as_ptr().add(k0)),
                        _mm512_i32gather_pd::<8>(idx, st.q[2].as_ptr().add(k0)),
                    ];
                    let valid = _mm512_mask_cmp_pd_mask::<_CMP_LT_OQ>(valid, r2, rc2);
                    let coinc = _mm512_mask_cmp_pd_mask::<_CMP_LE_OQ>(valid, r2, thr2);
                    let pair = valid & !coinc;
                    let (ir, a, b) = radial::<D>(k, r2);
                    let al = _mm512_mul_pd(a, ir);
                    let rf = _mm512_fmadd_pd(
                        r[2],
                        f[2],
                        _mm512_fmadd_pd(r[1], f[1], _mm512_mul_pd(r[0], f[0])),
                    );
                    let rf = _mm512_mul_pd(
                        _mm512_mul_pd(b, _mm512_mul_pd(ir, _mm512_mul_pd(ir, ir))),
                        rf,
                    );
                    for d in 0..3 {
                        let v = _mm512_fmadd_pd(al, f[d], _mm512_mul_pd(rf, r[d]));
                        $acc[d] = _mm512_mask_add_pd($acc[d], pair, $acc[d], v);
                        $acc[d] = _mm512_mask3_fmadd_pd(f[d], selfc, $acc[d], coinc);
                    }
                }
            };
        }
        let mut acc = [_mm512_setzero_pd(); 3];
        let mut acc2 = [_mm512_setzero_pd(); 3];
        let mut p = 0;
        while p + LANES < n {
            step!(p, acc);
            step!(p + LANES, acc2);
            p += 2 * LANES;
        }
        if p < n {
            step!(p, acc);
        }
        for d in 0..3 {
            acc[d] = _mm512_add_pd(acc[d], acc2[d]);
        }
        // SAFETY: AVX-512F (this function's target features).
        unsafe { sums(acc) }
    }

    /// [`super::stresslet_scalar`] with 8 lanes.
    ///
    /// # Safety
    /// AVX-512F and FMA; `n` pairs filled by [`filter`] on `st`, the stresslet staged as records; `D`
    /// the degree of `k.table`.
    #[target_feature(enable = "avx512f,avx2,fma")]
    pub(super) unsafe fn stresslet<const D: usize>(
        st: &Stage,
        t: [f64; 3],
        n: usize,
        k0: usize,
        k: &PairKernel<'_>,
    ) -> [f64; 3] {
        let thr2 = _mm512_set1_pd(k.thr2);
        let rc2 = _mm512_set1_pd(k.rc2);
        // the sum over the pair block at `p` added to `acc`
        macro_rules! step {
            ($p:expr, $acc:expr) => {
                // SAFETY: p < n; each valid lane's index is below k1 - k0 (the filter's ramp) and the
                // invalid lanes' is 0 (a staged entry, n > 0), so the position gathers and the record
                // loads at base k0 stay below k1 <= the staged length of `pos` and `rec`
                // (`Stage::finish`); `iv` holds 8 i32, the width of the store.
                unsafe {
                    let (valid, r, r2, idx) = load_pairs(st, t, k0, $p, n);
                    let mut iv = [0i32; LANES];
                    _mm256_storeu_si256(iv.as_mut_ptr() as *mut __m256i, idx);
                    let rec = st.rec.as_ptr().add(k0) as *const f64;
                    let c = transpose8(std::array::from_fn(|l| {
                        _mm512_loadu_pd(rec.add(8 * iv[l] as usize))
                    }));
                    let f = [c[0], c[1], c[2]];
                    let nv = [c[3], c[4], c[5]];
                    let valid = _mm512_mask_cmp_pd_mask::<_CMP_LT_OQ>(valid, r2, rc2);
                    let pair = _mm512_mask_cmp_pd_mask::<_CMP_GT_OQ>(valid, r2, thr2);
                    let (ir, ct, d) = radial::<D>(k, r2);
                    let ir2 = _mm512_mul_pd(ir, ir);
                    let c = _mm512_mul_pd(ct, _mm512_mul_pd(_mm512_mul_pd(ir2, ir2), ir));
                    let dot = |a: &[__m512d; 3], b: &[__m512d; 3]| {
                        _mm512_fmadd_pd(
                            a[2],
                            b[2],
                            _mm512_fmadd_pd(a[1], b[1], _mm512_mul_pd(a[0], b[0])),
                        )
                    };
                    let rf = dot(&r, &f);
                    let rnn = dot(&r, &nv);
                    let fnn = dot(&f, &nv);
                    let a = _mm512_fmadd_pd(_mm512_mul_pd(c, rf), rnn, _mm512_mul_pd(d, fnn));
                    for e in 0..3 {
                        let s = _mm512_fmadd_pd(f[e], rnn, _mm512_mul_pd(nv[e], rf));
                        let v = _mm512_fmadd_pd(a, r[e], _mm512_mul_pd(d, s));
                        $acc[e] = _mm512_mask_add_pd($acc[e], pair, $acc[e], v);
                    }
                }
            };
        }
        let mut acc = [_mm512_setzero_pd(); 3];
        let mut acc2 = [_mm512_setzero_pd(); 3];
        let mut p = 0;
        while p + LANES < n {
            step!(p, acc);
            step!(p + LANES, acc2);
            p += 2 * LANES;
        }
        if p < n {
            step!(p, acc);
        }
        for e in 0..3 {
            acc[e] = _mm512_add_pd(acc[e], acc2[e]);
        }
        // SAFETY: AVX-512F (this function's target features).
        unsafe { sums(acc) }
    }
}
