//! The MPI communicator (feature `mpi`, rsmpi 0.8 on Open MPI): `MPI_COMM_WORLD` with the collectives of
//! [`Comm`]. Sums are gather-then-add in rank order (module docs of [`crate::comm`]).

use std::sync::Once;

use mpi::Count;
use mpi::datatype::{Partition, PartitionMut};
use mpi::environment::Universe;
use mpi::topology::{Communicator, SimpleCommunicator};
use mpi::traits::{CommunicatorCollectives, Equivalence, Root};
use rustfft::num_complex::Complex64;

use super::{
    Comm, CommError, RankFailure, Result, check_counts, check_root, max_in_rank_order,
    sum_in_rank_order,
};

/// Exit code of a rank stopped by `MPI_Abort` after a panic or a collective programming error.
pub const ABORT_CODE: i32 = 3;

/// `MPI_COMM_WORLD` of an initialised MPI environment, finalised when dropped.
///
/// MPI is initialised with `MPI_THREAD_SERIALIZED`: rayon threads inside a rank never communicate, but
/// the panic hook may call `MPI_Abort` from a worker thread while the main thread waits for rayon.
pub struct MpiComm {
    world: SimpleCommunicator,
    rank: usize,
    size: usize,
    // Dropped last: finalises MPI.
    _universe: Universe,
}

impl std::fmt::Debug for MpiComm {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "MpiComm(rank {} of {})", self.rank, self.size)
    }
}

static PANIC_HOOK: Once = Once::new();

impl MpiComm {
    /// Initialises MPI (once per process) and returns the world communicator. Installs a panic hook
    /// that prints the panic with the rank and then calls `MPI_Abort`, so that a panic on one rank
    /// stops all ranks instead of leaving them waiting in a collective.
    pub fn init() -> Result<Self> {
        let (universe, _provided) = mpi::initialize_with_threading(mpi::Threading::Serialized)
            .ok_or_else(|| CommError::Init("MPI was already initialised in this process".into()))?;
        let world = universe.world();
        let rank = world.rank() as usize;
        let size = world.size() as usize;
        PANIC_HOOK.call_once(|| {
            let default = std::panic::take_hook();
            std::panic::set_hook(Box::new(move |info| {
                eprintln!("rank {rank} of {size} panicked; aborting all ranks");
                default(info);
                SimpleCommunicator::world().abort(ABORT_CODE);
            }));
        });
        Ok(MpiComm {
            world,
            rank,
            size,
            _universe: universe,
        })
    }

    /// Stops every rank with `MPI_Abort` after printing `msg` on this rank; used when a collective is
    /// called with arguments that cannot be exchanged, since returning would leave the others waiting.
    fn abort_on(&self, e: CommError) -> ! {
        eprintln!(
            "rank {} of {}: {e}; aborting all ranks",
            self.rank, self.size
        );
        self.world.abort(ABORT_CODE)
    }

    fn counts(&self, op: &'static str, counts: &[usize]) -> Vec<Count> {
        counts
            .iter()
            .map(|&c| {
                Count::try_from(c).unwrap_or_else(|_| {
                    self.abort_on(CommError::CountMismatch {
                        op,
                        what: format!(
                            "a block of {c} entries exceeds MPI's count limit {}",
                            Count::MAX
                        ),
                    })
                })
            })
            .collect()
    }

    fn displs(&self, op: &'static str, counts: &[usize]) -> Vec<Count> {
        self.counts(op, &super::displacements(counts))
    }

    fn all_to_all_v<T: Equivalence>(
        &self,
        op: &'static str,
        send: &[T],
        sc: &[usize],
        recv: &mut [T],
        rc: &[usize],
    ) -> Result<()> {
        if let Err(e) = check_counts(op, "send_counts", sc, self.size, send.len())
            .and_then(|_| check_counts(op, "recv_counts", rc, self.size, recv.len()))
        {
            self.abort_on(e)
        }
        let (scn, sd) = (self.counts(op, sc), self.displs(op, sc));
        let (rcn, rd) = (self.counts(op, rc), self.displs(op, rc));
        let sp = Partition::new(send, &scn[..], &sd[..]);
        let mut rp = PartitionMut::new(recv, &rcn[..], &rd[..]);
        self.world.all_to_all_varcount_into(&sp, &mut rp);
        Ok(())
    }

    /// All-gathers `local` (same length on every rank) into `size * local.len()` values, rank after rank.
    fn all_gather(&self, local: &[f64]) -> Vec<f64> {
        let mut all = vec![0.0; local.len() * self.size];
        if !local.is_empty() {
            self.world.all_gather_into(local, &mut all[..]);
        }
        all
    }

