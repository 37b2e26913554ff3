//! Communication between ranks: the [`Comm`] trait, used by everything that reduces or exchanges data,
//! with a serial implementation ([`SerialComm`], no MPI code at all) and an MPI one (`MpiComm`, behind
//! feature `mpi`, on rsmpi).
//!
//! ## Collectives and hangs
//!
//! Every method is a collective: all ranks of the communicator call it, in the same order, with
//! arguments that agree (the same buffer length for reductions and broadcasts, matching counts for
//! all-to-all). A rank that returns early from a sequence of collectives leaves the others waiting
//! forever. So a fallible *local* step (reading a file, checking inputs for NaN, a failed solve) is
//! followed by [`Comm::agree`] before the next collective: every rank hands in its own outcome and every
//! rank gets back the same answer, an error naming each failed rank and its message if any rank failed.
//! All ranks then stop together, and rank 0 prints the one message ([`CommError::is_reporter`]).
//! A panic on any rank aborts all ranks (`MpiComm` installs a panic hook that calls `MPI_Abort`), because
//! a panicking rank can no longer take part in collectives.
//!
//! Count checks inside the methods ([`CommError::CountMismatch`]) are local: they catch a caller's
//! programming error before any data moves, but the other ranks are then inside the collective. Callers
//! compute counts from shared decompositions (as [`crate::dist`] does) so that they agree by construction,
//! and `MpiComm` aborts all ranks on such an error rather than hang.
//!
//! ## Deterministic reductions
//!
//! [`Comm::all_reduce_sum`] is bit-identical for the same rank count, on every rank, by construction:
//! each rank's vector is all-gathered (pure data movement) and every rank adds the contributions in rank
//! order `((v_0 + v_1) + v_2) + ...`. `MPI_Allreduce` is not used for sums: the MPI standard only
//! recommends (MPI-4.0 section 6.9.1, "advice to implementors") that a reduction give the same result for
//! the same arguments in the same order; Open MPI's `tuned` and `han` components choose the reduction
//! tree from message size, rank count and the node layout, so the same rank count on a different mapping
//! may round differently. Gather-then-sum costs `size` times the vector per rank, which is nothing for the
//! short vectors it is meant for (GMRES inner products, norms, energies) and is documented as the price
//! of determinism. [`Comm::all_reduce_max`] is exact in any order; it uses the same path so that a NaN
//! on any rank propagates to all (MPI leaves `MPI_MAX` of a NaN unspecified).

mod serial;

#[cfg(feature = "mpi")]
mod mpi_comm;

#[cfg(feature = "mpi")]
pub use mpi_comm::{ABORT_CODE, MpiComm};
pub use serial::SerialComm;

use rustfft::num_complex::Complex64;
use thiserror::Error;

/// One rank's failure, as agreed by all ranks in [`Comm::agree`].
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RankFailure {
    /// The rank that failed.
    pub rank: usize,
    /// Its message.
    pub message: String,
}

/// An error of the communication layer.
#[derive(Debug, Error, Clone, PartialEq, Eq)]
pub enum CommError {
    /// One or more ranks reported a failure to [`Comm::agree`]; every rank gets the same list, in rank
    /// order.
    #[error("{}", describe_failures(.failures, *.size))]
    RanksFailed {
        /// The failures, in rank order (never empty).
        failures: Vec<RankFailure>,
        /// The number of ranks of the communicator.
        size: usize,
        /// The rank that holds this error.
        this_rank: usize,
    },
    /// The counts given to a collective do not fit its buffers or the communicator.
    #[error("collective `{op}`: {what}")]
    CountMismatch {
        /// The collective's name.
        op: &'static str,
        /// What does not match, with the values.
        what: String,
    },
    /// A rank index is outside `0..size`.
    #[error("collective `{op}`: root rank {root} is outside 0..{size}")]
    BadRoot {
        /// The collective's name.
        op: &'static str,
        /// The root given.
        root: usize,
        /// The communicator's size.
        size: usize,
    },
    /// The MPI environment could not be set up.
    #[error("MPI initialisation failed: {0}")]
    Init(String),
}

impl CommError {
    /// Whether this rank should print the error: true on rank 0 for [`CommError::RanksFailed`] (so that a
    /// failure is reported once, not once per rank), and true for every local error.
    pub fn is_reporter(&self) -> bool {
        match self {
            CommError::RanksFailed { this_rank, .. } => *this_rank == 0,
            _ => true,
        }
    }
}

/// One line per distinct message, naming the ranks that reported it (identical messages from many ranks,
/// such as a bad command line, are reported once).
fn describe_failures(failures: &[RankFailure], size: usize) -> String {
    let mut groups: Vec<(&str, Vec<usize>)> = Vec::new();
    for f in failures {
        match groups.iter_mut().find(|(m, _)| *m == f.message) {
            Some((_, ranks)) => ranks.push(f.rank),
            None => groups.push((&f.message, vec![f.rank])),
        }
    }
    let who = |ranks: &[usize]| match ranks {
        [r] => format!("rank {r} of {size}"),
        _ if ranks.len() == size => format!("all {size} ranks"),
        _ => {
            let list: Vec<String> = ranks.iter().map(|r| r.to_string()).collect();
            format!("ranks {} of {size}", list.join(", "))
        }
    };
    match groups.as_slice() {
        [(m, ranks)] => format!("{} failed: {m}", who(ranks)),
        _ => {
            let mut s = format!("{} of {size} ranks failed:", failures.len());
            for (m, ranks) in &groups {
                s.push_str(&format!("\n  {}: {m}", who(ranks)));
            }
            s
        }
    }
}

