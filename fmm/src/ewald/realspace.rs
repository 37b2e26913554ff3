//! The real-space part of the Ewald sum: a cell list over the sources (cells of about `r_c/2`), and the
//! sum of the real-space kernel over all source images within `r_c` of each target, parallel over
//! targets sorted by cell.

use rayon::prelude::{IndexedParallelIterator, ParallelIterator, ParallelSliceMut};

use crate::direct::COINCIDENT_FRACTION;
use crate::kernels::{stokeslet, stresslet};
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
    /// Strengths `[f, n]` of each sorted entry (loaded by the sums).
    strength: Vec<[f64; 6]>,
    count: Vec<usize>,
}

impl CellList {
    /// Rebuilds the list for `points` with cutoff `rc`, reusing the buffers.
    pub fn build(&mut self, bx: &PeriodicBox, rc: f64, points: &[[f64; 3]]) {
        let layout = CellLayout::new(bx, rc, 2 * points.len().max(64));
        let nc = layout.cells[0] * layout.cells[1] * layout.cells[2];
        self.bx = Some(*bx);
        self.layout = Some(layout);
        self.rc = rc;
        self.count.clear();
        self.count.resize(nc + 1, 0);
        self.index.resize(points.len(), 0);
        self.pos.resize(points.len(), [0.0; 3]);
        for p in points {
            let c = self.cell_of(&bx.wrap(*p));
            self.count[c + 1] += 1;
        }
        for c in 0..nc {
            self.count[c + 1] += self.count[c];
        }
        self.start.clear();
        self.start.extend_from_slice(&self.count);
        for (i, p) in points.iter().enumerate() {
            let w = bx.wrap(*p);
            let c = self.cell_of(&w);
            let s = self.count[c];
            self.count[c] += 1;
            self.index[s] = i;
            self.pos[s] = w;
        }
    }

    /// The layout of the cells.
    pub fn layout(&self) -> Option<CellLayout> {
        self.layout
    }

    /// The cutoff the list was built for.
    pub fn cutoff(&self) -> f64 {
        self.rc
    }

    /// The cell of a wrapped position, as a linear index.
    #[inline]
    fn cell_of(&self, w: &[f64; 3]) -> usize {
        let l = self.layout.expect("built");
        let bx = self.bx.expect("built");
        let c: [usize; 3] = std::array::from_fn(|d| {
            ((w[d] / bx.lengths[d] * l.cells[d] as f64) as usize).min(l.cells[d] - 1)
        });
        (c[0] * l.cells[1] + c[1]) * l.cells[2] + c[2]
    }

    /// Calls `f(j, r, r2)` for every source image within the cutoff of the target `x`, with `j` the
    /// source's original index, `r = x - (x_j + p)` the separation from the image and `r2 = |r|^2`.
    /// Coincident pairs (`|r|` below `1e-12` of the shortest box side) are included with `r2` about 0.
    #[inline]
    pub fn for_each_neighbour(&self, x: [f64; 3], mut f: impl FnMut(usize, [f64; 3], f64)) {
        self.for_each_sorted(x, |k, r, r2| f(self.index[k], r, r2));
    }

    /// Copies the strengths into cell order.
    fn load_strengths(&mut self, st: Strengths<'_>) {
        self.strength.resize(self.index.len(), [0.0; 6]);
        let idx = &self.index;
        self.strength
            .par_chunks_mut(4096)
            .enumerate()
            .for_each(|(c, ch)| {
                for (k, s) in ch.iter_mut().enumerate() {
                    let j = idx[c * 4096 + k];
                    *s = match st {
                        Strengths::Stokeslet(f) => [f[j][0], f[j][1], f[j][2], 0.0, 0.0, 0.0],
                        Strengths::Stresslet(f, n) => {
                            [f[j][0], f[j][1], f[j][2], n[j][0], n[j][1], n[j][2]]
                        }
                    };
                }
            });
    }

