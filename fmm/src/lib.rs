//! # hemobim-fmm
//!
//! Periodic Stokeslet and stresslet sums over point sources in a rectangular, triply periodic box, by
//! spectral Ewald (Lindbo and Tornberg 2010; af Klinteberg and Tornberg 2014), to a requested relative
//! tolerance. The crate knows nothing of meshes or cells.
//!
//! Conventions (DESIGN.md section 3): `S_ij(r) = delta_ij/r + r_i r_j/r^3`, `T_ijk(r) = -6 r_i r_j r_k/r^5`,
//! `r = x_target - x_source`, and no `1/(8 pi mu)` prefactor.

// Index loops read as the tensor formulas they implement.
#![allow(clippy::needless_range_loop)]

pub mod bench;
pub mod comm;
pub mod direct;
pub mod dist;
pub mod error;
pub mod ewald;
pub mod freespace;
pub mod kernels;
pub mod periodic_box;

pub use error::{FmmError, Result};
pub use ewald::{
    EwaldOptions, EwaldParams, EwaldPlan, PhaseTimings, PreparedPoints, StressletZeroMode,
};
pub use kernels::KernelKind;
pub use periodic_box::PeriodicBox;