    /// All-gathers byte strings of any length, rank after rank.
    fn all_gather_bytes(&self, local: &[u8]) -> Vec<Vec<u8>> {
        let n = Count::try_from(local.len()).unwrap_or(Count::MAX);
        let mut lens = vec![0 as Count; self.size];
        self.world.all_gather_into(&n, &mut lens[..]);
        let lens: Vec<usize> = lens.iter().map(|&l| l as usize).collect();
        let total: usize = lens.iter().sum();
        let mut all = vec![0u8; total];
        let counts = self.counts("agree", &lens);
        let displs = self.displs("agree", &lens);
        let mut rp = PartitionMut::new(&mut all[..], &counts[..], &displs[..]);
        self.world
            .all_gather_varcount_into(&local[..n as usize], &mut rp);
        let mut out = Vec::with_capacity(self.size);
        let mut at = 0;
        for l in lens {
            out.push(all[at..at + l].to_vec());
            at += l;
        }
        out
    }
}

impl Comm for MpiComm {
    fn rank(&self) -> usize {
        self.rank
    }

    fn size(&self) -> usize {
        self.size
    }

    fn barrier(&self) {
        self.world.barrier();
    }

    fn all_reduce_sum(&self, buf: &mut [f64]) {
        let all = self.all_gather(buf);
        sum_in_rank_order(&all, buf);
    }

    fn all_reduce_max(&self, buf: &mut [f64]) {
        let all = self.all_gather(buf);
        max_in_rank_order(&all, buf);
    }

    fn all_to_all_v_f64(
        &self,
        send: &[f64],
        sc: &[usize],
        recv: &mut [f64],
        rc: &[usize],
    ) -> Result<()> {
        self.all_to_all_v("all_to_all_v_f64", send, sc, recv, rc)
    }

    fn all_to_all_v_c64(
        &self,
        send: &[Complex64],
        sc: &[usize],
        recv: &mut [Complex64],
        rc: &[usize],
    ) -> Result<()> {
        self.all_to_all_v("all_to_all_v_c64", send, sc, recv, rc)
    }

    fn broadcast_f64(&self, root: usize, buf: &mut [f64]) -> Result<()> {
        if let Err(e) = check_root("broadcast_f64", root, self.size) {
            self.abort_on(e)
        }
        if !buf.is_empty() {
            self.world.process_at_rank(root as i32).broadcast_into(buf);
        }
        Ok(())
    }

    fn broadcast_bytes(&self, root: usize, buf: &mut Vec<u8>) -> Result<()> {
        if let Err(e) = check_root("broadcast_bytes", root, self.size) {
            self.abort_on(e)
        }
        let p = self.world.process_at_rank(root as i32);
        let mut n = buf.len() as u64;
        p.broadcast_into(&mut n);
        buf.resize(n as usize, 0);
        if n > 0 {
            p.broadcast_into(&mut buf[..]);
        }
        Ok(())
    }

    fn gather_f64(&self, local: &[f64]) -> Result<Option<Vec<Vec<f64>>>> {
        let root = self.world.process_at_rank(0);
        let n = self.counts("gather_f64", &[local.len()])[0];
        if self.rank != 0 {
            root.gather_into(&n);
            root.gather_varcount_into(local);
            return Ok(None);
        }
        let mut lens = vec![0 as Count; self.size];
        root.gather_into_root(&n, &mut lens[..]);
        let lens: Vec<usize> = lens.iter().map(|&l| l as usize).collect();
        let mut all = vec![0.0; lens.iter().sum()];
        let counts = self.counts("gather_f64", &lens);
        let displs = self.displs("gather_f64", &lens);
        let mut rp = PartitionMut::new(&mut all[..], &counts[..], &displs[..]);
        root.gather_varcount_into_root(local, &mut rp);
        let mut out = Vec::with_capacity(self.size);
        let mut at = 0;
        for l in lens {
            out.push(all[at..at + l].to_vec());
            at += l;
        }
        Ok(Some(out))
    }

    fn agree(&self, local: std::result::Result<(), String>) -> Result<()> {
        // One all-gather of a flag per rank; the messages move only when something failed.
        let flag = [if local.is_err() { 1.0 } else { 0.0 }];
        let flags = self.all_gather(&flag);
        if flags.iter().all(|&f| f == 0.0) {
            return Ok(());
        }
        let mine = match &local {
            Ok(()) => Vec::new(),
            Err(m) if m.is_empty() => b"(no message)".to_vec(),
            Err(m) => m.as_bytes().to_vec(),
        };
        let all = self.all_gather_bytes(&mine);
        let failures = all
            .into_iter()
            .enumerate()
            .filter(|(r, _)| flags[*r] != 0.0)
            .map(|(rank, m)| RankFailure {
                rank,
                message: String::from_utf8_lossy(&m).into_owned(),
            })
            .collect();
        Err(CommError::RanksFailed {
            failures,
            size: self.size,
            this_rank: self.rank,
        })
    }
}
