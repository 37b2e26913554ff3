//! The boundary integral system of eq. (3.5) of the seed: quadrature, layer potentials, operator backends,
//! GMRES.
//!
//! Given the traction jumps `Delta f` on capsule-like objects and bubbles, the bubble fluxes `Q_k`, the
//! prescribed velocities of walls and rigid particles, and an imposed background flow, the solver returns the
//! velocity at every vertex (and the traction on walls). Collocation is at mesh vertices with `u` and
//! `Delta f` linear on each flat triangle (DESIGN.md section 5).
//!
//! Conventions (DESIGN.md section 3): `S_ij(r) = delta_ij/r + r_i r_j/r^3`, `T_ijk(r) = -6 r_i r_j r_k/r^5`;
//! the single layer `(N f)_j(x0) = int f_i S_ij(x - x0) dS` and the double layer
//! `(K u)_j(x0) = int u_i T_ijk(x - x0) n_k dS` take `r = x - x0` (source minus target), so `K u` is minus the
//! fast layer's stresslet sum with `f = u`. `n` is outward; `Delta f = (sigma_out - sigma_in) . n`, and the
//! force the object exerts on the fluid is `-int Delta f dS`.
//!
//! Modules:
//! - [`rules`]: Gauss-Legendre and triangle rules; [`quadrature`]: singular, near-singular and regular
//!   integration per target and triangle, with the near-field threshold from the tolerance.
//! - [`green`]: the kernels; [`geometry`]: the surfaces in one vertex numbering.
//! - [`operator`]: the [`LayerOperator`] trait; [`dense`]: the assembled `Dense` backend; [`fast`]: the
//!   matrix-free `Fast` backend (spectral Ewald far field, near-field corrections; periodic box).
//! - [`system`]: eq. (3.5), its right-hand side, the block preconditioner, the solve and its skip paths;
//!   [`gmres`]: restarted GMRES; [`reference`]: the dense reference solver; [`ewald_reference`]: the dense
//!   discretisation with classical Ewald kernels (assembled real space, matrix-free k space), the reference
//!   below the tabulated kernel's reach (tolerances ~1e-7 at 642 vertices per cell).
//! - [`evaluate`]: the velocity at points in the fluid; [`flow`]: background flows.
//! - [`bench`]: the `hemobim bench bim` rows (RBC lattices, Fast against Dense).
//!
//! - [`periodic`]: the periodic kernels for the dense backend and the derivation of the `k = 0` terms.
//!
//! ```
//! use hemobim::bim::{BackgroundFlow, Domain, Object, ObjectKind, Scene, SolverOptions, solve_dense};
//! use hemobim::mesh::icosphere;
//! // A rigid sphere of radius 1 translating at U = (1, 0, 0): the drag is 6 pi mu a U.
//! let mesh = icosphere(2, 1.0).unwrap();
//! let scene = Scene {
//!     objects: vec![Object {
//!         mesh: &mesh,
//!         kind: ObjectKind::Wall { velocity: vec![[1.0, 0.0, 0.0]; mesh.vertices.len()] },
//!         traction_jump: vec![],
//!     }],
//!     viscosity: 1.0,
//!     background: BackgroundFlow::None,
//!     domain: Domain::FreeSpace,
//! };
//! let opts = SolverOptions { tolerance: 1e-4, ..Default::default() };
//! let sol = solve_dense(&scene, &opts).unwrap();
//! assert!(sol.gmres.is_some());
//! ```

// Tensor components are indexed as in the formulas (i, j, k, shape function a); iterator rewrites of these
// loops would hide the equations.
#![allow(clippy::needless_range_loop)]

pub mod bench;
pub mod dense;
pub mod error;
pub mod evaluate;
pub mod ewald_reference;
pub mod fast;
pub mod flow;
pub mod geometry;
pub mod gmres;
pub mod green;
pub mod laplace;
pub mod operator;
pub mod periodic;
pub mod quadrature;
pub mod reference;
pub mod rules;
pub mod system;

pub use dense::Dense;
pub use error::{BimError, Result};
pub use evaluate::{double_layer_identity, layers_at, velocity_at_points};
pub use ewald_reference::{EwaldReference, EwaldReferenceSolver, RealSpaceGreen};
pub use fast::Fast;
pub use flow::BackgroundFlow;
pub use geometry::Geometry;
pub use gmres::{GmresOptions, GmresReport, Relaxation, gmres, gmres_relaxed};
pub use green::{FreeSpace, GreensFunction};
pub use operator::LayerOperator;
pub use periodic::{Periodic, PointwisePeriodic};
pub use quadrature::NearField;
pub use reference::{DenseSolver, FastSolver, solve_dense};
pub use system::{Domain, Object, ObjectKind, Scene, Solution, SolvePath, SolverOptions, System};
