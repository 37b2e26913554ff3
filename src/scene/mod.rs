//! The scene runtime (DESIGN.md section 7): the pieces a run is made of that do not depend on the solver's
//! internals.
//!
//! - [`state`]: the state a time integrator advances ([`SceneState`]: vertex positions of every object and
//!   scalar degrees of freedom) and the arithmetic it needs ([`OdeVector`]).
//! - [`integrate`]: explicit Euler, midpoint and Heun RK2, RK4, and the embedded Heun-Euler 2(1) and
//!   Bogacki-Shampine 3(2) pairs with an adaptive step bounded by the force laws' stability limits.
//! - [`stability`]: the stability limits of explicit steps for bending, in-plane elasticity and tension.
//! - [`checks`]: failure checks after each step (non-finite values, inverted faces, an intersection hook).
//! - [`observables`]: centroid, velocity, Taylor deformation and inclination, drifts, equivalent radius,
//!   particle stresslet and effective viscosity.
//! - [`run`]: `hemobim run`, the time loop with outputs, checkpoints and failure checks.
//! - [`drive`]: bubble volume drives (prescribed sinusoid in a pulse window, inertialess gas-pressure law).
//!
//! Checkpoints and the observables CSV are in [`crate::io::checkpoint`] and [`crate::io::observables`].

pub mod checks;
pub mod drive;
pub mod error;
pub mod integrate;
pub mod observables;
pub mod run;
pub mod stability;
pub mod state;

pub use error::{Result, SceneError};
pub use state::{Component, OdeVector, SceneState};
