//! The ghost-plane exchange of the spreading grid between x-slabs.
//!
//! Rank `s` spreads onto its local planes ([`super::slab_grid::SlabGeometry`]); the planes outside its own
//! slab are ghost planes, each the global plane `(x0_s - off + l) mod M1` owned by some rank `d` (possibly
//! `s` itself when the grid wraps around a thin slab). After spreading, every ghost plane is sent to its
//! owner, which adds it to its slab (the fold, [`PlaneHalo::fold`]); after the inverse FFT the owner sends
//! the plane's values back (the unfold, [`PlaneHalo::unfold`]). Both sides derive the lists from the
//! shared slab partition, so the counts agree by construction, and the received planes are added in rank
//! order, then plane order, so the fold is the same for the same rank count.

use super::SlabPartition;
use super::slab_grid::{SlabGeometry, add_main_in, copy_main_in, copy_main_out};
use crate::comm::Comm;
use crate::dist::Result;
use crate::periodic_box::PeriodicBox;

/// The ghost planes a rank sends and receives (module docs).
#[derive(Clone, Debug)]
pub(crate) struct PlaneHalo {
    /// This rank's ghost planes as `(local plane, owner)`, grouped by owner in rank order.
    send: Vec<(usize, usize)>,
    /// Planes (per plane: values of one component) sent to each rank.
    send_planes: Vec<usize>,
    /// The planes received, as owned-plane indices `x - x0`, grouped by sender in rank order.
    recv: Vec<usize>,
    /// Planes received from each rank.
    recv_planes: Vec<usize>,
    /// Values of one main `M2 x M3` plane.
    plane_len: usize,
    sbuf: Vec<f64>,
    rbuf: Vec<f64>,
}

/// The ghost planes `(local plane, global plane)` of a slab.
fn ghosts(g: &SlabGeometry) -> impl Iterator<Item = (usize, usize)> + '_ {
    (0..g.nl)
        .filter(|&l| !g.is_main(l))
        .map(|l| (l, g.global_plane(l)))
}

impl PlaneHalo {
    /// The exchange lists of rank `rank` of `size` for the partition `xs` of the x-planes.
    pub fn new(bx: &PeriodicBox, m: [usize; 3], p: usize, xs: &SlabPartition, rank: usize) -> Self {
        let size = xs.parts();
        let geo = |r: usize| SlabGeometry::new(bx, m, p, xs.start(r), xs.len(r));
        let me = geo(rank);
        let mut send: Vec<(usize, usize)> = ghosts(&me).map(|(l, x)| (l, xs.owner(x))).collect();
        // stable: plane order within each owner
        send.sort_by_key(|&(_, d)| d);
        let mut send_planes = vec![0; size];
        for &(_, d) in &send {
            send_planes[d] += 1;
        }
        let mut recv = Vec::new();
        let mut recv_planes = vec![0; size];
        let own = xs.range(rank);
        for (s, count) in recv_planes.iter_mut().enumerate() {
            for (_, x) in ghosts(&geo(s)) {
                if own.contains(&x) {
                    recv.push(x - own.start);
                    *count += 1;
                }
            }
        }
        PlaneHalo {
            send,
            send_planes,
            recv,
            recv_planes,
            plane_len: m[1] * m[2],
            sbuf: Vec::new(),
            rbuf: Vec::new(),
        }
    }

    /// Bytes this rank sends to other ranks in one fold (or receives in one unfold) of `ncomp`
    /// components; planes sent to itself are not counted.
    pub fn bytes_sent_fold(&self, rank: usize, ncomp: usize) -> usize {
        let total: usize = self.send_planes.iter().sum();
        8 * ncomp * self.plane_len * (total - self.send_planes[rank])
    }

    /// Bytes this rank sends to other ranks in one unfold of `ncomp` components.
    pub fn bytes_sent_unfold(&self, rank: usize, ncomp: usize) -> usize {
        let total: usize = self.recv_planes.iter().sum();
        8 * ncomp * self.plane_len * (total - self.recv_planes[rank])
    }

