//! Spreading point strengths onto the padded grid with the ES window, and the per-point window weights.
//!
//! The grid is padded by `P + 2` planes per dimension so that every window fits without wrapping; the
//! padding is folded back periodically afterwards ([`fold`]). Spreading runs in parallel without races:
//! points are sorted into slabs of `w >= P - 1` x-planes, and the slabs are spread in two phases (even,
//! then odd), each slab owning the `2w` planes from its start, which do not overlap within a phase.

use rayon::prelude::{IndexedParallelIterator, ParallelIterator, ParallelSliceMut};

use super::window::Window;
use crate::periodic_box::PeriodicBox;

/// The grid and its padding.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GridGeometry {
    /// Grid points per dimension.
    pub m: [usize; 3],
    /// Padded points per dimension, `m + P + 2` in x and y; in z rounded up to a multiple of 8, so
    /// that every row and plane starts at the same offset within a 64-byte line and spreading can
    /// update whole aligned lines ([`spread`]).
    pub mp: [usize; 3],
    /// Offset of periodic index 0 in the padded grid, `ceil(P/2)`.
    pub off: usize,
    /// Window support.
    pub p: usize,
    /// Grid spacing per dimension.
    pub h: [f64; 3],
    /// Slab width in x-planes.
    pub slab: usize,
}

impl GridGeometry {
    /// The geometry of an `m` grid in `bx` with window support `p`.
    pub fn new(bx: &PeriodicBox, m: [usize; 3], p: usize) -> Self {
        let mut mp = m.map(|v| v + p + 2);
        mp[2] = mp[2].next_multiple_of(ALIGN);
        GridGeometry {
            m,
            mp,
            off: p.div_ceil(2),
            p,
            h: std::array::from_fn(|d| bx.lengths[d] / m[d] as f64),
            slab: (p - 1).max(1),
        }
    }

    /// Points of one padded x-plane.
    #[inline]
    pub fn plane(&self) -> usize {
        self.mp[1] * self.mp[2]
    }

    /// Length of the padded grid.
    #[inline]
    pub fn len(&self) -> usize {
        self.mp[0] * self.plane()
    }

    /// Whether the grid is empty (never, for a valid geometry).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Number of slabs.
    #[inline]
    pub fn slabs(&self) -> usize {
        self.mp[0].div_ceil(self.slab)
    }
}

/// Doubles per 64-byte cache line: the alignment of the rows that [`spread`] updates.
const ALIGN: usize = 8;

/// Window weights of a point set, sorted by slab.
#[derive(Clone, Debug, Default)]
pub struct PointWeights {
    /// Padded grid index of each point's first support point, in sorted order.
    pub(crate) base: Vec<[u32; 3]>,
    /// `3 P` weights per point (x, y, z), in sorted order.
    pub(crate) w: Vec<f64>,
    /// Original index of each sorted point.
    pub(crate) order: Vec<u32>,
    /// `slab_start[s]..slab_start[s + 1]` are the sorted points of slab `s`.
    pub(crate) slab_start: Vec<usize>,
    keys: Vec<(u64, u32)>,
}

impl PointWeights {
    /// Computes the weights of `points` (wrapped into the box), reusing the buffers.
    pub fn compute(
        &mut self,
        bx: &PeriodicBox,
        g: &GridGeometry,
        win: &Window,
        points: &[[f64; 3]],
    ) {
        let n = points.len();
        let p = g.p;
        let ns = g.slabs();
        let lo = |x: f64, d: usize| -> (i64, f64) {
            let mut t = x.rem_euclid(bx.lengths[d]) / g.h[d];
            if t >= g.m[d] as f64 {
                t -= g.m[d] as f64;
            }
            ((t - 0.5 * p as f64).ceil() as i64, t)
        };
        // sort by (slab, y, z) of the first support point: consecutive points then share grid rows
        self.keys.resize(n, (0, 0));
        self.keys
            .par_chunks_mut(4096)
            .enumerate()
            .for_each(|(c, ch)| {
                for (k, key) in ch.iter_mut().enumerate() {
                    let i = c * 4096 + k;
                    let x = points[i];
                    let ix = (lo(x[0], 0).0 + g.off as i64) as u64;
                    let iy = (lo(x[1], 1).0 + g.off as i64) as u64;
                    let iz = (lo(x[2], 2).0 + g.off as i64) as u64;
                    let slab = ix / g.slab as u64;
                    *key = ((slab << 42) | (iy << 21) | iz, i as u32);
                }
            });
        self.keys.par_sort_unstable();
        self.slab_start.clear();
        self.slab_start.resize(ns + 1, 0);
        for &(key, _) in &self.keys {
            self.slab_start[(key >> 42) as usize + 1] += 1;
        }
        for s in 0..ns {
            self.slab_start[s + 1] += self.slab_start[s];
        }
        self.order.resize(n, 0);
        for (o, &(_, i)) in self.order.iter_mut().zip(&self.keys) {
            *o = i;
        }
        self.base.resize(n, [0; 3]);
        self.w.resize(n * 3 * p, 0.0);
        let half = 0.5 * p as f64;
        let first = |x: [f64; 3], d: usize| {
            let mut t = x[d].rem_euclid(bx.lengths[d]) / g.h[d];
            if t >= g.m[d] as f64 {
                t -= g.m[d] as f64;
            }
            let i0 = (t - half).ceil();
            ((i0 as i64 + g.off as i64) as u32, i0, t)
        };
        sorted_weights(
            p,
            win,
            points,
            &self.order,
            &first,
            &mut self.base,
            &mut self.w,
        );
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.order.len()
    }