/// Result alias of the communication layer.
pub type Result<T> = std::result::Result<T, CommError>;

/// A communicator: the ranks that take part in a distributed computation, and the collectives between
/// them (module docs for the rules that keep them from hanging).
///
/// The trait is object safe, so code can hold a `&dyn Comm`. Its methods are called from one thread per
/// rank (the thread that created the communicator); rayon threads inside a rank compute but do not
/// communicate.
pub trait Comm {
    /// This rank's index, in `0..size()`.
    fn rank(&self) -> usize;

    /// The number of ranks.
    fn size(&self) -> usize;

    /// Waits until every rank has called it.
    fn barrier(&self);

    /// Replaces `buf` on every rank by the element-wise sum over ranks, added in rank order
    /// (bit-identical for the same rank count; module docs). All ranks pass the same length.
    fn all_reduce_sum(&self, buf: &mut [f64]);

    /// Replaces `buf` on every rank by the element-wise maximum over ranks; a NaN on any rank gives NaN.
    /// All ranks pass the same length.
    fn all_reduce_max(&self, buf: &mut [f64]);

    /// Personalised all-to-all exchange of `f64` (`MPI_Alltoallv`): this rank sends
    /// `send[sdispl_r..sdispl_r + send_counts[r]]` to rank `r` and receives rank `r`'s block into
    /// `recv[rdispl_r..rdispl_r + recv_counts[r]]`, where the displacements are the running sums of the
    /// counts (blocks are packed in rank order). `send_counts[r]` here must equal `recv_counts[this]`
    /// on rank `r`.
    fn all_to_all_v_f64(
        &self,
        send: &[f64],
        send_counts: &[usize],
        recv: &mut [f64],
        recv_counts: &[usize],
    ) -> Result<()>;

    /// [`Comm::all_to_all_v_f64`] for complex numbers (the FFT transposes).
    fn all_to_all_v_c64(
        &self,
        send: &[Complex64],
        send_counts: &[usize],
        recv: &mut [Complex64],
        recv_counts: &[usize],
    ) -> Result<()>;

    /// Copies `buf` of rank `root` into `buf` on every rank. All ranks pass the same length.
    fn broadcast_f64(&self, root: usize, buf: &mut [f64]) -> Result<()>;

    /// Copies the bytes of rank `root` (for example a scene file's text) into `buf` on every rank; the
    /// other ranks' `buf` may have any length and is resized.
    fn broadcast_bytes(&self, root: usize, buf: &mut Vec<u8>) -> Result<()>;

    /// Gathers every rank's `local` (lengths may differ) to rank 0: `Some(v)` there, with `v[r]` rank
    /// `r`'s data, and `None` on the other ranks.
    fn gather_f64(&self, local: &[f64]) -> Result<Option<Vec<Vec<f64>>>>;

    /// The collective "did any rank fail?": every rank hands in its own outcome, and every rank returns
    /// `Ok(())` if all succeeded, or the same [`CommError::RanksFailed`] listing each failed rank's
    /// message. Call it after every fallible local step that precedes a collective.
    fn agree(&self, local: std::result::Result<(), String>) -> Result<()>;
}

/// Offsets (running sums) of `counts`, as used for packed all-to-all blocks.
pub fn displacements(counts: &[usize]) -> Vec<usize> {
    let mut d = Vec::with_capacity(counts.len());
    let mut acc = 0;
    for &c in counts {
        d.push(acc);
        acc += c;
    }
    d
}

/// Checks that `counts` has one entry per rank and that they sum to `len`.
pub(crate) fn check_counts(
    op: &'static str,
    which: &str,
    counts: &[usize],
    size: usize,
    len: usize,
) -> Result<()> {
    if counts.len() != size {
        return Err(CommError::CountMismatch {
            op,
            what: format!(
                "{which} has {} entries, the communicator has {size} ranks",
                counts.len()
            ),
        });
    }
    let total: usize = counts.iter().sum();
    if total != len {
        return Err(CommError::CountMismatch {
            op,
            what: format!("{which} sum to {total}, but the buffer holds {len}"),
        });
    }
    Ok(())
}

/// Checks that `root` is a rank of a communicator of `size` ranks.
pub(crate) fn check_root(op: &'static str, root: usize, size: usize) -> Result<()> {
    if root < size {
        Ok(())
    } else {
        Err(CommError::BadRoot { op, root, size })
    }
}

/// Element-wise sum of `size` contributions stored rank after rank in `all` (`all.len() = size n`), added
/// in rank order into `out` (length `n`).
#[cfg(any(feature = "mpi", test))]
pub(crate) fn sum_in_rank_order(all: &[f64], out: &mut [f64]) {
    let n = out.len();
    if n == 0 {
        return;
    }
    let mut parts = all.chunks_exact(n);
    if let Some(first) = parts.next() {
        out.copy_from_slice(first);
    }
    for p in parts {
        for (o, v) in out.iter_mut().zip(p) {
            *o += v;
        }
    }
}

/// Element-wise NaN-propagating maximum of the contributions stored rank after rank in `all`.
#[cfg(any(feature = "mpi", test))]
pub(crate) fn max_in_rank_order(all: &[f64], out: &mut [f64]) {
    let n = out.len();
    if n == 0 {
        return;
    }
    let mut parts = all.chunks_exact(n);
    if let Some(first) = parts.next() {
        out.copy_from_slice(first);
    }
    for p in parts {
        for (o, &v) in out.iter_mut().zip(p) {
            if v.is_nan() || *o < v {
                *o = v;
            }
            // once NaN, stays NaN: `NaN < v` is false and v is not NaN
        }
    }
}
