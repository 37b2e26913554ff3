//! The real-space part of the Ewald sum: a cell list over the sources (cells of about `r_c/2`), and the
//! sum of the real-space kernel over all source images within `r_c` of each target, parallel over
//! blocks of target cells.
//!
//! The sources are sorted by cell once per apply (z fastest), with positions and strengths copied into
//! contiguous arrays (structure of arrays). For a target, the cells within reach form rows along z whose
//! sources are contiguous; each row is clipped to the part that can hold points within `r_c` of the
//! target (rows whose nearest point in the (x, y) plane is beyond `r_c` are skipped). Each row is swept in
//! two passes: the first collects, without branches, the sources within `r_c`; the second evaluates the
//! kernel at them with the tabulated radial factors of [`crate::kernels::radial::RadialTable`] (no `erfc`
//! or `exp` per pair).

use rayon::prelude::{IndexedParallelIterator, ParallelIterator, ParallelSliceMut};

use crate::direct::COINCIDENT_FRACTION;
use crate::kernels::radial::RadialTable;
use crate::kernels::stokeslet;
use crate::periodic_box::PeriodicBox;

/// How the box is cut into cells for a cutoff.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CellLayout {
    /// Cells per dimension.
    pub cells: [usize; 3],
    /// Neighbour cells visited on each side per dimension: `ceil(r_c/cell side)`.
    pub reach: [usize; 3],
}

impl CellLayout {
    /// Cells of side at least `r_c/2` (reach 2), coarsened to reach 1 when that would give more than
    /// `max_cells` cells.
    pub fn new(bx: &PeriodicBox, rc: f64, max_cells: usize) -> Self {
        let mut div = 2.0;
        loop {
            let cells: [usize; 3] = std::array::from_fn(|d| {
                ((bx.lengths[d] * div / rc).floor() as usize).clamp(1, 1 << 20)
            });
            let total = cells.iter().map(|&c| c as f64).product::<f64>();
            if total <= max_cells as f64 || div <= 1.0 {
                let reach = std::array::from_fn(|d| {
                    let side = bx.lengths[d] / cells[d] as f64;
                    (rc / side).ceil() as usize
                });
                return CellLayout { cells, reach };
            }
            div = 1.0;
        }
    }

    /// Number of cells.
    pub fn len(&self) -> usize {
        self.cells[0] * self.cells[1] * self.cells[2]
    }

    /// Whether there are no cells (never, for a built layout).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The cell of a wrapped position `w` in `bx`, as `[i, j, k]` indices.
    #[inline]
    fn cell3(&self, bx: &PeriodicBox, w: &[f64; 3]) -> [usize; 3] {
        std::array::from_fn(|d| {
            ((w[d] / bx.lengths[d] * self.cells[d] as f64) as usize).min(self.cells[d] - 1)
        })
    }

    /// The linear index (z fastest) of cell `c`.
    #[inline]
    fn linear(&self, c: [usize; 3]) -> usize {
        (c[0] * self.cells[1] + c[1]) * self.cells[2] + c[2]
    }
}

/// A cell list of points (the sources of a sum) with their positions wrapped into the box.
#[derive(Clone, Debug, Default)]
pub struct CellList {
    bx: Option<PeriodicBox>,
    layout: Option<CellLayout>,
    rc: f64,
    /// `start[c]..start[c + 1]` are the sorted entries of cell `c`.
    start: Vec<usize>,
    /// Original index of each sorted entry.
    index: Vec<usize>,
    /// Wrapped position of each sorted entry.
    pos: Vec<[f64; 3]>,
    /// Sorted positions, one array per component: `x, y, z`.
    soa: [Vec<f64>; 3],
    /// `(cell, index)` sort keys (scratch).
    keys: Vec<(u32, u32)>,
}

