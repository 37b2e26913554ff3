//! The real-space part of the Ewald sum on one x-slab: a cell list over the slab's own sources and the
//! ghost source images within `r_c` of it, and the sum of the Hasimoto real-space kernel over the sources
//! within `r_c` of each owned target (DESIGN.md section 4; the single-node sibling is
//! [`crate::ewald::realspace::CellList`]).
//!
//! In x the list covers `[x_lo, x_hi) = [x0 h - r_c, x1 h + r_c)` (with a small margin) without wrapping:
//! the ghost sources arrive as explicit periodic images, shifted by multiples of `L1` into that range. In
//! y and z it is periodic, exactly as the single-node list: cells of side at least `r_c/2` (reach 2),
//! coarsened to `r_c` when that would give more than `2 n` cells. The sum per target runs over the cells
//! in a fixed order, so it is the same for any number of threads.

use rayon::prelude::{IndexedParallelIterator, ParallelIterator, ParallelSliceMut};

use crate::direct::COINCIDENT_FRACTION;
use crate::kernels::radial::RadialTable;
use crate::kernels::stokeslet;
use crate::periodic_box::PeriodicBox;

/// The cell list of one slab's sources (module docs).
#[derive(Clone, Debug, Default)]
pub(crate) struct SlabCells {
    x_lo: f64,
    side: [f64; 3],
    cells: [usize; 3],
    reach: [usize; 3],
    lengths: [f64; 3],
    rc: f64,
    /// `start[c]..start[c + 1]` are the sorted sources of cell `c`.
    start: Vec<usize>,
    pos: Vec<[f64; 3]>,
    strength: Vec<[f64; 6]>,
    count: Vec<usize>,
    order: Vec<(u32, u32)>,
    sorted: Vec<[f64; 3]>,
}

impl SlabCells {
    /// Rebuilds the list for the sources `pos` (x in `[x_lo, x_hi)`, y and z in the box) with strengths
    /// `strength` (`[f, n]`; `n` unused by the Stokeslet), cutoff `rc`, reusing the buffers.
    pub fn build(
        &mut self,
        bx: &PeriodicBox,
        rc: f64,
        x_range: (f64, f64),
        pos: &[[f64; 3]],
        strength: &[[f64; 6]],
    ) {
        let (x_lo, x_hi) = x_range;
        let extent = [x_hi - x_lo, bx.lengths[1], bx.lengths[2]];
        let max_cells = 2 * pos.len().max(64);
        let mut div = 2.0;
        let cells: [usize; 3] = loop {
            let c: [usize; 3] = std::array::from_fn(|d| {
                ((extent[d] * div / rc).floor() as usize).clamp(1, 1 << 20)
            });
            let total = c.iter().map(|&v| v as f64).product::<f64>();
            if total <= max_cells as f64 || div <= 1.0 {
                break c;
            }
            div = 1.0;
        };
        self.x_lo = x_lo;
        self.cells = cells;
        self.side = std::array::from_fn(|d| extent[d] / cells[d] as f64);
        self.reach = std::array::from_fn(|d| (rc / self.side[d]).ceil() as usize);
        self.lengths = bx.lengths;
        self.rc = rc;
        let nc = cells[0] * cells[1] * cells[2];
        self.count.clear();
        self.count.resize(nc + 1, 0);
        for p in pos {
            let c = self.cell_of(p);
            self.count[c + 1] += 1;
        }
        for c in 0..nc {
            self.count[c + 1] += self.count[c];
        }
        self.start.clear();
        self.start.extend_from_slice(&self.count);
        self.pos.resize(pos.len(), [0.0; 3]);
        self.strength.resize(pos.len(), [0.0; 6]);
        for (p, s) in pos.iter().zip(strength) {
            let c = self.cell_of(p);
            let k = self.count[c];
            self.count[c] += 1;
            self.pos[k] = *p;
            self.strength[k] = *s;
        }
    }

    #[inline]
    fn cell_index(&self, p: &[f64; 3]) -> [i64; 3] {
        let o = [p[0] - self.x_lo, p[1], p[2]];
        std::array::from_fn(|d| {
            ((o[d] / self.side[d]).max(0.0) as i64).min(self.cells[d] as i64 - 1)
        })
    }

    #[inline]
    fn cell_of(&self, p: &[f64; 3]) -> usize {
        let c = self.cell_index(p);
        ((c[0] as usize * self.cells[1]) + c[1] as usize) * self.cells[2] + c[2] as usize
    }

    /// Calls `f(k, r, r2)` for every sorted source `k` within the cutoff of the target `x` (x within the
    /// slab, y and z in the box), with `r = x - x_k` (nearest image in y and z through the cells).
    #[inline]
    fn for_each_neighbour(&self, x: [f64; 3], mut f: impl FnMut(usize, [f64; 3], f64)) {
        let cc = self.cell_index(&x);
        let rc2 = self.rc * self.rc;
        let reach = self.reach.map(|r| r as i64);
        let n = self.cells.map(|c| c as i64);
        for dx in -reach[0]..=reach[0] {
            let cx = cc[0] + dx;
            if cx < 0 || cx >= n[0] {
                continue;
            }
            for dy in -reach[1]..=reach[1] {
                let (cy, sy) = wrap_cell(cc[1] + dy, n[1]);
                let oy = x[1] + sy * self.lengths[1];
                for dz in -reach[2]..=reach[2] {
                    let (cz, sz) = wrap_cell(cc[2] + dz, n[2]);
                    let oz = x[2] + sz * self.lengths[2];
                    let c = ((cx * n[1] + cy) * n[2] + cz) as usize;
                    let s0 = self.start[c];
                    for (k, p) in self.pos[s0..self.start[c + 1]].iter().enumerate() {
                        let r = [x[0] - p[0], oy - p[1], oz - p[2]];
                        let r2 = r[0] * r[0] + r[1] * r[1] + r[2] * r[2];
                        if r2 < rc2 {
                            f(s0 + k, r, r2);
                        }
                    }
                }
            }
        }
    }

