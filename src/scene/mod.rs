//! The scene runtime (DESIGN.md section 7): the pieces a run is made of that do not depend on the solver's
//! internals.
//!
//! - [`state`]: the state a time integrator advances ([`SceneState`]: vertex positions of every object and
//!   scalar degrees of freedom) and the arithmetic it needs ([`OdeVector`]).
//! - [`integrate`]: explicit Euler, midpoint and Heun RK2, RK4, and the embedded Heun-Euler 2(1) and
//!   Bogacki-Shampine 3(2) pairs with an adaptive step bounded by the force laws' stability limits.
//! - [`mesh_motion`]: material vertices, or the normal velocity plus a tangential mesh relaxation.
//! - [`stability`]: the stability limits of explicit steps for bending, in-plane elasticity and tension.
//! - [`checks`]: failure checks after each step (non-finite values, inverted faces, an intersection hook).
//! - [`observables`]: centroid, velocity, Taylor deformation and inclination, drifts, equivalent radius,
//!   particle stresslet and effective viscosity.
//! - [`run`]: `hemobim run`, the time loop with outputs, checkpoints and failure checks.
//! - [`drive`]: bubble volume drives (prescribed sinusoid in a pulse window, inertialess gas-pressure law).
//! - [`restart`]: what a checkpoint holds and when one is written.
//!
//! Checkpoints and the observables CSV are in [`crate::io::checkpoint`] and [`crate::io::observables`].
//!
//! # Example
//!
//! An ellipsoid carried by a rotational flow `u = Omega e_z x x` (standing in for the solver's velocity),
//! with adaptive Bogacki-Shampine steps bounded by the tension limit of a drop, the step checks after every
//! step, and the Taylor deformation and inclination at the end:
//!
//! ```
//! use hemobim::mesh::ellipsoid;
//! use hemobim::scene::checks::StepGuard;
//! use hemobim::scene::integrate::{AdaptiveSettings, ControllerState, Method, integrate_adaptive};
//! use hemobim::scene::observables::{ShearPlane, deformation};
//! use hemobim::scene::stability::{StabilityConstants, shortest_edge, tension_time_step};
//! use hemobim::scene::{SceneError, SceneState};
//!
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let mesh = ellipsoid(2, [1.5, 1.0, 0.8])?;
//! let omega = 0.5;
//! let mut velocity = |_t: f64, y: &SceneState| -> Result<SceneState, SceneError> {
//!     let mut v = y.clone();
//!     for p in v.objects.iter_mut().flatten() {
//!         *p = [-omega * p[1], omega * p[0], 0.0];
//!     }
//!     Ok(v)
//! };
//! let method = Method::BogackiShampine32;
//! let c = StabilityConstants::from_mode_analysis(method, 1.0, 0.5)?;
//! let dt_stable = tension_time_step(c.tension, 1.0, shortest_edge(&mesh)?, 0.1)?;
//! let settings = AdaptiveSettings::new(1e-8, 1e-8, 1e-9, 1.0)?;
//! let mut ctrl = ControllerState::new(0.01);
//! let mut guard = StepGuard::new(vec![mesh.faces.clone()], vec![mesh.vertices.clone()])?;
//! let y0 = SceneState { objects: vec![mesh.vertices.clone()], references: vec![], scalars: vec![] };
//! let mut previous = y0.clone();
//! let (t, y) = integrate_adaptive(
//!     method, &settings, &mut ctrl, 0.0, y0, 1.0,
//!     |_t, _y| dt_stable,
//!     &mut velocity,
//!     |step| {
//!         guard.check_step(step.t, &previous, &step.y, None)?;
//!         previous = step.y.clone();
//!         Ok(())
//!     },
//! )?;
//! let mut moved = mesh.clone();
//! moved.vertices = y.objects[0].clone();
//! let d = deformation(&moved, &ShearPlane::default())?;
//! assert_eq!(t, 1.0);
//! assert!((d.taylor_plane - 0.5 / 2.5).abs() < 1e-12);
//! assert!((d.inclination - omega).abs() < 1e-6); // rotated by omega t = 0.5 rad
//! # Ok(())
//! # }
//! ```

pub mod checks;
pub mod drive;
pub mod error;
pub mod free_space;
pub mod integrate;
pub mod mesh_motion;
pub mod observables;
pub mod remesh;
pub mod restart;
pub mod run;
pub mod stability;
pub mod state;

pub use error::{Result, SceneError};
pub use state::{Component, OdeVector, SceneState};