/// Fills `start` (length `nc + 1`) from keys sorted by cell.
fn cell_starts(keys: &[(u32, u32)], nc: usize, start: &mut Vec<usize>) {
    start.clear();
    start.resize(nc + 1, 0);
    for &(c, _) in keys {
        start[c as usize + 1] += 1;
    }
    for c in 0..nc {
        start[c + 1] += start[c];
    }
}

/// Sorts `(cell, index)` keys of `points` in `layout` (wrapped into `bx`).
fn sort_keys(
    bx: &PeriodicBox,
    layout: &CellLayout,
    points: &[[f64; 3]],
    keys: &mut Vec<(u32, u32)>,
) {
    keys.resize(points.len(), (0, 0));
    keys.par_chunks_mut(4096).enumerate().for_each(|(c, ch)| {
        for (k, key) in ch.iter_mut().enumerate() {
            let i = c * 4096 + k;
            let cell = layout.linear(layout.cell3(bx, &bx.wrap(points[i])));
            *key = (cell as u32, i as u32);
        }
    });
    keys.par_sort_unstable();
}

impl CellList {
    /// Rebuilds the list for `points` with cutoff `rc`, reusing the buffers.
    pub fn build(&mut self, bx: &PeriodicBox, rc: f64, points: &[[f64; 3]]) {
        let layout = CellLayout::new(bx, rc, 2 * points.len().max(64));
        self.bx = Some(*bx);
        self.layout = Some(layout);
        self.rc = rc;
        let mut keys = std::mem::take(&mut self.keys);
        sort_keys(bx, &layout, points, &mut keys);
        cell_starts(&keys, layout.len(), &mut self.start);
        let n = points.len();
        self.index.resize(n, 0);
        self.pos.resize(n, [0.0; 3]);
        self.index
            .par_chunks_mut(4096)
            .zip(self.pos.par_chunks_mut(4096))
            .enumerate()
            .for_each(|(c, (ic, pc))| {
                for k in 0..ic.len() {
                    let i = keys[c * 4096 + k].1 as usize;
                    ic[k] = i;
                    pc[k] = bx.wrap(points[i]);
                }
            });
        let pos = &self.pos;
        for (d, v) in self.soa.iter_mut().enumerate() {
            v.resize(n, 0.0);
            v.par_chunks_mut(4096).enumerate().for_each(|(c, ch)| {
                for (k, x) in ch.iter_mut().enumerate() {
                    *x = pos[c * 4096 + k][d];
                }
            });
        }
        self.keys = keys;
    }

    /// The layout of the cells.
    pub fn layout(&self) -> Option<CellLayout> {
        self.layout
    }

    /// The cutoff the list was built for.
    pub fn cutoff(&self) -> f64 {
        self.rc
    }

    /// Calls `f(j, r, r2)` for every source image within the cutoff of the target `x`, with `j` the
    /// source's original index, `r = x - (x_j + p)` the separation from the image and `r2 = |r|^2`.
    /// Coincident pairs (`|r|` below `1e-12` of the shortest box side) are included with `r2` about 0.
    #[inline]
    pub fn for_each_neighbour(&self, x: [f64; 3], mut f: impl FnMut(usize, [f64; 3], f64)) {
        let (Some(l), Some(bx)) = (self.layout, self.bx) else {
            return;
        };
        let w = bx.wrap(x);
        let cc = l.cell3(&bx, &w);
        let rc2 = self.rc * self.rc;
        for_each_row(&bx, &l, self.rc, w, cc, |s0, s1, o| {
            for (k, p) in self.pos[self.start[s0]..self.start[s1]].iter().enumerate() {
                let r = [o[0] - p[0], o[1] - p[1], o[2] - p[2]];
                let r2 = r[0] * r[0] + r[1] * r[1] + r[2] * r[2];
                if r2 < rc2 {
                    f(self.index[self.start[s0] + k], r, r2);
                }
            }
        });
    }

    /// Number of points in the list.
    pub fn len(&self) -> usize {
        self.index.len()
    }

    /// Whether the list holds no points.
    pub fn is_empty(&self) -> bool {
        self.index.is_empty()
    }

