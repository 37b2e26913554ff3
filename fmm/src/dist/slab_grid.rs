//! One rank's piece of the spreading grid: its x-slab of the FFT's real layout plus ghost planes, the
//! window weights of the points it owns, spreading, the periodic fold and unfold in y and z, and gathering.
//!
//! The local grid holds the global x-planes `x0 - off .. x0 + nxl + P + 2 - off` (local plane index
//! `l = x - x0 + off`), padded in y and z exactly as the single-node grid
//! ([`crate::ewald::spread::GridGeometry`]: `M + P + 2` points, periodic index 0 at `off = ceil(P/2)`).
//! A point with grid coordinate `t_x in [x0, x0 + nxl)` has its window support within these planes
//! (`ceil(t - P/2) >= x0 - off` and `ceil(t - P/2) + P - 1 <= x0 + nxl + P/2`). The planes outside
//! `[off, off + nxl)` are ghost planes: they belong to other slabs (or, periodically, to this one) and are
//! exchanged by [`super::halo::PlaneHalo`].
//!
//! The window weights are those of the single-node code: `psi((i0 + j - t)/(P/2))` with
//! `t = (x mod L)/h` and `i0 = ceil(t - P/2)`, with the exponential-of-semicircle window
//! [`crate::ewald::window::EsWindow`]. Spreading is parallel over output planes: each plane sums, in the
//! sorted point order, the points whose support covers it, so the result does not depend on the number of
//! threads (no atomic adds, no per-thread partial grids).

use rayon::prelude::{IndexedParallelIterator, ParallelIterator, ParallelSliceMut};

use crate::ewald::window::EsWindow;
use crate::periodic_box::PeriodicBox;

/// The grid coordinate `t in [0, M)` of a position component `x` in a dimension of length `l` with `m`
/// points of spacing `h` (the single-node convention of [`crate::ewald::spread::PointWeights`]).
#[inline]
pub(crate) fn grid_coordinate(x: f64, l: f64, h: f64, m: usize) -> f64 {
    let mut t = x.rem_euclid(l) / h;
    if t >= m as f64 {
        t -= m as f64;
    }
    t
}

/// The geometry of one rank's local grid (module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct SlabGeometry {
    /// The global grid `[M1, M2, M3]`.
    pub m: [usize; 3],
    /// Window support `P`.
    pub p: usize,
    /// Offset of periodic index 0 in the padding, `ceil(P/2)`.
    pub off: usize,
    /// Padded points in y and z, `M + P + 2`.
    pub mp: [usize; 2],
    /// First global x-plane owned.
    pub x0: usize,
    /// Number of owned x-planes.
    pub nxl: usize,
    /// Local planes, `nxl + P + 2` (0 on a rank that owns no plane).
    pub nl: usize,
    /// Grid spacing per dimension.
    pub h: [f64; 3],
    /// Box lengths.
    pub lengths: [f64; 3],
}

impl SlabGeometry {
    /// The local grid of the x-planes `x0..x0 + nxl` of an `m` grid in `bx` with support `p`.
    pub fn new(bx: &PeriodicBox, m: [usize; 3], p: usize, x0: usize, nxl: usize) -> Self {
        SlabGeometry {
            m,
            p,
            off: p.div_ceil(2),
            mp: [m[1] + p + 2, m[2] + p + 2],
            x0,
            nxl,
            nl: if nxl > 0 { nxl + p + 2 } else { 0 },
            h: std::array::from_fn(|d| bx.lengths[d] / m[d] as f64),
            lengths: bx.lengths,
        }
    }

    /// Points of one padded y-z plane.
    #[inline]
    pub fn plane(&self) -> usize {
        self.mp[0] * self.mp[1]
    }

    /// The global x-plane of local plane `l`, `(x0 - off + l) mod M1`.
    #[inline]
    pub fn global_plane(&self, l: usize) -> usize {
        let m1 = self.m[0] as i64;
        (self.x0 as i64 - self.off as i64 + l as i64).rem_euclid(m1) as usize
    }

    /// Whether local plane `l` is one of the owned planes.
    #[inline]
    pub fn is_main(&self, l: usize) -> bool {
        l >= self.off && l < self.off + self.nxl
    }
}

/// Window weights of the points a rank owns, sorted by their first support point.
#[derive(Clone, Debug, Default)]
pub(crate) struct SlabWeights {
    /// Local padded index of each point's first support point, in sorted order.
    pub base: Vec<[u32; 3]>,
    /// `3 P` weights per point (x, y, z), in sorted order.
    pub w: Vec<f64>,
    /// Index (in the owned list) of each sorted point.
    pub order: Vec<u32>,
    /// `plane_start[b]..plane_start[b + 1]` are the sorted points with first x support plane `b`.
    pub plane_start: Vec<usize>,
    keys: Vec<(u64, u32)>,
}

