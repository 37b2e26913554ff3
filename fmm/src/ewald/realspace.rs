//! The real-space part of the Ewald sum: a cell list over the sources (cells of about `r_c/2`), and the
//! sum of the real-space kernel over all source images within `r_c` of each target, parallel over
//! blocks of target cells.
//!
//! The sources are sorted by cell once per apply (z fastest), with positions and strengths copied into
//! contiguous arrays (structure of arrays). For a target cell, the cells within reach of any point of it
//! form rows along z whose sources are contiguous; each row is clipped to the part within `r_c` plus the
//! cell's half-diagonal of the cell's centre, and the rows are staged, moved by their image shift, into
//! one contiguous array ([`super::pair_sums::Stage`]). Each target of the cell then sweeps the staged
//! array in two passes: a filter collecting, without branches, the sources within `r_c`, and the
//! evaluation of the kernel at them with the tabulated radial factors of
//! [`crate::kernels::radial::RadialTable`] (no `erfc` or `exp` per pair), in AVX-512 where the CPU has it
//! ([`super::pair_sums`]).

use rayon::prelude::{IndexedParallelIterator, ParallelIterator, ParallelSliceMut};

use super::pair_sums::{PairKernel, Record, SortedStrengths, Stage, avx512_available};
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
    /// Cell of each point in the given order (scratch of the sort).
    cells: Vec<u32>,
}

/// Sorts `(cell, index)` keys of `points` in `layout` (wrapped into `bx`) by a counting sort (stable:
/// within a cell by index, the order a comparison sort of the pairs gives), and fills `start`
/// (length `nc + 1`: `start[c]..start[c + 1]` are the keys of cell `c`). The cells are found in
/// parallel into `cells` (scratch); the histogram and the scatter are serial (about 10 ms at N = 1e6,
/// against 40 ms of wall time for the parallel sort they replace).
fn sort_keys(
    bx: &PeriodicBox,
    layout: &CellLayout,
    points: &[[f64; 3]],
    cells: &mut Vec<u32>,
    keys: &mut Vec<(u32, u32)>,
    start: &mut Vec<usize>,
) {
    let nc = layout.len();
    cells.resize(points.len(), 0);
    cells.par_chunks_mut(4096).enumerate().for_each(|(c, ch)| {
        for (k, cell) in ch.iter_mut().enumerate() {
            let i = c * 4096 + k;
            *cell = layout.linear(layout.cell3(bx, &bx.wrap(points[i]))) as u32;
        }
    });
    start.clear();
    start.resize(nc + 1, 0);
    for &c in cells.iter() {
        start[c as usize + 1] += 1;
    }
    for c in 0..nc {
        start[c + 1] += start[c];
    }
    // scatter with start[c] as the cursor of cell c; afterwards start[c] is the end of cell c
    keys.resize(points.len(), (0, 0));
    for (i, &c) in cells.iter().enumerate() {
        let s = &mut start[c as usize];
        keys[*s] = (c, i as u32);
        *s += 1;
    }
    for c in (1..=nc).rev() {
        start[c] = start[c - 1];
    }
    start[0] = 0;
}

