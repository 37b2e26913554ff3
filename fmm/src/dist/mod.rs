//! Distributed pieces of the fast layer, over any [`crate::comm::Comm`]: the slab decomposition of the
//! grid ([`SlabPartition`]) and the slab-decomposed real-to-complex 3-D FFT ([`DistFft3d`]), the
//! multi-rank sibling of the single-node [`crate::ewald::fft3d::Fft3d`].
//!
//! Every public operation is a collective and agrees on its local input checks before it communicates
//! ([`crate::comm`] module docs), so that bad input on one rank stops every rank with the same error.

mod fft3d;
mod slabs;

pub use fft3d::{DistFft3d, FftTimings};
pub use slabs::SlabPartition;

use thiserror::Error;

use crate::comm::CommError;

/// An error of the distributed fast layer.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum DistError {
    /// A grid size is not allowed.
    #[error(
        "invalid grid size `m` = {m:?}: every dimension must be at least 1 and the grid at most {max} points"
    )]
    InvalidGrid {
        /// The grid size given.
        m: [usize; 3],
        /// The largest number of grid points allowed.
        max: usize,
    },
    /// A buffer does not have the length of this rank's part of the grid.
    #[error("length mismatch: `{name}` has {got} entries, this rank's part needs {expected}")]
    LengthMismatch {
        /// The buffer's name.
        name: &'static str,
        /// Its length.
        got: usize,
        /// The required length.
        expected: usize,
    },
    /// A buffer holds a NaN or an infinite value.
    #[error("`{name}` is not finite at global grid index {index:?}: {value}")]
    NonFinite {
        /// The buffer's name.
        name: &'static str,
        /// The global index of the entry: `[x, y, z]` for the real grid, `[x, y, kz]` for the spectrum.
        index: [usize; 3],
        /// Its value, formatted.
        value: String,
    },
    /// A collective failed, or some rank's local check failed (the message names the rank).
    #[error(transparent)]
    Comm(#[from] CommError),
}

/// Result alias of the distributed fast layer.
pub type Result<T> = std::result::Result<T, DistError>;