impl SlabWeights {
    /// Computes the weights of `points`, every one owned by the slab of `g` (its `t_x` in
    /// `[x0, x0 + nxl)`), reusing the buffers.
    pub fn compute(&mut self, g: &SlabGeometry, win: &EsWindow, points: &[[f64; 3]]) {
        let n = points.len();
        let p = g.p;
        let half = 0.5 * p as f64;
        let x0 = g.x0 as i64;
        let off = g.off as i64;
        // (first support index i0 in local padded coordinates, t) per dimension
        let lo = |x: [f64; 3], d: usize| -> (i64, i64, f64) {
            let t = grid_coordinate(x[d], g.lengths[d], g.h[d], g.m[d]);
            let i0 = (t - half).ceil() as i64;
            let local = if d == 0 { i0 + off - x0 } else { i0 + off };
            (local, i0, t)
        };
        self.keys.resize(n, (0, 0));
        self.keys
            .par_chunks_mut(4096)
            .enumerate()
            .for_each(|(c, ch)| {
                for (k, key) in ch.iter_mut().enumerate() {
                    let i = c * 4096 + k;
                    let x = points[i];
                    let (bx, _, _) = lo(x, 0);
                    let (by, _, _) = lo(x, 1);
                    let (bz, _, _) = lo(x, 2);
                    *key = (
                        ((bx as u64) << 42) | ((by as u64) << 21) | bz as u64,
                        i as u32,
                    );
                }
            });
        self.keys.par_sort_unstable();
        self.plane_start.clear();
        self.plane_start.resize(g.nl + 1, 0);
        for &(key, _) in &self.keys {
            self.plane_start[(key >> 42) as usize + 1] += 1;
        }
        for b in 0..g.nl {
            self.plane_start[b + 1] += self.plane_start[b];
        }
        self.order.resize(n, 0);
        for (o, &(_, i)) in self.order.iter_mut().zip(&self.keys) {
            *o = i;
        }
        self.base.resize(n, [0; 3]);
        self.w.resize(n * 3 * p, 0.0);
        let order = &self.order;
        self.base
            .par_chunks_mut(1024)
            .zip(self.w.par_chunks_mut(1024 * 3 * p))
            .enumerate()
            .for_each(|(c, (bch, wch))| {
                for (k, b) in bch.iter_mut().enumerate() {
                    let x = points[order[c * 1024 + k] as usize];
                    let ws = &mut wch[k * 3 * p..(k + 1) * 3 * p];
                    for d in 0..3 {
                        let (local, i0, t) = lo(x, d);
                        b[d] = local as u32;
                        for j in 0..p {
                            ws[d * p + j] = win.psi(((i0 + j as i64) as f64 - t) / half);
                        }
                    }
                }
            });
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.order.len()
    }
}

macro_rules! dispatch_p {
    ($p:expr, $f:ident, $($args:expr),*) => {
        match $p {
            3 => $f::<3>($($args),*),
            4 => $f::<4>($($args),*),
            5 => $f::<5>($($args),*),
            6 => $f::<6>($($args),*),
            7 => $f::<7>($($args),*),
            8 => $f::<8>($($args),*),
            9 => $f::<9>($($args),*),
            10 => $f::<10>($($args),*),
            11 => $f::<11>($($args),*),
            12 => $f::<12>($($args),*),
            13 => $f::<13>($($args),*),
            14 => $f::<14>($($args),*),
            15 => $f::<15>($($args),*),
            16 => $f::<16>($($args),*),
            _ => unreachable!("support 3..=16 is checked by the parameter selection"),
        }
    };
}

/// Spreads the sorted strengths `q` (`ncomp` per point, point after point) onto the local grid `grid`
/// (layout `[l][c][y][z]`, every entry overwritten).
pub(crate) fn spread(
    g: &SlabGeometry,
    pw: &SlabWeights,
    ncomp: usize,
    q: &[f64],
    grid: &mut [f64],
) {
    dispatch_p!(g.p, spread_p, g, pw, ncomp, q, grid)
}

fn spread_p<const P: usize>(
    g: &SlabGeometry,
    pw: &SlabWeights,
    ncomp: usize,
    q: &[f64],
    grid: &mut [f64],
) {
    let plane = g.plane();
    let m3p = g.mp[1];
    grid.par_chunks_mut(ncomp * plane)
        .enumerate()
        .for_each(|(l, chunk)| {
            chunk.fill(0.0);
            for b in l.saturating_sub(P - 1)..=l {
                let a = l - b;
                for i in pw.plane_start[b]..pw.plane_start[b + 1] {
                    let base = pw.base[i];
                    let ws = &pw.w[i * 3 * P..(i + 1) * 3 * P];
                    let wx = ws[a];
                    let wy: &[f64; P] = ws[P..2 * P].try_into().unwrap();
                    let wz: &[f64; P] = ws[2 * P..].try_into().unwrap();
                    let start = base[1] as usize * m3p + base[2] as usize;
                    for c in 0..ncomp {
                        let ca = q[i * ncomp + c] * wx;
                        let sub = &mut chunk[c * plane..(c + 1) * plane];
                        for bb in 0..P {
                            let cb = ca * wy[bb];
                            let o = start + bb * m3p;
                            let row: &mut [f64; P] = (&mut sub[o..o + P]).try_into().unwrap();
                            for k in 0..P {
                                row[k] += cb * wz[k];
                            }
                        }
                    }
                }
            }
        });
}