    /// As [`Self::for_each_neighbour`], with the sorted entry index instead of the original one.
    #[inline]
    fn for_each_sorted(&self, x: [f64; 3], mut f: impl FnMut(usize, [f64; 3], f64)) {
        let (Some(l), Some(bx)) = (self.layout, self.bx) else {
            return;
        };
        let w = bx.wrap(x);
        let cc: [i64; 3] = std::array::from_fn(|d| {
            ((w[d] / bx.lengths[d] * l.cells[d] as f64) as i64).min(l.cells[d] as i64 - 1)
        });
        let rc2 = self.rc * self.rc;
        let reach = l.reach.map(|r| r as i64);
        let ncell = l.cells.map(|c| c as i64);
        for dx in -reach[0]..=reach[0] {
            let (cx, sx) = wrap_cell(cc[0] + dx, ncell[0]);
            let ox = w[0] + sx * bx.lengths[0];
            for dy in -reach[1]..=reach[1] {
                let (cy, sy) = wrap_cell(cc[1] + dy, ncell[1]);
                let oy = w[1] + sy * bx.lengths[1];
                for dz in -reach[2]..=reach[2] {
                    let (cz, sz) = wrap_cell(cc[2] + dz, ncell[2]);
                    let oz = w[2] + sz * bx.lengths[2];
                    let c = ((cx * ncell[1] + cy) * ncell[2] + cz) as usize;
                    let s0 = self.start[c];
                    for (k, p) in self.pos[s0..self.start[c + 1]].iter().enumerate() {
                        let r = [ox - p[0], oy - p[1], oz - p[2]];
                        let r2 = r[0] * r[0] + r[1] * r[1] + r[2] * r[2];
                        if r2 < rc2 {
                            f(s0 + k, r, r2);
                        }
                    }
                }
            }
        }
    }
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

/// Adds the real-space part at every target to `out` (same order as `targets`), with the self term of
/// the Stokeslet at coincident pairs. `order` is scratch for the target sort, `sorted` scratch output.
pub(crate) fn real_space_sum(
    list: &mut CellList,
    xi: f64,
    strengths: Strengths<'_>,
    targets: &[[f64; 3]],
    order: &mut Vec<(u32, u32)>,
    sorted: &mut Vec<[f64; 3]>,
    out: &mut [[f64; 3]],
) {
    let Some(bx) = list.bx else { return };
    list.load_strengths(strengths);
    let list = &*list;
    let st = &list.strength;
    let thr2 = (COINCIDENT_FRACTION * bx.min_length()).powi(2);
    // sort targets by cell for locality
    order.clear();
    order.extend(
        targets
            .iter()
            .enumerate()
            .map(|(i, x)| (list.cell_of(&bx.wrap(*x)) as u32, i as u32)),
    );
    order.par_sort_unstable();
    sorted.resize(targets.len(), [0.0; 3]);
    let selfc = stokeslet::self_coefficient(xi);
    sorted
        .par_chunks_mut(256)
        .enumerate()
        .for_each(|(ci, chunk)| {
            for (k, o) in chunk.iter_mut().enumerate() {
                let t = order[ci * 256 + k].1 as usize;
                let x = targets[t];
                let mut u = [0.0; 3];
                match strengths {
                    Strengths::Stokeslet(_) => list.for_each_sorted(x, |k, r, r2| {
                        let q = &st[k];
                        let fj = [q[0], q[1], q[2]];
                        if r2 <= thr2 {
                            u[0] += selfc * fj[0];
                            u[1] += selfc * fj[1];
                            u[2] += selfc * fj[2];
                        } else {
                            let v = stokeslet::real_space_apply(r, xi, fj);
                            u[0] += v[0];
                            u[1] += v[1];
                            u[2] += v[2];
                        }
                    }),
                    Strengths::Stresslet(..) => list.for_each_sorted(x, |k, r, r2| {
                        if r2 > thr2 {
                            let q = &st[k];
                            let v = stresslet::real_space_apply(
                                r,
                                xi,
                                [q[0], q[1], q[2]],
                                [q[3], q[4], q[5]],
                            );
                            u[0] += v[0];
                            u[1] += v[1];
                            u[2] += v[2];
                        }
                    }),
                }
                *o = u;
            }
        });
    for (k, &(_, t)) in order.iter().enumerate() {
        let o = &mut out[t as usize];
        let v = sorted[k];
        o[0] += v[0];
        o[1] += v[1];
        o[2] += v[2];
    }
}
