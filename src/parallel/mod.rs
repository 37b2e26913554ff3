//! The distributed solver: the boundary integral system of eq. (3.5) over the ranks of a
//! [`hemobim_fmm::comm::Comm`] (DESIGN.md sections 2 and 4; issue 7).
//!
//! ## What each rank holds
//!
//! - **Ownership** ([`Ownership`]): the objects of the solver's numbering (the scene's objects, then the
//!   walls) in contiguous blocks balanced by vertex count. A wall is owned whole by one rank: its
//!   first-kind rows are preconditioned by the dense LU of its own single-layer self block
//!   ([`crate::bim::system::System::preconditioner`]), which needs the whole wall on one rank; a wall split
//!   by faces would need a distributed LU or a weaker preconditioner.
//! - **Replicated**: the vertex positions of every object (the near-field geometry needs its neighbours'
//!   triangles, and the time integrator advances the replicated state identically on every rank), the
//!   [`crate::bim::Geometry`], the scene's tractions and prescribed velocities.
//! - **Distributed**: the fast sums ([`DistFast`]): each rank feeds only the quadrature-point sources of
//!   its owned triangles and its owned target vertices to [`hemobim_fmm::dist::DistEwaldPlan`], and
//!   assembles and applies the near-field correction rows of its owned targets only. The GMRES unknowns and
//!   the Krylov basis ([`gmres`]) are over the owned unknowns only.
//!
//! ## Communication per operator apply
//!
//! The owned part of the density is all-gathered (`24 N_owned (size - 1)` bytes sent per rank), because
//! the correction rows and the zero-mode term of eq. (3.5) read the density of other ranks' vertices; then
//! the distributed Ewald sums exchange what [`hemobim_fmm::dist::CommVolume`] counts. Each GMRES inner
//! product is one all-gather of the owned objects' partial sums (`8 n_owned_objects (size - 1)` bytes sent).
//!
//! ## Determinism
//!
//! Every inner product is a sum of per-object partial sums (each computed on its owner in vertex order)
//! added in global object order on every rank, so the GMRES arithmetic does not depend on the partition;
//! what is left is the round-off of the distributed Ewald sums (relative ~1e-15, module docs of
//! [`hemobim_fmm::dist`]). The same rank and thread counts give bit-identical results.
//!
//! ## Failures
//!
//! Every fallible local step (validation, a refused input, a failed solve) is followed by
//! [`hemobim_fmm::comm::Comm::agree`], so a failure on one rank stops every rank with the same
//! [`ParallelError`] naming the rank; rank 0 prints it.

pub mod gmres;
pub mod layers;
pub mod ownership;
pub mod solve;

pub use layers::DistFast;
pub use ownership::Ownership;
pub use solve::DistSolver;

use hemobim_fmm::comm::{Comm, CommError};
use hemobim_fmm::dist::DistError;
use thiserror::Error;

use crate::bim::BimError;

