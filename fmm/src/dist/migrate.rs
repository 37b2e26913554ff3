//! Moving point records between ranks: every item goes to one destination rank, packed in rank order
//! (and, within a destination, in item order), by one all-to-all of counts and one all-to-all-v of the
//! records; the reverse trip brings per-item results back into the items' original order.

use crate::comm::Comm;
use crate::dist::Result;

/// The routing of one set of items (module docs).
#[derive(Clone, Debug, Default)]
pub(crate) struct Migration {
    /// Item indices grouped by destination, item order within each destination.
    order: Vec<u32>,
    /// Items sent to each rank.
    send: Vec<usize>,
    /// Items received from each rank.
    recv: Vec<usize>,
    rank: usize,
    sbuf: Vec<f64>,
}

impl Migration {
    /// Routes items to the ranks `dest` (a collective: exchanges the counts).
    pub fn plan<C: Comm + ?Sized>(comm: &C, dest: &[usize]) -> Result<Self> {
        let size = comm.size();
        let mut send = vec![0usize; size];
        for &d in dest {
            send[d] += 1;
        }
        let mut at = crate::comm::displacements(&send);
        let mut order = vec![0u32; dest.len()];
        for (i, &d) in dest.iter().enumerate() {
            order[at[d]] = i as u32;
            at[d] += 1;
        }
        // counts travel as f64 (exact below 2^53)
        let sc: Vec<f64> = send.iter().map(|&c| c as f64).collect();
        let mut rc = vec![0.0; size];
        let ones = vec![1; size];
        comm.all_to_all_v_f64(&sc, &ones, &mut rc, &ones)?;
        Ok(Migration {
            order,
            send,
            recv: rc.iter().map(|&c| c as usize).collect(),
            rank: comm.rank(),
            sbuf: Vec::new(),
        })
    }

    /// Number of items this rank receives.
    pub fn n_recv(&self) -> usize {
        self.recv.iter().sum()
    }

    /// Sends `width` values per item, written by `pack(item, record)`, into `recv` (the received items
    /// in source-rank order, `width` values each). Returns the bytes sent to other ranks.
    pub fn forward<C: Comm + ?Sized>(
        &mut self,
        comm: &C,
        width: usize,
        pack: impl Fn(usize, &mut [f64]),
        recv: &mut Vec<f64>,
    ) -> Result<usize> {
        self.sbuf.resize(self.order.len() * width, 0.0);
        for (rec, &i) in self.sbuf.chunks_exact_mut(width.max(1)).zip(&self.order) {
            pack(i as usize, rec);
        }
        recv.resize(self.n_recv() * width, 0.0);
        let sc: Vec<usize> = self.send.iter().map(|c| c * width).collect();
        let rc: Vec<usize> = self.recv.iter().map(|c| c * width).collect();
        comm.all_to_all_v_f64(&self.sbuf, &sc, recv, &rc)?;
        Ok(8 * (sc.iter().sum::<usize>() - sc[self.rank]))
    }

    /// The reverse trip: `data` holds `width` values per received item (in the order of
    /// [`Migration::forward`]); `unpack(item, record)` is called for every original item. Returns the bytes
    /// sent to other ranks.
    pub fn backward<C: Comm + ?Sized>(
        &mut self,
        comm: &C,
        width: usize,
        data: &[f64],
        mut unpack: impl FnMut(usize, &[f64]),
    ) -> Result<usize> {
        self.sbuf.resize(self.order.len() * width, 0.0);
        let sc: Vec<usize> = self.recv.iter().map(|c| c * width).collect();
        let rc: Vec<usize> = self.send.iter().map(|c| c * width).collect();
        comm.all_to_all_v_f64(data, &sc, &mut self.sbuf, &rc)?;
        for (rec, &i) in self.sbuf.chunks_exact(width.max(1)).zip(&self.order) {
            unpack(i as usize, rec);
        }
        Ok(8 * (sc.iter().sum::<usize>() - sc[self.rank]))
    }
}