    /// The real-space sum at the targets, written to `out` (same order as `targets`): the Stokeslet
    /// (`stresslet == false`, with the self term `-(4 xi/sqrt(pi)) f` at coincident pairs) or the
    /// stresslet (coincident pairs skipped), with the single-node coincidence threshold
    /// `COINCIDENT_FRACTION` times the shortest box side, and the radial factors of `table` (the
    /// plan's, which the single-node pair sums of [`crate::ewald::realspace`] use), so that it agrees
    /// with the single-node plan to rounding whatever the table's precision.
    pub fn sum(
        &mut self,
        xi: f64,
        stresslet: bool,
        table: &RadialTable,
        targets: &[[f64; 3]],
        out: &mut [[f64; 3]],
    ) {
        let min_len = self.lengths.iter().cloned().fold(f64::INFINITY, f64::min);
        let thr2 = (COINCIDENT_FRACTION * min_len).powi(2);
        let mut order = std::mem::take(&mut self.order);
        order.clear();
        order.extend(
            targets
                .iter()
                .enumerate()
                .map(|(i, x)| (self.cell_of(x) as u32, i as u32)),
        );
        order.par_sort_unstable();
        let mut sorted = std::mem::take(&mut self.sorted);
        sorted.resize(targets.len(), [0.0; 3]);
        let selfc = stokeslet::self_coefficient(xi);
        let this = &*self;
        sorted
            .par_chunks_mut(256)
            .enumerate()
            .for_each(|(ci, chunk)| {
                for (k, o) in chunk.iter_mut().enumerate() {
                    let x = targets[order[ci * 256 + k].1 as usize];
                    let mut u = [0.0; 3];
                    this.for_each_neighbour(x, |j, r, r2| {
                        let q = &this.strength[j];
                        let f = [q[0], q[1], q[2]];
                        let v = if stresslet {
                            if r2 <= thr2 {
                                return;
                            }
                            table_stresslet(table, r, r2, f, [q[3], q[4], q[5]])
                        } else if r2 <= thr2 {
                            [selfc * f[0], selfc * f[1], selfc * f[2]]
                        } else {
                            table_stokeslet(table, r, r2, f)
                        };
                        u[0] += v[0];
                        u[1] += v[1];
                        u[2] += v[2];
                    });
                    *o = u;
                }
            });
        for (k, &(_, t)) in order.iter().enumerate() {
            out[t as usize] = sorted[k];
        }
        self.order = order;
        self.sorted = sorted;
    }
}

/// `S^R(r) f` from the tabulated factors `(a, b)`: `(a/r) f + (b/r^3) (r.f) r` (the single-node scalar
/// pair sum's arithmetic).
#[inline]
fn table_stokeslet(table: &RadialTable, r: [f64; 3], r2: f64, f: [f64; 3]) -> [f64; 3] {
    let rn = r2.sqrt();
    let ir = 1.0 / rn;
    let (a, b) = table.eval(rn);
    let al = a * ir;
    let rf = b * ir * ir * ir * (r[0] * f[0] + r[1] * f[1] + r[2] * f[2]);
    std::array::from_fn(|d| al * f[d] + rf * r[d])
}

/// `T^R(r) : f n` from the tabulated factors `(c~, d)`: `(c~/r^5) (r.f) (r.n) r + d ((f.n) r + (r.n) f
/// + (r.f) n)` (the single-node scalar pair sum's arithmetic).
#[inline]
fn table_stresslet(
    table: &RadialTable,
    r: [f64; 3],
    r2: f64,
    f: [f64; 3],
    n: [f64; 3],
) -> [f64; 3] {
    let rn = r2.sqrt();
    let ir = 1.0 / rn;
    let (ct, d) = table.eval(rn);
    let ir2 = ir * ir;
    let c = ct * ir2 * ir2 * ir;
    let rf = r[0] * f[0] + r[1] * f[1] + r[2] * f[2];
    let rnn = r[0] * n[0] + r[1] * n[1] + r[2] * n[2];
    let fnn = f[0] * n[0] + f[1] * n[1] + f[2] * n[2];
    let a = c * rf * rnn + d * fnn;
    std::array::from_fn(|e| a * r[e] + d * (f[e] * rnn + n[e] * rf))
}

/// Wraps a cell index; returns it and the image shift (in box lengths) to add to the target.
#[inline]
fn wrap_cell(c: i64, n: i64) -> (i64, f64) {
    let w = c.rem_euclid(n);
    (w, -((c - w) / n) as f64)
}