    /// Bytes held by the list's buffers.
    pub fn bytes(&self) -> usize {
        self.start.capacity() * 8
            + self.index.capacity() * 8
            + self.pos.capacity() * 24
            + self.soa.iter().map(|v| v.capacity() * 8).sum::<usize>()
            + self.keys.capacity() * 8
    }

    /// Copies the strengths into cell order, into `soa` (`f1, f2, f3, n1, n2, n3`).
    fn load_strengths(&self, st: Strengths<'_>, soa: &mut [Vec<f64>; 6]) {
        let n = self.index.len();
        let idx = &self.index;
        let ncomp = match st {
            Strengths::Stokeslet(_) => 3,
            Strengths::Stresslet(..) => 6,
        };
        for (c, v) in soa[..ncomp].iter_mut().enumerate() {
            v.resize(n, 0.0);
            let src = match (st, c) {
                (Strengths::Stokeslet(f), _) | (Strengths::Stresslet(f, _), 0..=2) => f,
                (Strengths::Stresslet(_, nr), _) => nr,
            };
            let d = c % 3;
            v.par_chunks_mut(4096).enumerate().for_each(|(b, ch)| {
                for (k, x) in ch.iter_mut().enumerate() {
                    *x = src[idx[b * 4096 + k]][d];
                }
            });
        }
    }
}

/// Calls `f(c0, c1, o)` for every row of cells within reach of a target at wrapped position `w` in
/// cell `cc` that can hold points within `rc`: the sorted entries `start[c0]..start[c1]` (consecutive
/// cells along z), to be read with the target moved to `o` (the wrapped target plus the image shift).
#[inline]
fn for_each_row(
    bx: &PeriodicBox,
    l: &CellLayout,
    rc: f64,
    w: [f64; 3],
    cc: [usize; 3],
    mut f: impl FnMut(usize, usize, [f64; 3]),
) {
    let rc2 = rc * rc;
    let side: [f64; 3] = std::array::from_fn(|d| bx.lengths[d] / l.cells[d] as f64);
    let inv_side2 = 1.0 / side[2];
    let reach = l.reach.map(|r| r as i64);
    let ncell = l.cells.map(|c| c as i64);
    let cci = cc.map(|c| c as i64);
    // distance from the target to the slab of unwrapped cell index i along dimension d
    let gap = |d: usize, i: i64| -> f64 {
        let lo = i as f64 * side[d];
        (lo - w[d]).max(w[d] - (lo + side[d])).max(0.0)
    };
    for ix in cci[0] - reach[0]..=cci[0] + reach[0] {
        let gx = gap(0, ix);
        let gx2 = gx * gx;
        if gx2 >= rc2 {
            continue;
        }
        let (cx, sx) = wrap_cell(ix, ncell[0]);
        let ox = w[0] + sx * bx.lengths[0];
        for iy in cci[1] - reach[1]..=cci[1] + reach[1] {
            let gy = gap(1, iy);
            let g2 = gx2 + gy * gy;
            if g2 >= rc2 {
                continue;
            }
            let (cy, sy) = wrap_cell(iy, ncell[1]);
            let oy = w[1] + sy * bx.lengths[1];
            let ext = (rc2 - g2).sqrt();
            let z0 = floor_i64((w[2] - ext) * inv_side2).max(cci[2] - reach[2]);
            let z1 = floor_i64((w[2] + ext) * inv_side2).min(cci[2] + reach[2]);
            let row = (cx as usize * l.cells[1] + cy as usize) * l.cells[2];
            // split [z0, z1] into pieces of one image shift each
            let mut a = z0;
            while a <= z1 {
                let (wa, sz) = wrap_cell(a, ncell[2]);
                let b = z1.min(a + (ncell[2] - 1 - wa));
                let wb = wa + (b - a);
                let oz = w[2] + sz * bx.lengths[2];
                f(row + wa as usize, row + wb as usize + 1, [ox, oy, oz]);
                a = b + 1;
            }
        }
    }
}