/// Folds the y and z padding of every padded plane of `grid` (planes of `g.plane()` values) back onto the
/// periodic main rows, as the single-node fold does in y and z.
pub(crate) fn fold_yz(g: &SlabGeometry, grid: &mut [f64]) {
    let (m, mp, off) = ([g.m[1], g.m[2]], g.mp, g.off);
    let m3p = mp[1];
    grid.par_chunks_mut(g.plane()).for_each(|pl| {
        for jp in (0..mp[0]).filter(|&jp| jp < off || jp >= off + m[0]) {
            let dst = if jp < off { jp + m[0] } else { jp - m[0] };
            for k in 0..m3p {
                let v = pl[jp * m3p + k];
                pl[dst * m3p + k] += v;
            }
        }
        for j in off..off + m[0] {
            let row = &mut pl[j * m3p..(j + 1) * m3p];
            for kp in (0..m3p).filter(|&kp| kp < off || kp >= off + m[1]) {
                let dst = if kp < off { kp + m[1] } else { kp - m[1] };
                row[dst] += row[kp];
            }
        }
    });
}

/// Copies the periodic main rows of every padded plane of `grid` into its y and z padding (the inverse
/// of [`fold_yz`]'s layout, as the single-node unfold does in y and z).
pub(crate) fn unfold_yz(g: &SlabGeometry, grid: &mut [f64]) {
    let (m, mp, off) = ([g.m[1], g.m[2]], g.mp, g.off);
    let m3p = mp[1];
    grid.par_chunks_mut(g.plane()).for_each(|pl| {
        for j in off..off + m[0] {
            let row = &mut pl[j * m3p..(j + 1) * m3p];
            for kp in (0..m3p).filter(|&kp| kp < off || kp >= off + m[1]) {
                let src = if kp < off { kp + m[1] } else { kp - m[1] };
                row[kp] = row[src];
            }
        }
        for jp in (0..mp[0]).filter(|&jp| jp < off || jp >= off + m[0]) {
            let src = if jp < off { jp + m[0] } else { jp - m[0] };
            pl.copy_within(src * m3p..(src + 1) * m3p, jp * m3p);
        }
    });
}

/// Copies the main `M2 x M3` region of a padded plane into `out` (row after row).
#[inline]
pub(crate) fn copy_main_out(g: &SlabGeometry, pl: &[f64], out: &mut [f64]) {
    let (m2, m3, m3p, off) = (g.m[1], g.m[2], g.mp[1], g.off);
    for y in 0..m2 {
        let s = (y + off) * m3p + off;
        out[y * m3..(y + 1) * m3].copy_from_slice(&pl[s..s + m3]);
    }
}

/// Copies `M2 x M3` values into the main region of a padded plane.
#[inline]
pub(crate) fn copy_main_in(g: &SlabGeometry, src: &[f64], pl: &mut [f64]) {
    let (m2, m3, m3p, off) = (g.m[1], g.m[2], g.mp[1], g.off);
    for y in 0..m2 {
        let s = (y + off) * m3p + off;
        pl[s..s + m3].copy_from_slice(&src[y * m3..(y + 1) * m3]);
    }
}

/// Interpolates the three components of the (unfolded) local grid `grid` (layout `[l][c][y][z]`,
/// `c < 3`) at the sorted points: `out[3 i + c]`, in the sorted order of `pw`.
pub(crate) fn gather3(g: &SlabGeometry, pw: &SlabWeights, grid: &[f64], out: &mut [f64]) {
    dispatch_p!(g.p, gather3_p, g, pw, grid, out)
}

fn gather3_p<const P: usize>(g: &SlabGeometry, pw: &SlabWeights, grid: &[f64], out: &mut [f64]) {
    let plane = g.plane();
    let m3p = g.mp[1];
    out.par_chunks_mut(3 * 256)
        .enumerate()
        .for_each(|(ch, oc)| {
            for (k, o) in oc.chunks_exact_mut(3).enumerate() {
                let i = ch * 256 + k;
                let b = pw.base[i];
                let ws = &pw.w[i * 3 * P..(i + 1) * 3 * P];
                let wx: &[f64; P] = ws[..P].try_into().unwrap();
                let wy: &[f64; P] = ws[P..2 * P].try_into().unwrap();
                let wz: &[f64; P] = ws[2 * P..].try_into().unwrap();
                let start = b[1] as usize * m3p + b[2] as usize;
                for c in 0..3 {
                    let mut acc = 0.0;
                    for a in 0..P {
                        let pa = ((b[0] as usize + a) * 3 + c) * plane + start;
                        let mut sa = 0.0;
                        for bb in 0..P {
                            let r = pa + bb * m3p;
                            let row: &[f64; P] = grid[r..r + P].try_into().unwrap();
                            let mut s = 0.0;
                            for kk in 0..P {
                                s += row[kk] * wz[kk];
                            }
                            sa += s * wy[bb];
                        }
                        acc += sa * wx[a];
                    }
                    o[c] = acc;
                }
            }
        });
}