    /// Whether there are no points.
    pub fn is_empty(&self) -> bool {
        self.order.is_empty()
    }

    /// Bytes held.
    pub fn bytes(&self) -> usize {
        self.base.capacity() * 12
            + self.w.capacity() * 8
            + self.order.capacity() * 4
            + self.slab_start.capacity() * 8
            + self.keys.capacity() * 16
    }
}

/// The first support points `base` and the `3 P` weights `w` (x, y, z) of the sorted points `order`
/// (original indices into `points`), in parallel over chunks of 1024 points, for support `p`:
/// `first(x, d)` gives a point's stored first support index in dimension `d` (in the padded grid's
/// coordinates of the caller), its first support index `i0` and its position `t` in grid spacings, and
/// the weights are `psi((i0 + j - t)/(P/2))`, `j < P` ([`Window::weights_row`], vectorised over `j`,
/// in an AVX-512 build where the CPU has it). Shared by [`PointWeights::compute`] and the slab
/// decomposition's weights (`crate::dist::slab_grid`).
pub(crate) fn sorted_weights<L>(
    p: usize,
    win: &Window,
    points: &[[f64; 3]],
    order: &[u32],
    first: &L,
    base: &mut [[u32; 3]],
    w: &mut [f64],
) where
    L: Fn([f64; 3], usize) -> (u32, f64, f64) + Sync,
{
    let wide = wide_available();
    base.par_chunks_mut(1024)
        .zip(w.par_chunks_mut(1024 * 3 * p))
        .enumerate()
        .for_each(|(c, (bch, wch))| {
            let ch = WeightChunk {
                first,
                win,
                points,
                order: &order[c * 1024..c * 1024 + bch.len()],
            };
            macro_rules! dispatch {
                ($($p:literal),*) => {
                    match p {
                        $($p => {
                            #[cfg(target_arch = "x86_64")]
                            if wide {
                                // SAFETY: `wide` is true only when the CPU has AVX-512F, AVX2 and
                                // FMA (`wide_available`), the target features of
                                // `weights_chunk_wide`, whose body is safe code.
                                unsafe { weights_chunk_wide::<$p, L>(&ch, bch, wch) };
                                return;
                            }
                            let _ = wide;
                            weights_chunk::<$p, L>(&ch, bch, wch);
                        })*
                        _ => unreachable!("support checked at plan time"),
                    }
                };
            }
            dispatch!(3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16);
        });
}

/// What the weights of one chunk of sorted points read ([`sorted_weights`]).
struct WeightChunk<'a, L> {
    /// `(stored first support index, first support index i0, t)` of a point per dimension.
    first: &'a L,
    win: &'a Window,
    points: &'a [[f64; 3]],
    /// Original indices of the chunk's sorted points.
    order: &'a [u32],
}

/// [`weights_chunk`] compiled for AVX-512.
///
/// # Safety
/// The CPU must support AVX-512F, AVX2 and FMA.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx2,fma")]
unsafe fn weights_chunk_wide<const P: usize, L>(
    ch: &WeightChunk<'_, L>,
    base: &mut [[u32; 3]],
    w: &mut [f64],
) where
    L: Fn([f64; 3], usize) -> (u32, f64, f64),
{
    weights_chunk::<P, L>(ch, base, w)
}