/// `floor(x)` as an integer, for `|x|` well inside the `i64` range (without the libm call that
/// `f64::floor` is on baseline x86-64).
#[inline(always)]
fn floor_i64(x: f64) -> i64 {
    let t = x as i64;
    t - ((t as f64) > x) as i64
}

/// Wraps a cell index; returns it and the image shift (in box lengths) to add to the target.
#[inline]
fn wrap_cell(c: i64, n: i64) -> (i64, f64) {
    let w = c.rem_euclid(n);
    // target + shift*L - source_image: source image = source + (c - w)/n * L
    (w, -((c - w) / n) as f64)
}

/// The strengths of a real-space sum.
#[derive(Clone, Copy)]
pub(crate) enum Strengths<'a> {
    Stokeslet(&'a [[f64; 3]]),
    Stresslet(&'a [[f64; 3]], &'a [[f64; 3]]),
}

/// Targets that are not the sources, sorted into the cells of a source [`CellList`].
#[derive(Clone, Debug, Default)]
pub(crate) struct TargetCells {
    keys: Vec<(u32, u32)>,
    start: Vec<usize>,
    pos: Vec<[f64; 3]>,
}

impl TargetCells {
    /// Sorts `tg` into the cells of `list` (built before), reusing the buffers.
    pub(crate) fn build(&mut self, list: &CellList, tg: &[[f64; 3]]) {
        let (Some(bx), Some(layout)) = (list.bx, list.layout) else {
            return;
        };
        sort_keys(&bx, &layout, tg, &mut self.keys);
        cell_starts(&self.keys, layout.len(), &mut self.start);
        self.pos.resize(tg.len(), [0.0; 3]);
        let keys = &self.keys;
        self.pos
            .par_chunks_mut(4096)
            .enumerate()
            .for_each(|(c, ch)| {
                for (k, p) in ch.iter_mut().enumerate() {
                    *p = bx.wrap(tg[keys[c * 4096 + k].1 as usize]);
                }
            });
    }

    /// Bytes held.
    pub(crate) fn bytes(&self) -> usize {
        self.keys.capacity() * 8 + self.start.capacity() * 8 + self.pos.capacity() * 24
    }
}

/// Scratch of the real-space sum: the strengths in cell order and the results in sorted order.
#[derive(Clone, Debug, Default)]
pub(crate) struct RealScratch {
    strengths: [Vec<f64>; 6],
    res: Vec<[f64; 3]>,
}

impl RealScratch {
    /// Bytes held.
    pub(crate) fn bytes(&self) -> usize {
        self.strengths
            .iter()
            .map(|v| v.capacity() * 8)
            .sum::<usize>()
            + self.res.capacity() * 24
    }
}

/// Targets sorted by cell: positions, cell starts, and the `(cell, original index)` keys (`None`: the
/// sources' own order).
type SortedTargets<'a> = (&'a [[f64; 3]], &'a [usize], Option<&'a [(u32, u32)]>);

/// Target cells per parallel task are grouped to about this many targets.
const TARGETS_PER_TASK: usize = 1024;