/// An error of the distributed solver.
#[derive(Debug, Error)]
pub enum ParallelError {
    /// The boundary integral layer refused the scene or failed (the same on every rank).
    #[error(transparent)]
    Bim(#[from] BimError),
    /// The distributed fast layer failed (agreed by all ranks).
    #[error("distributed fast layer: {0}")]
    Dist(#[from] DistError),
    /// A collective failed, or a local step failed on some rank (the message names the rank).
    #[error(transparent)]
    Comm(#[from] CommError),
    /// A scene or option that the distributed solver does not take.
    #[error("{field} = {value}: {allowed}")]
    Invalid {
        /// The field or parameter.
        field: &'static str,
        /// Its value.
        value: String,
        /// What is allowed.
        allowed: String,
    },
}

impl ParallelError {
    /// Whether this rank should print the error: a failure agreed by all ranks is printed by rank 0 only.
    pub fn is_reporter(&self) -> bool {
        match self {
            ParallelError::Comm(e) => e.is_reporter(),
            ParallelError::Dist(DistError::Comm(e)) => e.is_reporter(),
            _ => true,
        }
    }
}

/// Result alias of the distributed solver.
pub type Result<T> = std::result::Result<T, ParallelError>;

/// Runs a fallible local step and agrees on its outcome with every rank: `Ok` on every rank if it
/// succeeded everywhere, otherwise the same error (naming each failed rank) on every rank.
pub fn agreed<T, E: std::fmt::Display>(
    comm: &dyn Comm,
    local: std::result::Result<T, E>,
) -> Result<T> {
    let outcome = local.as_ref().map(|_| ()).map_err(|e| e.to_string());
    comm.agree(outcome)?;
    // Every rank succeeded, so `local` is `Ok`; the `map_err` arm is unreachable but not a panic.
    local.map_err(|e| ParallelError::Invalid {
        field: "local step",
        value: e.to_string(),
        allowed: "agreed as successful by every rank".into(),
    })
}

/// All-gathers each rank's block of a vector split by vertex ownership: `owned` is this rank's block
/// (`3` values per owned vertex), the result the whole vector in global order on every rank. Pure data
/// movement (an all-to-all-v), so the result is exact.
pub fn all_gather_vertices(
    comm: &dyn Comm,
    ownership: &Ownership,
    owned: &[[f64; 3]],
    out: &mut [[f64; 3]],
) -> Result<()> {
    let size = comm.size();
    let rank = comm.rank();
    let mine = 3 * ownership.vertices(rank).len();
    if owned.len() * 3 != mine || out.len() != ownership.n_vertices() {
        return Err(ParallelError::Invalid {
            field: "all_gather_vertices lengths",
            value: format!(
                "owned {} (expected {}), out {} (expected {})",
                owned.len(),
                mine / 3,
                out.len(),
                ownership.n_vertices()
            ),
            allowed: "this rank's owned vertices and all vertices".into(),
        });
    }
    if size == 1 {
        out.copy_from_slice(owned);
        return Ok(());
    }
    let flat = owned.as_flattened();
    let mut send = Vec::with_capacity(mine * size);
    for _ in 0..size {
        send.extend_from_slice(flat);
    }
    let send_counts = vec![mine; size];
    let recv_counts: Vec<usize> = (0..size).map(|r| 3 * ownership.vertices(r).len()).collect();
    comm.all_to_all_v_f64(&send, &send_counts, out.as_flattened_mut(), &recv_counts)?;
    Ok(())
}

/// All-gathers per-object payloads: object `k` has `sizes[k]` values (the same `sizes` on every rank);
/// `owned` holds this rank's objects' payloads ([`Ownership::objects`]) concatenated in object order, and
/// the result is every object's payload concatenated in global object order, on every rank. Pure data
/// movement (an all-to-all-v), so the result is exact and does not depend on the partition. Used to share
/// the force laws' results, which each object's owner computes (issue 7).
pub fn all_gather_objects(
    comm: &dyn Comm,
    ownership: &Ownership,
    sizes: &[usize],
    owned: &[f64],
) -> Result<Vec<f64>> {
    let size = comm.size();
    let per_rank: Vec<usize> = (0..size)
        .map(|r| ownership.objects(r).map(|k| sizes[k]).sum())
        .collect();
    let mine = per_rank[comm.rank()];
    if sizes.len() != ownership.n_objects() || owned.len() != mine {
        return Err(ParallelError::Invalid {
            field: "all_gather_objects lengths",
            value: format!(
                "{} sizes (expected {}), owned payload {} (expected {mine})",
                sizes.len(),
                ownership.n_objects(),
                owned.len()
            ),
            allowed: "one size per object and this rank's objects' payloads".into(),
        });
    }
    if size == 1 {
        return Ok(owned.to_vec());
    }
    let mut send = Vec::with_capacity(mine * size);
    for _ in 0..size {
        send.extend_from_slice(owned);
    }
    let mut out = vec![0.0; per_rank.iter().sum()];
    comm.all_to_all_v_f64(&send, &vec![mine; size], &mut out, &per_rank)?;
    Ok(out)
}
