//! Spectral Ewald (Lindbo and Tornberg 2010; af Klinteberg and Tornberg 2014) for the periodic Stokeslet
//! and stresslet sums: real-space part by cell lists, k-space part by spreading with an
//! exponential-of-semicircle window (or, as an expert option, a truncated Gaussian), a 3-D real-to-complex FFT, scaling by the Fourier multiplier and the
//! deconvolution, inverse FFT and gathering. Parameters come from a tolerance ([`params`]).
//!
//! ## The zero mode (`k = 0`)
//!
//! The Stokeslet's `k = 0` term is dropped: a net force is balanced by a mean pressure gradient and the
//! box-average of the computed velocity is zero (DESIGN.md section 4).
//!
//! The stresslet's Fourier multiplier `T^F(k) = i B(k)` is odd and direction-dependent as `k -> 0`
//! (`B ~ 8 pi (k^2 (delta k + ...) - 2 k k k)/k^4`, of order `1/k`), so the lattice sum is only
//! conditionally convergent and its `k = 0` value is a convention. [`StressletZeroMode::None`] (the
//! default) drops it: the sum is the smooth periodic function with zero mean. It is the sum that a
//! periodic double layer with the `k = 0` mode dropped needs: then `div_x T^per_ijk = -8 pi delta_jk
//! (delta(x) - 1/V)` (the test `periodic_kernels_divergence` holds this), so that
//! `int_S T^per . n dS = -8 pi (chi(x0) - V_S/V)` for a closed surface `S` of volume `V_S`
//! (DESIGN.md section 5). [`StressletZeroMode::MeanDipole`] adds the term of the spectral Ewald
//! literature, `(8 pi/V) sum_s x_s (n_s . f_s)`, the same constant vector at every target, with `x_s` the
//! source positions as given (not wrapped: the term depends on the choice of periodic representatives,
//! which is why it is not the default).

pub mod fft3d;
pub mod gather;
pub mod kspace;
mod pair_sums;
pub mod params;
pub mod plan;
pub mod realspace;
pub mod spread;
pub mod window;

pub use params::{ErrorEstimate, EwaldOptions, EwaldParams};
pub use plan::{EwaldPlan, PhaseTimings, PreparedPoints};
pub use realspace::CellList;
pub use window::{Window, WindowKind};

/// The stresslet's zero-mode convention (module docs).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum StressletZeroMode {
    /// The `k = 0` mode is dropped (default).
    #[default]
    None,
    /// Adds `(8 pi/V) sum_s x_s (n_s . f_s)` to every target.
    MeanDipole,
}