/// The first support points `base` and the `3 P` weights `w` of the chunk's points
/// ([`sorted_weights`]).
#[inline(always)]
fn weights_chunk<const P: usize, L>(ch: &WeightChunk<'_, L>, base: &mut [[u32; 3]], w: &mut [f64])
where
    L: Fn([f64; 3], usize) -> (u32, f64, f64),
{
    for ((b, &o), ws) in base.iter_mut().zip(ch.order).zip(w.chunks_exact_mut(3 * P)) {
        let x = ch.points[o as usize];
        for d in 0..3 {
            let (bd, i0, t) = (ch.first)(x, d);
            b[d] = bd;
            let row: &mut [f64; P] = (&mut ws[d * P..(d + 1) * P]).try_into().unwrap();
            ch.win.weights_row::<P>(i0, t, row);
        }
    }
}

/// Spreads the sorted strengths `q` (one component) onto the padded grid `grid`, which is zeroed first.
///
/// Where the padded rows and planes are multiples of 8 doubles long (the single-node geometry of
/// [`GridGeometry::new`]) and `P <= 17`, each window row is updated as whole aligned 64-byte lines (16 or
/// 24 doubles, the weights placed at the row's offset within its first line and zeros around them), so
/// that the overlapping rows of consecutive points are read back from the store buffer at the address
/// and width they were stored with instead of stalling on partly overlapping unaligned stores. The lanes
/// outside the window add `c * 0 = +-0`, which leaves every value unchanged, so the result is the same
/// bit for bit as the row-of-`P` update (the fallback for other geometries).
pub fn spread(g: &GridGeometry, pw: &PointWeights, q: &[f64], grid: &mut [f64]) {
    grid.par_chunks_mut(1 << 16).for_each(|c| c.fill(0.0));
    macro_rules! dispatch {
        ($($p:literal),*) => {
            match g.p {
                $($p => spread_p::<$p>(g, pw, q, grid),)*
                _ => unreachable!("support checked at plan time"),
            }
        };
    }
    dispatch!(3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16);
}

fn spread_p<const P: usize>(g: &GridGeometry, pw: &PointWeights, q: &[f64], grid: &mut [f64]) {
    let plane = g.plane();
    let m3p = g.mp[2];
    let w = g.slab;
    let ns = g.slabs();
    let wide = wide_available();
    for phase in 0..2 {
        let region = &mut grid[phase * w * plane..];
        region
            .par_chunks_mut(2 * w * plane)
            .enumerate()
            .for_each(|(c, chunk)| {
                let s = 2 * c + phase;
                if s >= ns {
                    return;
                }
                let range = pw.slab_start[s]..pw.slab_start[s + 1];
                let x0 = s * w;
                #[cfg(target_arch = "x86_64")]
                if wide {
                    // SAFETY: `wide` is true only when the CPU has AVX-512F, AVX2 and FMA
                    // (`wide_available`), the target features of `spread_slab_wide`, whose body is safe
                    // code.
                    unsafe { spread_slab_wide::<P>(pw, q, chunk, range, x0, plane, m3p) };
                    return;
                }
                let _ = wide;
                spread_slab::<P>(pw, q, chunk, range, x0, plane, m3p);
            });
    }
}

/// Whether the CPU has AVX-512F, AVX2 and FMA: the spreading and gathering loops are then compiled for
/// 512-bit vectors (the same arithmetic, element by element, as the portable build).
pub(crate) fn wide_available() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx512f")
            && std::arch::is_x86_feature_detected!("avx2")
            && std::arch::is_x86_feature_detected!("fma")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// [`spread_slab`] compiled for AVX-512.
///
/// # Safety
/// The CPU must support AVX-512F, AVX2 and FMA.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx2,fma")]
unsafe fn spread_slab_wide<const P: usize>(
    pw: &PointWeights,
    q: &[f64],
    chunk: &mut [f64],
    range: std::ops::Range<usize>,
    x0: usize,
    plane: usize,
    m3p: usize,
) {
    spread_slab::<P>(pw, q, chunk, range, x0, plane, m3p)
}

/// Spreads the sorted points `range` of one slab starting at padded x-plane `x0` into `chunk` (the
/// slab's planes).
#[inline(always)]
fn spread_slab<const P: usize>(
    pw: &PointWeights,
    q: &[f64],
    chunk: &mut [f64],
    range: std::ops::Range<usize>,
    x0: usize,
    plane: usize,
    m3p: usize,
) {
    // offset of the chunk's first double within its cache line (f64 is 8-byte aligned)
    let lead = (chunk.as_ptr() as usize / 8) % ALIGN;
    let aligned = plane.is_multiple_of(ALIGN) && m3p.is_multiple_of(ALIGN);
    for i in range {
        let b = pw.base[i];
        let ws = &pw.w[i * 3 * P..(i + 1) * 3 * P];
        let wx: &[f64; P] = ws[..P].try_into().unwrap();
        let wy: &[f64; P] = ws[P..2 * P].try_into().unwrap();
        let wz: &[f64; P] = ws[2 * P..].try_into().unwrap();
        let qi = q[i];
        let start = (b[0] as usize - x0) * plane + b[1] as usize * m3p + b[2] as usize;
        if aligned {
            // the fewest whole lines that hold the row
            let s = (lead + start) % ALIGN;
            let done = match s + P {
                ..=8 => spread_point_lines::<P, 8>(chunk, start, s, qi, wx, wy, wz, plane, m3p),
                9..=16 => spread_point_lines::<P, 16>(chunk, start, s, qi, wx, wy, wz, plane, m3p),
                17..=24 => spread_point_lines::<P, 24>(chunk, start, s, qi, wx, wy, wz, plane, m3p),
                _ => false,
            };
            if done {
                continue;
            }
        }
        for a in 0..P {
            let ca = qi * wx[a];
            let pa = start + a * plane;
            for bb in 0..P {
                let c = ca * wy[bb];
                let o = pa + bb * m3p;
                let row: &mut [f64; P] = (&mut chunk[o..o + P]).try_into().unwrap();
                for k in 0..P {
                    row[k] += c * wz[k];
                }
            }
        }
    }
}

/// Spreads one point's window at `start` of `chunk` as aligned lines of `L` doubles per row ([`spread`]):
/// every row of the window starts `s` doubles into its first line (the same for all rows, the rows and
/// planes being multiples of 8 long), and `s + P <= L`. Returns `false`, having written nothing, when
/// the lines of the first or the last row would leave `chunk` (the caller then updates rows of `P`).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn spread_point_lines<const P: usize, const L: usize>(
    chunk: &mut [f64],
    start: usize,
    s: usize,
    qi: f64,
    wx: &[f64; P],
    wy: &[f64; P],
    wz: &[f64; P],
    plane: usize,
    m3p: usize,
) -> bool {
    if s + P > L || start < s || start - s + (P - 1) * (plane + m3p) + L > chunk.len() {
        return false;
    }
    let first = start - s;
    let mut wl = [0.0; L];
    wl[s..s + P].copy_from_slice(wz);
    for a in 0..P {
        let ca = qi * wx[a];
        let pa = first + a * plane;
        // the row after the window in y is the next y-row's leading edge (the points are sorted by
        // y, then z, within a slab): fetch its lines ahead, out of memory that nothing else brings in
        prefetch_lines::<L>(chunk, pa + P * m3p);
        for bb in 0..P {
            let c = ca * wy[bb];
            let o = pa + bb * m3p;
            let row: &mut [f64; L] = (&mut chunk[o..o + L]).try_into().unwrap();
            for k in 0..L {
                row[k] += c * wl[k];
            }
        }
    }
    true
}