impl CellList {
    /// Rebuilds the list for `points` with cutoff `rc`, reusing the buffers.
    pub fn build(&mut self, bx: &PeriodicBox, rc: f64, points: &[[f64; 3]]) {
        let layout = CellLayout::new(bx, rc, 2 * points.len().max(64));
        self.bx = Some(*bx);
        self.layout = Some(layout);
        self.rc = rc;
        let mut keys = std::mem::take(&mut self.keys);
        sort_keys(
            bx,
            &layout,
            points,
            &mut self.cells,
            &mut keys,
            &mut self.start,
        );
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
        for_each_row(&bx, &l, self.rc, w, cc, |s0, s1, shift| {
            let o = [w[0] + shift[0], w[1] + shift[1], w[2] + shift[2]];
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
            + self.cells.capacity() * 4
    }

    /// Copies the strengths into cell order: the Stokeslet's into `soa` (`f1, f2, f3`), the
    /// stresslet's into `rec` (records `[f1, f2, f3, n1, n2, n3, 0, 0]`, staged as they are).
    fn load_strengths(&self, st: Strengths<'_>, soa: &mut [Vec<f64>; 3], rec: &mut Vec<Record>) {
        let n = self.index.len();
        let idx = &self.index;
        match st {
            Strengths::Stokeslet(f) => {
                for (d, v) in soa.iter_mut().enumerate() {
                    v.resize(n, 0.0);
                    v.par_chunks_mut(4096).enumerate().for_each(|(b, ch)| {
                        for (k, x) in ch.iter_mut().enumerate() {
                            *x = f[idx[b * 4096 + k]][d];
                        }
                    });
                }
            }
            Strengths::Stresslet(f, nr) => {
                rec.resize(n, Record::default());
                rec.par_chunks_mut(4096).enumerate().for_each(|(b, ch)| {
                    for (k, x) in ch.iter_mut().enumerate() {
                        let i = idx[b * 4096 + k];
                        let (f, nr) = (f[i], nr[i]);
                        *x = Record([f[0], f[1], f[2], nr[0], nr[1], nr[2], 0.0, 0.0]);
                    }
                });
            }
        }
    }
}

/// Calls `f(c0, c1, shift)` for every row of cells within reach of a target at wrapped position `w` in
/// cell `cc` that can hold points within `rc`: the sorted entries `start[c0]..start[c1]` (consecutive
/// cells along z), whose images `x_s - shift` are the ones near the target (equivalently, the target
/// moved to `w + shift` sees the sources as stored).
#[inline]
fn for_each_row(
    bx: &PeriodicBox,
    l: &CellLayout,
    rc: f64,
    w: [f64; 3],
    cc: [usize; 3],
    f: impl FnMut(usize, usize, [f64; 3]),
) {
    for_each_row_box(bx, l, rc, [w, w], [cc, cc], f)
}

/// [`for_each_row`] for all targets in the box `tb = [lo, hi]` (wrapped coordinates) of the cells
/// `cb[0]..=cb[1]`: every row that can hold points within `rc` of some point of the box.
#[inline]
fn for_each_row_box(
    bx: &PeriodicBox,
    l: &CellLayout,
    rc: f64,
    tb: [[f64; 3]; 2],
    cb: [[usize; 3]; 2],
    mut f: impl FnMut(usize, usize, [f64; 3]),
) {
    let len = bx.lengths;
    let rc2 = rc * rc;
    let side: [f64; 3] = std::array::from_fn(|d| bx.lengths[d] / l.cells[d] as f64);
    let inv_side2 = 1.0 / side[2];
    let reach = l.reach.map(|r| r as i64);
    let ncell = l.cells.map(|c| c as i64);
    let [clo, chi] = cb.map(|c| c.map(|v| v as i64));
    let [lo, hi] = tb;
    // distance from the target box to the slab of unwrapped cell index i along dimension d
    let gap = |d: usize, i: i64| -> f64 {
        let a = i as f64 * side[d];
        (a - hi[d]).max(lo[d] - (a + side[d])).max(0.0)
    };
    for ix in clo[0] - reach[0]..=chi[0] + reach[0] {
        let gx = gap(0, ix);
        let gx2 = gx * gx;
        if gx2 >= rc2 {
            continue;
        }
        let (cx, sx) = wrap_cell(ix, ncell[0]);
        let ox = sx * len[0];
        for iy in clo[1] - reach[1]..=chi[1] + reach[1] {
            let gy = gap(1, iy);
            let g2 = gx2 + gy * gy;
            if g2 >= rc2 {
                continue;
            }
            let (cy, sy) = wrap_cell(iy, ncell[1]);
            let oy = sy * len[1];
            let ext = (rc2 - g2).sqrt();
            let z0 = floor_i64((lo[2] - ext) * inv_side2).max(clo[2] - reach[2]);
            let z1 = floor_i64((hi[2] + ext) * inv_side2).min(chi[2] + reach[2]);
            let row = (cx as usize * l.cells[1] + cy as usize) * l.cells[2];
            // split [z0, z1] into pieces of one image shift each
            let mut a = z0;
            while a <= z1 {
                let (wa, sz) = wrap_cell(a, ncell[2]);
                let b = z1.min(a + (ncell[2] - 1 - wa));
                let wb = wa + (b - a);
                let oz = sz * len[2];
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
    /// Cell of each target in the given order (scratch of the sort).
    cells: Vec<u32>,
    start: Vec<usize>,
    pos: Vec<[f64; 3]>,
}

impl TargetCells {
    /// Sorts `tg` into the cells of `list` (built before), reusing the buffers.
    pub(crate) fn build(&mut self, list: &CellList, tg: &[[f64; 3]]) {
        let (Some(bx), Some(layout)) = (list.bx, list.layout) else {
            return;
        };
        sort_keys(
            &bx,
            &layout,
            tg,
            &mut self.cells,
            &mut self.keys,
            &mut self.start,
        );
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
        self.keys.capacity() * 8
            + self.cells.capacity() * 4
            + self.start.capacity() * 8
            + self.pos.capacity() * 24
    }
}

/// Scratch of the real-space sum: the strengths in cell order and the results in sorted order.
#[derive(Clone, Debug, Default)]
pub(crate) struct RealScratch {
    /// The Stokeslet's strengths in cell order.
    strengths: [Vec<f64>; 3],
    /// The stresslet's strengths in cell order.
    records: Vec<Record>,
    res: Vec<[f64; 3]>,
}

impl RealScratch {
    /// Bytes held.
    pub(crate) fn bytes(&self) -> usize {
        self.strengths
            .iter()
            .map(|v| v.capacity() * 8)
            .sum::<usize>()
            + self.records.capacity() * std::mem::size_of::<Record>()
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
/// to the list's cutoff. `simd`: use the AVX-512 pair sums when the CPU has them (else the scalar ones).
#[allow(clippy::too_many_arguments)]
pub(crate) fn real_space_sum(
    list: &CellList,
    targets: Option<&TargetCells>,
    table: &RadialTable,
    xi: f64,
    strengths: Strengths<'_>,
    simd: bool,
    scratch: &mut RealScratch,
    out: &mut [[f64; 3]],
) {
    let (Some(bx), Some(layout)) = (list.bx, list.layout) else {
        return;
    };
    list.load_strengths(strengths, &mut scratch.strengths, &mut scratch.records);
    // targets sorted by cell: the sources' own order, or sorted before
    let (tpos, tstart, tindex): SortedTargets<'_> = match targets {
        None => (&list.pos, &list.start, None),
        Some(t) => (&t.pos, &t.start, Some(&t.keys)),
    };
    let nt = tpos.len();
    scratch.res.resize(nt, [0.0; 3]);
    let stresslet = matches!(strengths, Strengths::Stresslet(..));
    let ctx = RowContext {
        bx,
        layout,
        rc: list.rc,
        kernel: PairKernel {
            table,
            rc2: list.rc * list.rc,
            thr2: (COINCIDENT_FRACTION * bx.min_length()).powi(2),
            selfc: stokeslet::self_coefficient(xi),
            stresslet,
            simd: simd && avx512_available(),
        },
        sorted: if stresslet {
            SortedStrengths::Stresslet(&scratch.records)
        } else {
            SortedStrengths::Stokeslet(&scratch.strengths)
        },
        soa: &list.soa,
        start: &list.start,
        tpos,
        tstart,
    };
    ctx.planes(0, layout.cells[0].div_ceil(BLOCK_CELLS), &mut scratch.res);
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
    static STAGE: std::cell::RefCell<Stage> = std::cell::RefCell::new(Stage::default());
}

/// What the sum over target cells reads.
struct RowContext<'a> {
    bx: PeriodicBox,
    layout: CellLayout,
    rc: f64,
    kernel: PairKernel<'a>,
    soa: &'a [Vec<f64>; 3],
    sorted: SortedStrengths<'a>,
    start: &'a [usize],
    tpos: &'a [[f64; 3]],
    tstart: &'a [usize],
}

/// Target cells per block (per dimension) that share one staging of their neighbourhood.
const BLOCK_CELLS: usize = 2;

impl RowContext<'_> {
    /// The sums at the targets of the x-planes of cells `BLOCK_CELLS * b0 .. BLOCK_CELLS * b1` into
    /// `res` (their sorted results), split in halves in parallel down to about [`TARGETS_PER_TASK`]
    /// targets: over x-planes of blocks, then within one x-plane of blocks over its y-rows
    /// ([`Self::rows`]), so that there are enough tasks to balance two or more threads at N = 1e5
    /// (13 cells per dimension there: 7 x-planes of blocks alone bound 2 threads to 13/7 = 1.86x).
    fn planes(&self, b0: usize, b1: usize, res: &mut [[f64; 3]]) {
        let l = &self.layout;
        let first = |b: usize| self.tstart[l.linear([(BLOCK_CELLS * b).min(l.cells[0]), 0, 0])];
        if b1 - b0 > 1 && res.len() > TARGETS_PER_TASK {
            let bm = (b0 + b1) / 2;
            let (lo, hi) = res.split_at_mut(first(bm) - first(b0));
            rayon::join(|| self.planes(b0, bm, lo), || self.planes(bm, b1, hi));
            return;
        }
        let nb1 = l.cells[1].div_ceil(BLOCK_CELLS);
        let mut rest = res;
        for bx in b0..b1 {
            // the block plane's two cell planes (the second empty when the cells are odd in number)
            let ix = BLOCK_CELLS * bx;
            let mid = self.row_start(ix + 1, 0) - self.row_start(ix, 0);
            let end = first(bx + 1) - first(bx);
            let (plane, tail) = rest.split_at_mut(end);
            let (r0, r1) = plane.split_at_mut(mid);
            self.rows(bx, 0, nb1, r0, r1);
            rest = tail;
        }
    }

    /// Sorted index of the first target of cell row `(ix, iy)` (clipped to the grid of cells: the end
    /// of the plane or of the list).
    fn row_start(&self, ix: usize, iy: usize) -> usize {
        let l = &self.layout;
        if ix >= l.cells[0] {
            return self.tstart[l.linear([l.cells[0], 0, 0])];
        }
        self.tstart[l.linear([ix, iy.min(l.cells[1]), 0])]
    }

    /// The sums at the targets of the block rows `by0..by1` of block x-plane `bx`: `r0` and `r1` are
    /// the results of those rows in the block's first and second cell x-plane. Split in halves in
    /// parallel down to about [`TARGETS_PER_TASK`] targets.
    fn rows(&self, bx: usize, by0: usize, by1: usize, r0: &mut [[f64; 3]], r1: &mut [[f64; 3]]) {
        let ix = BLOCK_CELLS * bx;
        if by1 - by0 > 1 && r0.len() + r1.len() > TARGETS_PER_TASK {
            let bm = (by0 + by1) / 2;
            let (lo0, hi0) = r0.split_at_mut(
                self.row_start(ix, BLOCK_CELLS * bm) - self.row_start(ix, BLOCK_CELLS * by0),
            );
            let (lo1, hi1) = r1.split_at_mut(
                self.row_start(ix + 1, BLOCK_CELLS * bm)
                    - self.row_start(ix + 1, BLOCK_CELLS * by0),
            );
            rayon::join(
                || self.rows(bx, by0, bm, lo0, lo1),
                || self.rows(bx, bm, by1, hi0, hi1),
            );
            return;
        }
        let base = [
            self.row_start(ix, BLOCK_CELLS * by0),
            self.row_start(ix + 1, BLOCK_CELLS * by0),
        ];
        let nb2 = self.layout.cells[2].div_ceil(BLOCK_CELLS);
        STAGE.with(|b| {
            let st = &mut *b.borrow_mut();
            for by in by0..by1 {
                for bz in 0..nb2 {
                    self.block([bx, by, bz], st, base, [&mut *r0, &mut *r1]);
                }
            }
        });
    }

    /// The sums at the targets of block `b` (cells `BLOCK_CELLS b .. BLOCK_CELLS (b + 1)` per
    /// dimension, clipped to the grid of cells): stages the sources near the block's targets once, then
    /// sums for each target; `res[k][t - base[k]]` is the result of target `t` in the block's cell
    /// x-plane `k` (0 or 1).
    fn block(&self, b: [usize; 3], st: &mut Stage, base: [usize; 2], res: [&mut [[f64; 3]]; 2]) {
        let l = &self.layout;
        let c0 = b.map(|v| BLOCK_CELLS * v);
        let c1: [usize; 3] = std::array::from_fn(|d| (c0[d] + BLOCK_CELLS).min(l.cells[d]) - 1);
        // the bounding box of the block's targets
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        let mut any = false;
        for ix in c0[0]..=c1[0] {
            for iy in c0[1]..=c1[1] {
                let (t0, t1) = (
                    self.tstart[l.linear([ix, iy, c0[2]])],
                    self.tstart[l.linear([ix, iy, c1[2]]) + 1],
                );
                for p in &self.tpos[t0..t1] {
                    for d in 0..3 {
                        lo[d] = lo[d].min(p[d]);
                        hi[d] = hi[d].max(p[d]);
                    }
                }
                any |= t1 > t0;
            }
        }
        if !any {
            return;
        }
        st.clear(std::array::from_fn(|d| 0.5 * (lo[d] + hi[d])));
        for_each_row_box(&self.bx, l, self.rc, [lo, hi], [c0, c1], |r0, r1, shift| {
            st.push_row(self.soa, self.sorted, self.start[r0], self.start[r1], shift);
        });
        st.finish();
        for ix in c0[0]..=c1[0] {
            for iy in c0[1]..=c1[1] {
                let (t0, t1) = (
                    self.tstart[l.linear([ix, iy, c0[2]])],
                    self.tstart[l.linear([ix, iy, c1[2]]) + 1],
                );
                let k = ix - c0[0];
                for t in t0..t1 {
                    res[k][t - base[k]] = self.kernel.target(st, self.tpos[t]);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kernels::{stokeslet, stresslet};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn points(rng: &mut ChaCha8Rng, n: usize, l: [f64; 3]) -> Vec<[f64; 3]> {
        (0..n)
            .map(|_| std::array::from_fn(|d| rng.r#gen::<f64>() * l[d]))
            .collect()
    }

    /// The AVX-512 and the scalar pair sums against each other and against the exact kernel
    /// (`erfc`/`exp` per pair through `for_each_neighbour`), for both kernels, targets = sources (with
    /// a duplicated point: a coincident pair) and separate targets, in a 1 x 2 x 3 box. Bounds, per
    /// target and component, relative to `scale = sum over pairs of |term|`: SIMD against scalar
    /// `1e-14` (the same terms, up to a few roundings each from fused multiply-adds and the order of
    /// 16 partial sums: `~ n_pairs^(1/2) 1e-16`, about `1e-15` for 100 pairs, with a margin); both
    /// against the exact kernel `1e-13` (the tables are within `1e-14` of each radial factor,
    /// `tables_match_formulas`, plus the same rounding).
    #[test]
    fn simd_matches_scalar() {
        let l = [1.0, 2.0, 3.0];
        let bx = PeriodicBox::new(l).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let mut src = points(&mut rng, 3000, l);
        src[17] = src[3];
        let f = points(&mut rng, 3000, [1.0; 3]);
        let nr = points(&mut rng, 3000, [1.0; 3]);
        let tg = points(&mut rng, 700, l);
        let (xi, rc) = (9.0, 0.37);
        let thr2 = (COINCIDENT_FRACTION * bx.min_length()).powi(2);
        let mut list = CellList::default();
        list.build(&bx, rc, &src);
        let mut tcells = TargetCells::default();
        tcells.build(&list, &tg);
        let simd_checked = crate::ewald::pair_sums::avx512_available();
        for stress in [false, true] {
            let table = if stress {
                RadialTable::stresslet(xi, rc)
            } else {
                RadialTable::stokeslet(xi, rc)
            };
            let st = if stress {
                Strengths::Stresslet(&f, &nr)
            } else {
                Strengths::Stokeslet(&f)
            };
            for separate in [false, true] {
                let targets: &[[f64; 3]] = if separate { &tg } else { &src };
                let tc = separate.then_some(&tcells);
                let run = |simd: bool| {
                    let mut out = vec![[0.0; 3]; targets.len()];
                    let mut scratch = RealScratch::default();
                    real_space_sum(&list, tc, &table, xi, st, simd, &mut scratch, &mut out);
                    out
                };
                let (a, b) = (run(false), run(true));
                for (t, x) in targets.iter().enumerate() {
                    let (mut exact, mut scale) = ([0.0; 3], 0.0f64);
                    list.for_each_neighbour(*x, |j, r, r2| {
                        let v = if r2 <= thr2 {
                            if stress {
                                [0.0; 3]
                            } else {
                                f[j].map(|c| c * stokeslet::self_coefficient(xi))
                            }
                        } else if stress {
                            stresslet::real_space_apply(r, xi, f[j], nr[j])
                        } else {
                            stokeslet::real_space_apply(r, xi, f[j])
                        };
                        for d in 0..3 {
                            exact[d] += v[d];
                            scale += v[d].abs();
                        }
                    });
                    for d in 0..3 {
                        assert!(
                            (a[t][d] - b[t][d]).abs() <= 1e-14 * scale,
                            "stresslet {stress}, separate {separate}, target {t}: {} {}",
                            a[t][d],
                            b[t][d]
                        );
                        assert!((a[t][d] - exact[d]).abs() <= 1e-13 * scale);
                        assert!((b[t][d] - exact[d]).abs() <= 1e-13 * scale);
                    }
                }
            }
        }
        // on a CPU without AVX-512 both runs are the scalar code and the test checks only that
        eprintln!("AVX-512 pair sums tested: {simd_checked}");
    }
}
