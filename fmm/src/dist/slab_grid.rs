//! One rank's piece of the spreading grid: its x-slab of the FFT's real layout plus ghost planes, the
//! window weights of the points it owns, and the periodic fold and unfold in y and z.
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
//! `t = (x mod L)/h` and `i0 = ceil(t - P/2)`, with the plan's window [`crate::ewald::window::Window`].
//! Each component of the local grid is a single-node padded grid of `nl` x-planes
//! ([`SlabGeometry::local_grid`]), so spreading and gathering are the single-node functions
//! ([`crate::ewald::spread::spread`], [`crate::ewald::gather::gather`]: two phases of non-overlapping
//! slabs, AVX-512 builds by runtime dispatch), which do not depend on the number of threads.

use rayon::prelude::{IndexedParallelIterator, ParallelIterator, ParallelSliceMut};

use super::fft3d::RealLayout;
use crate::ewald::spread::{GridGeometry, PointWeights, sorted_weights};
use crate::ewald::window::Window;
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

impl SlabGeometry {
    /// The single-node geometry of one component of the local grid: `nl` padded x-planes with the
    /// slab's y-z padding, so that the single-node spreading and gathering
    /// ([`crate::ewald::spread::spread`], [`crate::ewald::gather::gather`], with their AVX-512 builds)
    /// run on it unchanged, with the point weights of [`slab_weights`] (local x indices).
    pub fn local_grid(&self) -> GridGeometry {
        GridGeometry {
            m: [self.nxl, self.m[1], self.m[2]],
            mp: [self.nl, self.mp[0], self.mp[1]],
            off: self.off,
            p: self.p,
            h: self.h,
            slab: (self.p - 1).max(1),
        }
    }
}

impl SlabGeometry {
    /// The layout of the owned planes of one component of the local grid for the FFT
    /// ([`super::fft3d::RealLayout`]): padded planes and rows, main region at `(off, off)`.
    pub fn fft_layout(&self) -> RealLayout {
        RealLayout {
            plane: self.plane(),
            row: self.mp[1],
            first: self.off * self.mp[1] + self.off,
        }
    }
}

/// Computes the window weights of `points` (every one owned by the slab of `g`: its `t_x` in
/// `[x0, x0 + nxl)`) into `pw` in the layout of the single-node [`PointWeights`] for the local grid
/// [`SlabGeometry::local_grid`]: first support index per dimension (x local to the slab's grid),
/// `3 P` weights, sorted by (spreading slab of `P - 1` local planes, y, z) of the first support point.
/// `keys` is scratch. The weights are those of the single-node code (module docs).
pub(crate) fn slab_weights(
    g: &SlabGeometry,
    win: &Window,
    points: &[[f64; 3]],
    keys: &mut Vec<(u64, u32)>,
    pw: &mut PointWeights,
) {
    let n = points.len();
    let p = g.p;
    let lg = g.local_grid();
    let half = 0.5 * p as f64;
    let x0 = g.x0 as i64;
    let off = g.off as i64;
    // (first support index i0 in local padded coordinates, i0, t) per dimension
    let lo = |x: [f64; 3], d: usize| -> (i64, i64, f64) {
        let t = grid_coordinate(x[d], g.lengths[d], g.h[d], g.m[d]);
        let i0 = (t - half).ceil() as i64;
        let local = if d == 0 { i0 + off - x0 } else { i0 + off };
        (local, i0, t)
    };
    keys.resize(n, (0, 0));
    keys.par_chunks_mut(4096).enumerate().for_each(|(c, ch)| {
        for (k, key) in ch.iter_mut().enumerate() {
            let i = c * 4096 + k;
            let x = points[i];
            let slab = lo(x, 0).0 as u64 / lg.slab as u64;
            let by = lo(x, 1).0 as u64;
            let bz = lo(x, 2).0 as u64;
            *key = ((slab << 42) | (by << 21) | bz, i as u32);
        }
    });
    keys.par_sort_unstable();
    let ns = if g.nl > 0 { lg.slabs() } else { 0 };
    pw.slab_start.clear();
    pw.slab_start.resize(ns + 1, 0);
    for &(key, _) in keys.iter() {
        pw.slab_start[(key >> 42) as usize + 1] += 1;
    }
    for s in 0..ns {
        pw.slab_start[s + 1] += pw.slab_start[s];
    }
    pw.order.resize(n, 0);
    for (o, &(_, i)) in pw.order.iter_mut().zip(keys.iter()) {
        *o = i;
    }
    pw.base.resize(n, [0; 3]);
    pw.w.resize(n * 3 * p, 0.0);
    let first = |x: [f64; 3], d: usize| {
        let (local, i0, t) = lo(x, d);
        (local as u32, i0 as f64, t)
    };
    sorted_weights(p, win, points, &pw.order, &first, &mut pw.base, &mut pw.w);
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

/// Adds `M2 x M3` values to the main region of a padded plane.
#[inline]
pub(crate) fn add_main_in(g: &SlabGeometry, src: &[f64], pl: &mut [f64]) {
    let (m2, m3, m3p, off) = (g.m[1], g.m[2], g.mp[1], g.off);
    for y in 0..m2 {
        let s = (y + off) * m3p + off;
        for (d, v) in pl[s..s + m3].iter_mut().zip(&src[y * m3..(y + 1) * m3]) {
            *d += *v;
        }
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