/// Asks the CPU to bring the `L / 8` cache lines of `grid[o..o + L]` into its caches (a hint without
/// effect on the results; nothing when the lines are not in `grid`).
#[inline(always)]
pub(crate) fn prefetch_lines<const L: usize>(grid: &[f64], o: usize) {
    #[cfg(target_arch = "x86_64")]
    if o + L <= grid.len() {
        for l in (0..L).step_by(ALIGN) {
            // SAFETY: `o + l < grid.len()`, so the pointer is inside `grid`; a prefetch reads nothing
            // into the program and cannot fault.
            unsafe {
                std::arch::x86_64::_mm_prefetch::<{ std::arch::x86_64::_MM_HINT_T0 }>(
                    grid.as_ptr().add(o + l) as *const i8,
                );
            }
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = (grid, o);
}

/// [`prefetch_lines`] of the lines that hold `grid[o..o + len]` (`len <= 24`), wherever they start.
#[inline(always)]
pub(crate) fn prefetch_row(grid: &[f64], o: usize, len: usize) {
    let lead = (grid.as_ptr() as usize / 8 + o) % ALIGN;
    if o >= lead {
        match lead + len {
            ..=8 => prefetch_lines::<8>(grid, o - lead),
            9..=16 => prefetch_lines::<16>(grid, o - lead),
            _ => prefetch_lines::<24>(grid, o - lead),
        }
    }
}

/// Folds the padding of the grid back onto the periodic main region `[off, off + m)^3`.
pub fn fold(g: &GridGeometry, grid: &mut [f64]) {
    let plane = g.plane();
    let (m, mp, off) = (g.m, g.mp, g.off);
    // x: planes below off map to +m, planes at or above off + m map to -m
    for ip in (0..mp[0]).filter(|&ip| ip < off || ip >= off + m[0]) {
        let dst = if ip < off { ip + m[0] } else { ip - m[0] };
        let (a, b) = if dst < ip {
            let (lo, hi) = grid.split_at_mut(ip * plane);
            (&mut lo[dst * plane..(dst + 1) * plane], &hi[..plane])
        } else {
            let (lo, hi) = grid.split_at_mut(dst * plane);
            (&mut hi[..plane], &lo[ip * plane..(ip + 1) * plane])
        };
        for (x, y) in a.iter_mut().zip(b.iter()) {
            *x += *y;
        }
    }
    let m3p = mp[2];
    let main = &mut grid[off * plane..(off + m[0]) * plane];
    main.par_chunks_mut(plane).for_each(|pl| {
        // y rows
        for jp in (0..mp[1]).filter(|&jp| jp < off || jp >= off + m[1]) {
            let dst = if jp < off { jp + m[1] } else { jp - m[1] };
            for k in 0..m3p {
                let v = pl[jp * m3p + k];
                pl[dst * m3p + k] += v;
            }
        }
        // z within main rows
        for j in off..off + m[1] {
            let row = &mut pl[j * m3p..(j + 1) * m3p];
            for kp in (0..m3p).filter(|&kp| kp < off || kp >= off + m[2]) {
                let dst = if kp < off { kp + m[2] } else { kp - m[2] };
                row[dst] += row[kp];
            }
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// The whole-line updates of [`spread`] against the row-of-`P` updates, which the same spreading
    /// takes on a geometry whose padded rows are not a multiple of 8 long: after folding, the main
    /// regions must agree bit for bit (every grid value receives the same products in the same order;
    /// the extra lanes add `+-0`, which changes no value). Covers the 8-, 16- and 24-double lines
    /// (`P` from 3 to 16) and the points whose lines would leave the slab (the fallback).
    #[test]
    fn line_updates_match_row_updates() {
        let bx = PeriodicBox::new([1.0, 1.3, 0.8]).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let pts: Vec<[f64; 3]> = (0..3000)
            .map(|_| std::array::from_fn(|d| rng.r#gen::<f64>() * bx.lengths[d]))
            .collect();
        let q: Vec<f64> = (0..pts.len()).map(|_| rng.r#gen::<f64>() - 0.5).collect();
        for p in [3, 5, 8, 9, 12, 16] {
            let m = [24, 30, 20];
            let win = Window::new(p, 2.3 * p as f64);
            let a = GridGeometry::new(&bx, m, p);
            assert!(a.mp[2].is_multiple_of(ALIGN));
            // the same grid with rows of m + p + 2 (+1 when that is a multiple of 8): no line updates
            let mut b = a;
            b.mp[2] = m[2] + p + 2;
            if b.mp[2].is_multiple_of(ALIGN) {
                b.mp[2] += 1;
            }
            let run = |g: &GridGeometry| {
                let mut pw = PointWeights::default();
                pw.compute(&bx, g, &win, &pts);
                let qs: Vec<f64> = pw.order.iter().map(|&o| q[o as usize]).collect();
                let mut grid = vec![0.0; g.len()];
                spread(g, &pw, &qs, &mut grid);
                fold(g, &mut grid);
                let mut main = Vec::new();
                for i in 0..m[0] {
                    for j in 0..m[1] {
                        let o = (i + g.off) * g.plane() + (j + g.off) * g.mp[2] + g.off;
                        main.extend_from_slice(&grid[o..o + m[2]]);
                    }
                }
                main
            };
            let (ua, ub) = (run(&a), run(&b));
            assert!(ua.iter().any(|&v| v != 0.0));
            for (k, (x, y)) in ua.iter().zip(&ub).enumerate() {
                assert!(x.to_bits() == y.to_bits(), "P {p}, grid value {k}: {x} {y}");
            }
        }
    }
}