/// Adds the real-space part at every target to `out` (same order as the targets; `None`: the
/// sources), with the self term of the Stokeslet at coincident pairs. `targets` were sorted into the
/// cells of `list` by [`TargetCells::build`]. `table` holds the radial factors of the kernel at `xi` up
/// to the list's cutoff.
#[allow(clippy::too_many_arguments)]
pub(crate) fn real_space_sum(
    list: &CellList,
    targets: Option<&TargetCells>,
    table: &RadialTable,
    xi: f64,
    strengths: Strengths<'_>,
    scratch: &mut RealScratch,
    out: &mut [[f64; 3]],
) {
    let (Some(bx), Some(layout)) = (list.bx, list.layout) else {
        return;
    };
    list.load_strengths(strengths, &mut scratch.strengths);
    let nc = layout.len();
    // targets sorted by cell: the sources' own order, or sorted before
    let (tpos, tstart, tindex): SortedTargets<'_> = match targets {
        None => (&list.pos, &list.start, None),
        Some(t) => (&t.pos, &t.start, Some(&t.keys)),
    };
    let nt = tpos.len();
    scratch.res.resize(nt, [0.0; 3]);
    let ctx = RowContext {
        bx,
        layout,
        rc: list.rc,
        thr2: (COINCIDENT_FRACTION * bx.min_length()).powi(2),
        selfc: stokeslet::self_coefficient(xi),
        table,
        soa: &list.soa,
        str: &scratch.strengths,
        start: &list.start,
        tpos,
        tstart,
        stresslet: matches!(strengths, Strengths::Stresslet(..)),
    };
    ctx.cells(0, nc, &mut scratch.res);
    // back to the targets' order (a scatter: a few ms at N = 1e6)
    let res = &scratch.res;
    match tindex {
        None => {
            for (v, &i) in res.iter().zip(&list.index) {
                let o = &mut out[i];
                o[0] += v[0];
                o[1] += v[1];
                o[2] += v[2];
            }
        }
        Some(keys) => {
            for (v, &(_, i)) in res.iter().zip(keys) {
                let o = &mut out[i as usize];
                o[0] += v[0];
                o[1] += v[1];
                o[2] += v[2];
            }
        }
    }
}

thread_local! {
    static ROW_BUF: std::cell::RefCell<Vec<u32>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// What the sum over target cells reads.
struct RowContext<'a> {
    bx: PeriodicBox,
    layout: CellLayout,
    rc: f64,
    thr2: f64,
    selfc: f64,
    table: &'a RadialTable,
    soa: &'a [Vec<f64>; 3],
    str: &'a [Vec<f64>; 6],
    start: &'a [usize],
    tpos: &'a [[f64; 3]],
    tstart: &'a [usize],
    stresslet: bool,
}

impl RowContext<'_> {
    /// The sums at the targets of cells `c0..c1` into `res` (their sorted results), split in halves
    /// in parallel down to about [`TARGETS_PER_TASK`] targets.
    fn cells(&self, c0: usize, c1: usize, res: &mut [[f64; 3]]) {
        if c1 - c0 > 1 && res.len() > TARGETS_PER_TASK {
            let cm = (c0 + c1) / 2;
            let (lo, hi) = res.split_at_mut(self.tstart[cm] - self.tstart[c0]);
            rayon::join(|| self.cells(c0, cm, lo), || self.cells(cm, c1, hi));
            return;
        }
        let l = &self.layout;
        let base = self.tstart[c0];
        let rc2 = self.rc * self.rc;
        ROW_BUF.with(|b| {
            let buf = &mut *b.borrow_mut();
            for c in c0..c1 {
                let cc = [
                    c / (l.cells[1] * l.cells[2]),
                    (c / l.cells[2]) % l.cells[1],
                    c % l.cells[2],
                ];
                for t in self.tstart[c]..self.tstart[c + 1] {
                    let mut u = [0.0; 3];
                    for_each_row(&self.bx, l, self.rc, self.tpos[t], cc, |r0, r1, o| {
                        let (k0, k1) = (self.start[r0], self.start[r1]);
                        if self.stresslet {
                            stresslet_row(
                                self.table, self.soa, self.str, k0, k1, o, rc2, self.thr2, buf,
                                &mut u,
                            )
                        } else {
                            stokeslet_row(
                                self.table, self.soa, self.str, k0, k1, o, rc2, self.thr2,
                                self.selfc, buf, &mut u,
                            )
                        }
                    });
                    res[t - base] = u;
                }
            }
        });
    }
}

