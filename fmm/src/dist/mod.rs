//! Distributed pieces of the fast layer, over any [`crate::comm::Comm`]: the slab decomposition of the
//! grid ([`SlabPartition`]), the slab-decomposed real-to-complex 3-D FFT ([`DistFft3d`]), the
//! multi-rank sibling of the single-node [`crate::ewald::fft3d::Fft3d`], and the distributed spectral
//! Ewald sum ([`DistEwaldPlan`]), the sibling of [`crate::ewald::EwaldPlan`].
//!
//! Every public operation is a collective and agrees on its local input checks before it communicates
//! ([`crate::comm`] module docs), so that bad input on one rank stops every rank with the same error.

mod clock;
mod ewald;
mod fft3d;
mod halo;
mod migrate;
mod slab_cells;
mod slab_grid;
mod slab_kspace;
mod slabs;

pub use clock::process_cpu_seconds;
pub use ewald::{CommVolume, DistEwaldPlan, DistTimings, gather_to_root};
pub use fft3d::{DistFft3d, FftTimings};
pub use slabs::SlabPartition;

use thiserror::Error;

use crate::comm::CommError;
use crate::error::FmmError;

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
    /// A point array holds a NaN or an infinite value.
    #[error("`{name}` is not finite at point {index}: {value:?}")]
    NonFinitePoint {
        /// The array's name.
        name: &'static str,
        /// The index of the point in this rank's array.
        index: usize,
        /// The point.
        value: [f64; 3],
    },
    /// More points on one rank than the 32-bit point indices of the plan hold.
    #[error("{n} points on one rank; at most {} are allowed", u32::MAX)]
    TooManyPoints {
        /// The number of points given.
        n: usize,
    },
    /// The ranks called a collective with arguments that do not agree.
    #[error("inconsistent arguments across ranks: {0}")]
    Inconsistent(String),
    /// The parameter selection or the single-node layer refused the input.
    #[error(transparent)]
    Fmm(#[from] FmmError),
    /// A collective failed, or some rank's local check failed (the message names the rank).
    #[error(transparent)]
    Comm(#[from] CommError),
}

/// Result alias of the distributed fast layer.
pub type Result<T> = std::result::Result<T, DistError>;