    /// The fold (a collective), in place on the y-z-folded local grid `grid` (`[c][l][y][z]`, `ncomp`
    /// components): the main region of every ghost plane goes to the plane's owner, which adds it to
    /// the main region of its own plane, so that the owned planes hold every contribution that any
    /// rank spread onto them.
    pub fn fold<C: Comm + ?Sized>(
        &mut self,
        comm: &C,
        g: &SlabGeometry,
        grid: &mut [f64],
        ncomp: usize,
    ) -> Result<()> {
        let (pl, plane) = (self.plane_len, g.plane());
        self.sbuf.resize(self.send.len() * ncomp * pl, 0.0);
        for (k, &(l, _)) in self.send.iter().enumerate() {
            for c in 0..ncomp {
                let src = &grid[(c * g.nl + l) * plane..(c * g.nl + l + 1) * plane];
                let o = (k * ncomp + c) * pl;
                copy_main_out(g, src, &mut self.sbuf[o..o + pl]);
            }
        }
        self.rbuf.resize(self.recv.len() * ncomp * pl, 0.0);
        let sc: Vec<usize> = self.send_planes.iter().map(|n| n * ncomp * pl).collect();
        let rc: Vec<usize> = self.recv_planes.iter().map(|n| n * ncomp * pl).collect();
        comm.all_to_all_v_f64(&self.sbuf, &sc, &mut self.rbuf, &rc)?;
        for (k, &x) in self.recv.iter().enumerate() {
            let l = x + g.off;
            for c in 0..ncomp {
                let src = &self.rbuf[(k * ncomp + c) * pl..(k * ncomp + c + 1) * pl];
                let dst = &mut grid[(c * g.nl + l) * plane..(c * g.nl + l + 1) * plane];
                add_main_in(g, src, dst);
            }
        }
        Ok(())
    }

    /// The unfold (a collective), in place on the local grid `grid` (`[c][l][y][z]`, `ncomp`
    /// components) whose owned planes hold the inverse transforms in their main regions: writes the
    /// main region of every ghost plane from its owner's plane; the y-z padding is left to
    /// [`super::slab_grid::unfold_yz`].
    pub fn unfold<C: Comm + ?Sized>(
        &mut self,
        comm: &C,
        g: &SlabGeometry,
        grid: &mut [f64],
        ncomp: usize,
    ) -> Result<()> {
        let (pl, plane) = (self.plane_len, g.plane());
        // the reverse of the fold: send what was received, receive what was sent
        self.rbuf.resize(self.recv.len() * ncomp * pl, 0.0);
        for (k, &x) in self.recv.iter().enumerate() {
            let l = x + g.off;
            for c in 0..ncomp {
                let o = (k * ncomp + c) * pl;
                let src = &grid[(c * g.nl + l) * plane..(c * g.nl + l + 1) * plane];
                copy_main_out(g, src, &mut self.rbuf[o..o + pl]);
            }
        }
        self.sbuf.resize(self.send.len() * ncomp * pl, 0.0);
        let sc: Vec<usize> = self.recv_planes.iter().map(|n| n * ncomp * pl).collect();
        let rc: Vec<usize> = self.send_planes.iter().map(|n| n * ncomp * pl).collect();
        comm.all_to_all_v_f64(&self.rbuf, &sc, &mut self.sbuf, &rc)?;
        for (k, &(l, _)) in self.send.iter().enumerate() {
            for c in 0..ncomp {
                let src = &self.sbuf[(k * ncomp + c) * pl..(k * ncomp + c + 1) * pl];
                let dst = &mut grid[(c * g.nl + l) * plane..(c * g.nl + l + 1) * plane];
                copy_main_in(g, src, dst);
            }
        }
        Ok(())
    }
}