/// Collects into `buf` the entries `k0..k1` within `rc2` of `o` (no branch per entry); returns their count.
#[inline(always)]
fn within(
    s: &[Vec<f64>; 3],
    k0: usize,
    k1: usize,
    o: [f64; 3],
    rc2: f64,
    buf: &mut Vec<u32>,
) -> usize {
    let len = k1 - k0;
    if buf.len() < len + 1 {
        buf.resize(len + 1, 0);
    }
    let (xs, ys, zs) = (&s[0][k0..k1], &s[1][k0..k1], &s[2][k0..k1]);
    let b = &mut buf[..len + 1];
    let mut n = 0;
    for k in 0..len {
        let rx = o[0] - xs[k];
        let ry = o[1] - ys[k];
        let rz = o[2] - zs[k];
        let r2 = rx * rx + ry * ry + rz * rz;
        b[n] = (k0 + k) as u32;
        n += (r2 < rc2) as usize;
    }
    n
}

/// The Stokeslet's real-space sum over one row (module docs).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn stokeslet_row(
    table: &RadialTable,
    s: &[Vec<f64>; 3],
    q: &[Vec<f64>; 6],
    k0: usize,
    k1: usize,
    o: [f64; 3],
    rc2: f64,
    thr2: f64,
    selfc: f64,
    buf: &mut Vec<u32>,
    u: &mut [f64; 3],
) {
    let n = within(s, k0, k1, o, rc2, buf);
    let (xs, ys, zs, f0, f1, f2) = (&s[0], &s[1], &s[2], &q[0], &q[1], &q[2]);
    for &k in &buf[..n] {
        let k = k as usize;
        let r = [o[0] - xs[k], o[1] - ys[k], o[2] - zs[k]];
        let r2 = r[0] * r[0] + r[1] * r[1] + r[2] * r[2];
        let f = [f0[k], f1[k], f2[k]];
        if r2 <= thr2 {
            u[0] += selfc * f[0];
            u[1] += selfc * f[1];
            u[2] += selfc * f[2];
            continue;
        }
        let rn = r2.sqrt();
        let ir = 1.0 / rn;
        let (a, b) = table.eval(rn);
        let al = a * ir;
        let rf = b * ir * ir * ir * (r[0] * f[0] + r[1] * f[1] + r[2] * f[2]);
        u[0] += al * f[0] + rf * r[0];
        u[1] += al * f[1] + rf * r[1];
        u[2] += al * f[2] + rf * r[2];
    }
}

/// The stresslet's real-space sum over one row (module docs); coincident pairs contribute nothing.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn stresslet_row(
    table: &RadialTable,
    s: &[Vec<f64>; 3],
    q: &[Vec<f64>; 6],
    k0: usize,
    k1: usize,
    o: [f64; 3],
    rc2: f64,
    thr2: f64,
    buf: &mut Vec<u32>,
    u: &mut [f64; 3],
) {
    let n = within(s, k0, k1, o, rc2, buf);
    for &k in &buf[..n] {
        let k = k as usize;
        let r = [o[0] - s[0][k], o[1] - s[1][k], o[2] - s[2][k]];
        let r2 = r[0] * r[0] + r[1] * r[1] + r[2] * r[2];
        if r2 <= thr2 {
            continue;
        }
        let f = [q[0][k], q[1][k], q[2][k]];
        let nv = [q[3][k], q[4][k], q[5][k]];
        let rn = r2.sqrt();
        let ir = 1.0 / rn;
        let (ct, d) = table.eval(rn);
        let ir2 = ir * ir;
        let c = ct * ir2 * ir2 * ir;
        let rf = r[0] * f[0] + r[1] * f[1] + r[2] * f[2];
        let rnn = r[0] * nv[0] + r[1] * nv[1] + r[2] * nv[2];
        let fnn = f[0] * nv[0] + f[1] * nv[1] + f[2] * nv[2];
        let a = c * rf * rnn + d * fnn;
        u[0] += a * r[0] + d * (f[0] * rnn + nv[0] * rf);
        u[1] += a * r[1] + d * (f[1] * rnn + nv[1] * rf);
        u[2] += a * r[2] + d * (f[2] * rnn + nv[2] * rf);
    }
}
