//! `hemobim run`: a scene simulated end to end (DESIGN.md section 7).
//!
//! Each step, for the vertex positions `x` of every object:
//!
//! 1. the traction jump `Delta f = -F/A` of each object from the sum of its active force laws
//!    ([`crate::mechanics::traction_jump`]): Skalak or neo-Hookean elasticity against the initial
//!    (stress-free) mesh, Helfrich bending by the object's `bending_method` (default method C, strong form
//!    with the cotangent Laplace-Beltrami operator; [`crate::config::physics`]), the global
//!    area and volume penalties of vesicles, and the surface tension `Delta f = 2 sigma H n` of drops and
//!    bubbles (constant, or the Marmottant lipid shell with its shell viscosity);
//! 2. the vertex velocities from the boundary integral system of eq. (3.5) of the seed. Capsule-like objects
//!    (RBC, capsule, drop, vesicle) carry their viscosity ratio; a bubble (`lb = 0`) the volume flux `Q(t)`
//!    of its drive (prescribed `V(t)`, or the inertialess gas-pressure law at its volume-equivalent radius);
//!    a rigid particle and the walls the prescribed velocity (rigid motion `U + Omega x (x - c)`, no-slip),
//!    with the traction as the unknown. The operator is matrix-free, chosen by the domain and logged at the
//!    first evaluation ([`Backend`]): in free space [`FreeSpaceDirect`] (direct quadrature-point sums plus
//!    sparse near-field corrections, no `3N x 3N` matrix, so level 5 meshes of 10242 vertices run), with
//!    the background flow `u_inf` (shear, extension, quadratic); in a periodic box [`FastSolver`] (spectral
//!    Ewald) with the imposed mean velocity `<u>`. With every `lambda = 1` and no walls, bubbles or rigid
//!    particles the velocity is explicit, `u = u_inf - N Delta f/(8 pi mu)`; otherwise GMRES solves
//!    eq. (3.5) at the scene's `tolerance`;
//! 3. the vertex velocity ([`crate::scene::mesh_motion`], scene option `mesh_motion` of each object): the
//!    fluid velocity for material vertices (RBCs, capsules, rigid particles), or the normal velocity
//!    `(u.n) n` plus a tangential mesh relaxation for laws without a reference state (drops, vesicles,
//!    bubbles: the default) and for ALE membranes (RBCs, capsules with `"normal_relaxed"`), whose
//!    material points `X_v` on the stress-free surface are integrated with the positions
//!    (`dX_v/dt = G (w_v - u_v)`) and are the reference of their elastic energy;
//! 4. an explicit Runge-Kutta step ([`crate::scene::integrate::rk_step`]: Euler, Heun's RK2 or RK4) with a
//!    fixed step or the stability limit of the active laws ([`crate::scene::stability`]) times a safety
//!    factor, recomputed from the shortest edge every step; or an embedded pair (Heun-Euler 2(1),
//!    Bogacki-Shampine 3(2); [`crate::scene::integrate::adaptive_step`]) whose error-controlled step is also
//!    bounded by the stability limits. Bubble drives bound the step to 32 steps per period, and the
//!    gas-pressure law by its own stiffness `|dR'/dR|`;
//! 5. the volume-drift correction ([`crate::mechanics::constraints::correct_volume`]) to each object's
//!    initial volume (a prescribed bubble: to `V(t)`; rigid particles and gas-pressure bubbles are left
//!    alone), if enabled, and the step checks: finite values, no inverted face, no surface intersection
//!    (with the walls and periodic images; [`crate::mechanics::intersection`]).
//!
//! Outputs in the output folder: `frames/<object>_<frame>.vtp` (positions in um, point fields
//! `velocity_m_per_s` (the fluid velocity), `traction_jump_pa`, `mean_curvature_per_um`, and the per-vertex
//! energies `elastic_energy_j` and `bending_energy_j` in J, each summing to the object's energy) and `scene.pvd` (time in s) listing
//! them, `observables.csv` (module [`crate::io::observables`]; units in the header; with `time.contact`
//! the columns `contact_energy` (J), `contact_pairs` and `contact_min_gap` (um, the cut-off when no pair is
//! in range)), and `checkpoint.hcp`
//! ([`crate::io::checkpoint`]) every `checkpoint_every` steps and at the end. On a failure the run stops with
//! the diagnostic and writes the last good state to `failure.hcp`. With `[output] format = "hdf5"` (feature
//! `hdf5`, module `crate::io::hdf5`) the frames go to `frames.h5` with the sidecar `frames.xmf` instead.
//!
//! # Restart
//!
//! A checkpoint holds the positions, the ALE reference points, the time, the step number and the step controller. The force laws' reference states are the
//! initial meshes of the scene file (or, for ALE membranes, the checkpointed reference points on the analytic stress-free surface), which are rebuilt identically, and every step depends only on the
//! state, so `--resume` continues bit for bit. Per step the order is: evaluate at `(t, x)`, write the
//! outputs due at this step, write the checkpoint due at this step, advance. A resumed run therefore skips
//! the outputs of its first step (written before the checkpoint was) and drops rows and frames after the
//! checkpoint's time.

use std::path::{Path, PathBuf};
use std::time::Instant;

use crate::bim::system::{solve_with, validate_scene};
use crate::bim::{
    BackgroundFlow, BimError, Dense, Domain as BimDomain, FastSolver, FreeSpace, Geometry,
    NearField, Object, ObjectKind, Scene, Solution, SolvePath, SolverOptions,
};
use crate::config::physics::{
    BubbleDriveConfig, BubbleShellLaw, CapsuleLaw, ObjectPhysics, RigidMotion, VESICLE_PENALTY,
};
use crate::config::run::{
    FlowConfig, FrameFormat, Integrator, OutputConfig, Stop, TimeConfig, TimeStep,
};
use crate::config::{Domain, ObjectConfig, SceneConfig};
use crate::io::checkpoint::{
    Checkpoint, CheckpointError, ControllerRecord, read_checkpoint, write_checkpoint,
};
use crate::io::observables::{Column, ObservablesError, ObservablesWriter};
use crate::io::pvd::{PvdDataSet, write_pvd_parts};
use crate::io::vtk::{Field, write_vtp};
use crate::mechanics::bending::{BendingLaw, BendingMethod, HelfrichParams};
use crate::mechanics::constraints::{AreaPenalty, VolumePenalty, correct_volume};
use crate::mechanics::contact::{ContactForces, ContactRepulsion};
use crate::mechanics::elastic::{ElasticMembrane, ReferenceElastic};
use crate::mechanics::intersection::{IntersectionOptions, check_no_intersection};
use crate::mechanics::shell::{BubbleShell, MarmottantShell, TensionLaw, area_radius};
use crate::mechanics::{ForceLaw, MechanicsError, SurfaceForce};
use crate::mesh::TriMesh;
use crate::mesh::vec3::{add, cross, sub};
use crate::scene::checks::{IntersectionCheck, StepGuard};
use crate::scene::drive::{DriveForm, GasPressureBubble, PrescribedDrive};
use crate::scene::free_space::{FarField, FreeSpaceDirect};
use crate::scene::integrate::{AdaptiveSettings, ControllerState, Method, adaptive_step, rk_step};
use crate::scene::mesh_motion::{
    MeshMotion, ReferenceSurface, normal_relaxed_velocity, one_rings, reference_velocity,
    relaxation_rate,
};
use crate::scene::observables::{
    ObjectObservables, ReferenceMeasures, ShearPlane, particle_stresslet,
};
use crate::scene::stability::{
    StabilityConstants, bending_time_step, combined_time_step, shear_time_step, shortest_edge,
    tension_time_step,
};
use crate::scene::{SceneError, SceneState};

/// Relative tolerance of the volume-drift correction (Newton on a cubic; reachable in f64).
const VOLUME_CORRECTION_TOLERANCE: f64 = 1e-12;

/// Errors of a run.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The scene lacks something a run needs, or asks for what a run cannot do (bad input).
    #[error("{field}: {message}")]
    BadScene {
        /// The scene field.
        field: String,
        /// What is wrong and what is allowed.
        message: String,
    },
    /// A force law failed on an object.
    #[error("object {object} ({name}): {source}")]
    Mechanics {
        /// Object index.
        object: usize,
        /// Object name.
        name: String,
        /// The mechanics error.
        source: MechanicsError,
    },
    /// The contact repulsion between the objects and walls failed (surfaces touching, overflow, a range
    /// too large for the periodic box).
    #[error("contact repulsion: {0}")]
    Contact(MechanicsError),
    /// The boundary integral solve failed.
    #[error("boundary integral solve: {0}")]
    Solver(#[from] BimError),
    /// The distributed solve failed, or a step failed on some rank (the message names the rank).
    #[error("{0}")]
    Parallel(#[from] crate::parallel::ParallelError),
    /// A step failed (integrator, step check or stability limit).
    #[error("step {step} at t = {time_s:e} s: {message}")]
    Step {
        /// The step that failed.
        step: u64,
        /// Its start time in seconds.
        time_s: f64,
        /// The diagnostic.
        message: String,
    },
    /// An output could not be written.
    #[error("cannot write {}: {source}", path.display())]
    Output {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// A checkpoint could not be written or read.
    #[error("{0}")]
    Checkpoint(#[from] CheckpointError),
    /// The observables file could not be written or resumed.
    #[error("{0}")]
    Observables(#[from] ObservablesError),
    /// The checkpoint does not belong to this scene.
    #[error("cannot resume from {}: {message}", path.display())]
    Resume {
        /// The checkpoint.
        path: PathBuf,
        /// What does not match.
        message: String,
    },
}

impl RunError {
    /// Whether the error is bad input (exit code 2) rather than a failure of the run (exit code 1).
    pub fn is_bad_input(&self) -> bool {
        matches!(
            self,
            RunError::BadScene { .. } | RunError::Resume { .. } | RunError::Checkpoint(_)
        )
    }
}

/// Result alias of a run.
pub type Result<T> = std::result::Result<T, RunError>;

/// Options of [`run_scene`] from the command line.
#[derive(Clone, Debug, Default)]
pub struct RunOptions {
    /// Output folder overriding the scene's `[output] folder`.
    pub out: Option<PathBuf>,
    /// Checkpoint to continue from.
    pub resume: Option<PathBuf>,
    /// Start a new run (fresh outputs) from the state of a run of another scene with the same objects on
    /// other meshes ([`crate::scene::remesh`]); exclusive with `resume`.
    pub start_from: Option<StartFrom>,
    /// Whether to draw a progress bar on standard error.
    pub progress: bool,
}

/// The state a run starts from instead of rest: a checkpoint of a run of `scene`, whose objects are those
/// of the run's scene on other meshes ([`crate::scene::remesh`]). The run starts at the checkpoint's time,
/// counts its steps from 0 and writes fresh outputs.
#[derive(Clone, Debug)]
pub struct StartFrom {
    /// The checkpoint (`checkpoint.hcp` of the earlier run).
    pub checkpoint: PathBuf,
    /// The scene of the earlier run, whose initial meshes are the reference meshes of the checkpoint.
    pub scene: SceneConfig,
}

/// What a finished run reports.
#[derive(Clone, Debug)]
pub struct RunSummary {
    /// The output folder.
    pub folder: PathBuf,
    /// Steps taken in total (including those before a resume).
    pub steps: u64,
    /// Final time in seconds.
    pub time_s: f64,
    /// Final vertex positions per object (internal units, bitwise the integrator's state).
    pub positions: Vec<Vec<[f64; 3]>>,
    /// Frames written in total.
    pub frames: usize,
}

/// How an object's velocity is found.
enum Motion {
    /// Capsule-like (RBC, capsule, drop, vesicle): solved for from eq. (3.5) with its viscosity ratio.
    Solved,
    /// Rigid particle with prescribed motion: `u = U + Omega x (x - c)`, the traction is solved for.
    Rigid(RigidMotion),
    /// Bubble (`lb = 0`) with the volume flux of its drive.
    Bubble(BubbleDrive),
}

/// The volume drive of a bubble in a run.
enum BubbleDrive {
    /// `Q = 0`.
    None,
    /// Prescribed `V(t)`, exact flux.
    Prescribed(PrescribedDrive),
    /// Inertialess gas-pressure law at the bubble's volume-equivalent radius.
    Gas(Box<GasPressureBubble<TensionLaw>>),
}

/// Steps per drive period that the adaptive step resolves at least (RK2 phase error per step
/// `~ (2 pi/32)^3/6 < 1.3e-3`).
const STEPS_PER_DRIVE_PERIOD: f64 = 32.0;

/// The force laws of one object.
struct ObjectModel {
    name: String,
    faces: Vec<[usize; 3]>,
    n_vertices: usize,
    viscosity_ratio: f64,
    motion: Motion,
    elastic: Option<Box<dyn ReferenceElastic>>,
    /// The analytic stress-free surface of an elastic membrane with an ALE mesh
    /// ([`MeshMotion::NormalRelaxed`]; module [`crate::scene::mesh_motion`]): its vertices carry their
    /// material points ([`SceneState::references`]), kept on this surface. `None` otherwise.
    surface: Option<ReferenceSurface>,
    /// Effective in-plane modulus `max(G_s, (K_s + G_s)/2)` for the stability limit.
    in_plane_modulus: Option<f64>,
    bending: Option<Box<dyn BendingLaw>>,
    /// Global area and volume penalties (vesicles); their energy is reported as elastic energy.
    penalties: Vec<Box<dyn ForceLaw>>,
    /// `(k_A, A_0)` of the area penalty, for its stability limit.
    area_penalty: Option<(f64, f64)>,
    /// `(sigma_max, law)`: the largest tension of the law (for the stability limit) and the law.
    tension: Option<(f64, BubbleShell)>,
    /// The period `1/f` of an oscillating bubble's drive.
    drive_period: Option<f64>,
    reference: ReferenceMeasures,
    /// How the vertices move ([`crate::scene::mesh_motion`]).
    mesh_motion: MeshMotion,
    /// One-rings of the vertices, for the tangential relaxation of [`MeshMotion::NormalRelaxed`].
    rings: Vec<Vec<usize>>,
}

/// The forces on one object and the fields for output.
struct ObjectForces {
    traction_jump: Vec<[f64; 3]>,
    mean_curvature: Vec<f64>,
    elastic_energy: f64,
    bending_energy: f64,
    surface_energy: f64,
    /// Volume flux `Q` out of the object (bubbles; 0 otherwise).
    flux: f64,
}

/// One evaluation of the right-hand side at a state.
struct Evaluation {
    /// The fluid velocity at the vertices (outputs, observables).
    velocity: SceneState,
    /// The velocity the vertices move with: the fluid velocity for material vertices, the normal velocity
    /// plus the tangential relaxation for [`MeshMotion::NormalRelaxed`] (the integrator's right-hand side).
    mesh_velocity: SceneState,
    forces: Vec<ObjectForces>,
    /// The contact repulsion's totals (`None` without `time.contact`).
    contact: Option<ContactSummary>,
    gmres_iterations: usize,
}

/// Totals of the contact repulsion at one evaluation, for the observables (internal units).
#[derive(Clone, Copy, Debug)]
struct ContactSummary {
    /// Total contact energy `E` of all vertex-triangle pairs in range.
    energy: f64,
    /// Number of vertex-triangle pairs in range.
    pairs: usize,
    /// The smallest vertex-triangle distance among them, or the cut-off `r_c` when none is in range.
    min_gap: f64,
}

fn mech(k: usize, name: &str) -> impl Fn(MechanicsError) -> RunError + '_ {
    move |source| RunError::Mechanics {
        object: k,
        name: name.to_string(),
        source,
    }
}

/// Radius `(3 V/(4 pi))^(1/3)` of the sphere of volume `v`.
fn volume_radius(v: f64) -> f64 {
    (3.0 * v / (4.0 * std::f64::consts::PI)).cbrt()
}

impl ObjectModel {
    fn new(k: usize, o: &ObjectConfig) -> Result<Self> {
        let Some(physics) = &o.physics else {
            return Err(RunError::BadScene {
                field: format!("objects[{k}].type"),
                message: "required by `hemobim run`: \"rbc\", \"capsule\", \"drop\", \"vesicle\", \
                          \"rigid\" or \"bubble\" with its parameters"
                    .into(),
            });
        };
        let m = &o.mesh;
        let err = mech(k, &o.name);
        let scene_err = |e: SceneError| RunError::BadScene {
            field: format!("objects[{k}].drive"),
            message: e.to_string(),
        };
        let mut model = ObjectModel {
            name: o.name.clone(),
            faces: m.faces.clone(),
            n_vertices: m.vertices.len(),
            viscosity_ratio: physics.viscosity_ratio(),
            motion: Motion::Solved,
            elastic: None,
            surface: None,
            in_plane_modulus: None,
            bending: None,
            penalties: Vec::new(),
            area_penalty: None,
            tension: None,
            drive_period: None,
            reference: ReferenceMeasures::of(m).map_err(|e| RunError::BadScene {
                field: format!("objects[{k}].shape"),
                message: e.to_string(),
            })?,
            mesh_motion: o.mesh_motion,
            rings: match o.mesh_motion {
                MeshMotion::Material => Vec::new(),
                MeshMotion::NormalRelaxed => one_rings(m.vertices.len(), &m.faces),
            },
        };
        let bending = |method: BendingMethod, kb: f64, h0: f64| -> Result<Box<dyn BendingLaw>> {
            Ok(method.law(HelfrichParams::new(kb, h0).map_err(&err)?))
        };
        match *physics {
            ObjectPhysics::RedBloodCell {
                shear_modulus,
                area_ratio,
                bending_modulus,
                spontaneous_curvature,
                bending_method,
                ..
            } => {
                model.elastic = Some(Box::new(
                    ElasticMembrane::skalak(m, shear_modulus, area_ratio).map_err(&err)?,
                ));
                model.in_plane_modulus = Some(shear_modulus * (1.0 + area_ratio));
                model.bending = Some(bending(
                    bending_method,
                    bending_modulus,
                    spontaneous_curvature,
                )?);
            }
            ObjectPhysics::Capsule {
                law,
                shear_modulus,
                bending_modulus,
                bending_method,
                ..
            } => {
                match law {
                    CapsuleLaw::NeoHookean => {
                        model.elastic = Some(Box::new(
                            ElasticMembrane::neo_hookean(m, shear_modulus).map_err(&err)?,
                        ));
                        // Small-deformation area modulus of the neo-Hookean membrane: K_s = 3 G_s.
                        model.in_plane_modulus = Some(2.0 * shear_modulus);
                    }
                    CapsuleLaw::Skalak { area_ratio } => {
                        model.elastic = Some(Box::new(
                            ElasticMembrane::skalak(m, shear_modulus, area_ratio).map_err(&err)?,
                        ));
                        model.in_plane_modulus = Some(shear_modulus * (1.0 + area_ratio));
                    }
                }
                if let Some(kb) = bending_modulus {
                    model.bending = Some(bending(bending_method, kb, 0.0)?);
                }
            }
            ObjectPhysics::Drop {
                surface_tension, ..
            } => {
                model.tension = Some((
                    surface_tension,
                    BubbleShell::new(TensionLaw::Constant(surface_tension), 0.0).map_err(&err)?,
                ));
            }
            ObjectPhysics::Vesicle {
                bending_modulus,
                spontaneous_curvature,
                area_penalty,
                volume_penalty,
                bending_method,
                ..
            } => {
                model.bending = Some(bending(
                    bending_method,
                    bending_modulus,
                    spontaneous_curvature,
                )?);
                // Defaults (config::physics): k_A = 1e3 kappa_B/R^2, k_V = 1e3 kappa_B/R^3, R the area radius.
                let r = area_radius(model.reference.area);
                let k_a = area_penalty.unwrap_or(VESICLE_PENALTY * bending_modulus / (r * r));
                let k_v = volume_penalty.unwrap_or(VESICLE_PENALTY * bending_modulus / (r * r * r));
                model
                    .penalties
                    .push(Box::new(AreaPenalty::from_mesh(k_a, m).map_err(&err)?));
                model
                    .penalties
                    .push(Box::new(VolumePenalty::from_mesh(k_v, m).map_err(&err)?));
                model.area_penalty = Some((k_a, model.reference.area));
            }
            ObjectPhysics::Rigid { motion } => {
                model.motion = Motion::Rigid(motion);
            }
            ObjectPhysics::Bubble {
                shell,
                shell_viscosity,
                drive,
            } => {
                let (law, sigma_max) = match shell {
                    BubbleShellLaw::Constant(sigma) => (TensionLaw::Constant(sigma), sigma),
                    BubbleShellLaw::Marmottant {
                        elasticity,
                        buckling_radius,
                        water_tension,
                    } => {
                        // Tension-free at rest by default: R_b = sqrt(A_0/(4 pi)) (the shell module's radius).
                        let r_b = buckling_radius.unwrap_or(area_radius(model.reference.area));
                        (
                            TensionLaw::Marmottant(
                                MarmottantShell::new(r_b, elasticity, water_tension)
                                    .map_err(&err)?,
                            ),
                            // The elastic branch is continuous with and below the ruptured tension.
                            water_tension,
                        )
                    }
                };
                model.tension = Some((
                    sigma_max,
                    BubbleShell::new(law, shell_viscosity).map_err(&err)?,
                ));
                let v0 = model.reference.volume;
                model.drive_period = drive.frequency().map(|f| 1.0 / f);
                let drive = match drive {
                    BubbleDriveConfig::None => BubbleDrive::None,
                    BubbleDriveConfig::Prescribed {
                        amplitude,
                        radius_form,
                        window,
                    } => BubbleDrive::Prescribed(
                        PrescribedDrive::new(
                            v0,
                            amplitude,
                            window.phase().map_err(scene_err)?,
                            if radius_form {
                                DriveForm::Radius
                            } else {
                                DriveForm::Volume
                            },
                        )
                        .map_err(scene_err)?,
                    ),
                    BubbleDriveConfig::GasPressure {
                        pressure_amplitude,
                        ambient_pressure,
                        polytropic_exponent,
                        window,
                    } => BubbleDrive::Gas(Box::new(
                        GasPressureBubble::new(
                            volume_radius(v0),
                            ambient_pressure,
                            polytropic_exponent,
                            1.0,
                            shell_viscosity,
                            law,
                            pressure_amplitude,
                            Some(window.phase().map_err(scene_err)?),
                        )
                        .map_err(scene_err)?,
                    )),
                };
                model.motion = Motion::Bubble(drive);
            }
        }
        if model.mesh_motion == MeshMotion::NormalRelaxed && model.elastic.is_some() {
            model.surface = Some(Self::ale_surface(k, o)?);
        }
        Ok(model)
    }

    /// The stress-free surface of an ALE elastic membrane, checked against the object's initial mesh: every
    /// vertex must project onto itself within `1e-9` of the surface's size (round-off of the placement; a
    /// larger distance means the mesh is not the analytic shape).
    fn ale_surface(k: usize, o: &ObjectConfig) -> Result<ReferenceSurface> {
        let field = format!("objects[{k}].mesh_motion");
        let surface = ReferenceSurface::of_object(o).map_err(|message| RunError::BadScene {
            field: field.clone(),
            message,
        })?;
        let tol = 1e-9 * surface.size();
        for (v, x) in o.mesh.vertices.iter().enumerate() {
            let d = surface
                .project(*x)
                .map(|p| crate::mesh::vec3::norm(sub(p, *x)));
            if !d.is_some_and(|d| d <= tol) {
                return Err(RunError::BadScene {
                    field,
                    message: format!(
                        "vertex {v} of the initial mesh lies {d:?} from the analytic {} surface (allowed \
                         {tol:e}); an ALE mesh (\"normal_relaxed\") needs the generated mesh of the shape",
                        o.shape.kind_name()
                    ),
                });
            }
        }
        Ok(surface)
    }

    /// The reference points of an ALE membrane at the positions `x` (their projections onto the stress-free
    /// surface): the initial state. Empty for every other object.
    fn initial_references(&self, x: &[[f64; 3]]) -> Vec<[f64; 3]> {
        match &self.surface {
            None => Vec::new(),
            Some(s) => x.iter().map(|p| s.project(*p).unwrap_or(*p)).collect(),
        }
    }

    /// The reference points `reference` projected onto the stress-free surface (module
    /// [`crate::scene::mesh_motion`]); empty when the object has no ALE reference. Errors on a point that
    /// does not project (not finite, or at the centre of the shape) and on a count that is not the vertex
    /// count.
    fn project_references(&self, k: usize, reference: &[[f64; 3]]) -> Result<Vec<[f64; 3]>> {
        let Some(s) = &self.surface else {
            return Ok(Vec::new());
        };
        let bad = |message: String| RunError::Step {
            step: 0,
            time_s: 0.0,
            message: format!("ALE reference of object {k} ({}): {message}", self.name),
        };
        if reference.len() != self.n_vertices {
            return Err(bad(format!(
                "{} reference points for {} vertices",
                reference.len(),
                self.n_vertices
            )));
        }
        reference
            .iter()
            .enumerate()
            .map(|(v, x)| {
                s.project(*x).ok_or_else(|| {
                    bad(format!(
                        "the reference point {x:?} of vertex {v} does not project onto the stress-free surface"
                    ))
                })
            })
            .collect()
    }

    /// Calls `f` with the elastic law evaluated at its stress-free shape: the object's own reference (the
    /// initial mesh), or for an ALE membrane the triangulation of the (projected) reference points
    /// `reference`. `None` without an elastic law.
    fn with_elastic<R>(
        &self,
        k: usize,
        reference: &[[f64; 3]],
        f: impl FnOnce(&dyn ForceLaw) -> Result<R>,
    ) -> Result<Option<R>> {
        let Some(law) = &self.elastic else {
            return Ok(None);
        };
        if self.surface.is_none() {
            return f(law.as_ref()).map(Some);
        }
        let moved = law
            .with_reference(&TriMesh::new(reference.to_vec(), self.faces.clone()))
            .map_err(mech(k, &self.name))?;
        f(moved.as_ref()).map(Some)
    }

    /// The volume flux `Q(t)` out of the object at its current shape (bubbles; 0 otherwise).
    fn flux(&self, t: f64, mesh: &TriMesh) -> std::result::Result<f64, SceneError> {
        match &self.motion {
            Motion::Bubble(BubbleDrive::Prescribed(d)) => Ok(d.flux(t)),
            Motion::Bubble(BubbleDrive::Gas(g)) => g.flux(t, volume_radius(mesh.volume())),
            _ => Ok(0.0),
        }
    }

    /// The volume the object must have at time `t` for the volume-drift correction, or `None` when its
    /// volume is free (rigid particles move rigidly; a gas-pressure bubble's volume is its state).
    fn target_volume(&self, t: f64) -> Option<f64> {
        match &self.motion {
            Motion::Solved | Motion::Bubble(BubbleDrive::None) => Some(self.reference.volume),
            Motion::Bubble(BubbleDrive::Prescribed(d)) => Some(d.volume(t)),
            Motion::Rigid(_) | Motion::Bubble(BubbleDrive::Gas(_)) => None,
        }
    }

    /// The prescribed vertex velocities of a rigid particle, `U + Omega x (x - c)` about the volume centroid.
    fn rigid_velocity(motion: &RigidMotion, mesh: &TriMesh) -> Vec<[f64; 3]> {
        let c = mesh.centroid();
        mesh.vertices
            .iter()
            .map(|x| {
                let w = cross(motion.angular_velocity, sub(*x, c));
                add(motion.velocity, w)
            })
            .collect()
    }

    /// The forces on object `k` at `mesh` and time `t`; `reference` holds the projected reference points of
    /// an ALE membrane (empty otherwise).
    fn forces(
        &self,
        k: usize,
        mesh: &TriMesh,
        reference: &[[f64; 3]],
        t: f64,
    ) -> Result<ObjectForces> {
        let err = mech(k, &self.name);
        let n = mesh.vertices.len();
        let mut total = SurfaceForce::zeros(n);
        let flux = self.flux(t, mesh).map_err(|e| RunError::Step {
            step: 0,
            time_s: t,
            message: format!("bubble drive of object {k} ({}): {e}", self.name),
        })?;
        let mut out = ObjectForces {
            traction_jump: Vec::new(),
            mean_curvature: Vec::new(),
            elastic_energy: 0.0,
            bending_energy: 0.0,
            surface_energy: 0.0,
            flux,
        };
        if let Some(f) = self.with_elastic(k, reference, |law| law.forces(mesh).map_err(&err))? {
            out.elastic_energy = f.energy.unwrap_or(0.0);
            total.add(&f).map_err(&err)?;
        }
        for law in &self.penalties {
            let f = law.forces(mesh).map_err(&err)?;
            out.elastic_energy += f.energy.unwrap_or(0.0);
            total.add(&f).map_err(&err)?;
        }
        if let Some(b) = &self.bending {
            let r = b.evaluate(mesh).map_err(&err)?;
            total.add(&r.force).map_err(&err)?;
            let h0 = b.params().h0;
            // Helfrich energy 2 kappa_B sum_i (H_i - H0)^2 A_i from the method's H_i and A_i (the strong forms
            // have no discrete energy of their own; for A and B this is the same formula, not E_A or E_B).
            out.bending_energy = 2.0
                * b.params().kappa_b
                * r.fields
                    .mean_curvature
                    .iter()
                    .zip(&r.fields.vertex_areas)
                    .map(|(h, a)| (h - h0) * (h - h0) * a)
                    .sum::<f64>();
            out.mean_curvature = r.fields.mean_curvature;
        }
        if let Some((_, shell)) = &self.tension {
            // The shell viscosity needs the area rate; for a sphere A'/A = 2 R'/R, i.e. A' = 2 Q/R.
            let area_rate = if shell.shell_viscosity() > 0.0 {
                2.0 * flux / volume_radius(mesh.volume())
            } else {
                0.0
            };
            let f = shell.evaluate(mesh, area_rate).map_err(&err)?;
            total.add(&f.force).map_err(&err)?;
            out.surface_energy = match shell.law() {
                TensionLaw::Constant(sigma) => sigma * f.area,
                TensionLaw::Marmottant(m) => m.surface_energy(f.area),
            };
            if out.mean_curvature.is_empty() {
                out.mean_curvature = f.mean_curvature;
            }
        }
        if out.mean_curvature.is_empty() {
            // The Meyer cotangent mean curvature, for output only.
            out.mean_curvature = BubbleShell::new(TensionLaw::Constant(0.0), 0.0)
                .and_then(|s| s.evaluate(mesh, 0.0))
                .map_err(&err)?
                .mean_curvature;
        }
        out.traction_jump = total.traction_jump(&mesh.mixed_areas()).map_err(&err)?;
        Ok(out)
    }

    fn scene_err(&self, k: usize) -> impl Fn(SceneError) -> RunError + '_ {
        move |e: SceneError| RunError::Step {
            step: 0,
            time_s: 0.0,
            message: format!("stability limit of object {k} ({}): {e}", self.name),
        }
    }

    /// The stability limits of the membrane force laws alone (module [`crate::scene::stability`]): in-plane
    /// elasticity, bending, tension and the vesicle's area penalty, with the constants `c`.
    fn law_limits(&self, k: usize, mesh: &TriMesh, c: StabilityConstants) -> Result<Vec<f64>> {
        let scene_err = self.scene_err(k);
        let h = shortest_edge(mesh).map_err(&scene_err)?;
        let mut limits = Vec::new();
        if let Some(ks) = self.in_plane_modulus {
            limits.push(shear_time_step(c.shear, 1.0, h, ks).map_err(&scene_err)?);
        }
        if let Some(b) = &self.bending {
            limits.push(
                bending_time_step(c.bending, 1.0, h, b.params().kappa_b).map_err(&scene_err)?,
            );
        }
        if let Some((sigma, _)) = &self.tension
            && *sigma > 0.0
        {
            limits.push(tension_time_step(c.tension, 1.0, h, *sigma).map_err(&scene_err)?);
        }
        if let Some((k_a, a0)) = self.area_penalty {
            // The penalty is the uniform tension sigma_p = k_A (A - A0)/A0: its grid-scale limit, and the
            // global mode (sigma_p relaxes A at the rate k_A/(mu R)), bounded like a tension on the scale R.
            let sigma_p = k_a * ((mesh.area() - a0) / a0).abs();
            if sigma_p > 0.0 {
                limits.push(tension_time_step(c.tension, 1.0, h, sigma_p).map_err(&scene_err)?);
            }
            let r = area_radius(a0);
            limits.push(tension_time_step(c.tension, 1.0, r, k_a).map_err(&scene_err)?);
        }
        Ok(limits)
    }

    /// The fastest relaxation rate `omega_max` (1/internal time) of the force laws on `mesh` by the mode
    /// analysis: `beta/dt` for Euler (`beta = 2`) at safety 1; 0 when no law acts.
    fn fastest_rate(&self, k: usize, mesh: &TriMesh) -> Result<f64> {
        let c = StabilityConstants::from_mode_analysis(Method::Euler, self.viscosity_ratio, 1.0)
            .map_err(self.scene_err(k))?;
        let limits = self.law_limits(k, mesh, c)?;
        let dt = combined_time_step(&limits).map_err(self.scene_err(k))?;
        Ok(Method::Euler.real_stability_interval() / dt)
    }

    /// The velocity the vertices move with for the fluid velocity `fluid` at them (module
    /// [`crate::scene::mesh_motion`]).
    fn mesh_velocity(&self, k: usize, mesh: &TriMesh, fluid: &[[f64; 3]]) -> Result<Vec<[f64; 3]>> {
        match self.mesh_motion {
            MeshMotion::Material => Ok(fluid.to_vec()),
            MeshMotion::NormalRelaxed => {
                let c = relaxation_rate(self.fastest_rate(k, mesh)?);
                Ok(normal_relaxed_velocity(mesh, fluid, &self.rings, c))
            }
        }
    }

    /// Per-vertex energies `[elastic, bending]` (internal energy) for the frames: the elastic law's triangle
    /// energies split equally over their vertices, plus the global penalties of a vesicle split by vertex
    /// area `W A_i/A`; the Helfrich energy `2 kappa_B (H_i - H0)^2 A_i` with the bending method's curvature and the
    /// mixed area `A_i`. Each sums to the object's energy in the observables. Zero where a law is absent.
    fn vertex_energies(
        &self,
        k: usize,
        mesh: &TriMesh,
        reference: &[[f64; 3]],
    ) -> Result<[Vec<f64>; 2]> {
        let err = mech(k, &self.name);
        let n = mesh.vertices.len();
        let mut elastic = vec![0.0; n];
        if let Some(Some(w)) =
            self.with_elastic(k, reference, |law| law.vertex_energies(mesh).map_err(&err))?
        {
            elastic = w;
        }
        if !self.penalties.is_empty() {
            let areas = mesh.mixed_areas();
            let total: f64 = areas.iter().sum();
            let mut w = 0.0;
            for law in &self.penalties {
                w += law.forces(mesh).map_err(&err)?.energy.unwrap_or(0.0);
            }
            for (e, a) in elastic.iter_mut().zip(&areas) {
                *e += w * a / total;
            }
        }
        let mut bending = vec![0.0; n];
        if let Some(b) = &self.bending {
            let r = b.evaluate(mesh).map_err(&err)?;
            let h0 = b.params().h0;
            for ((e, h), a) in bending
                .iter_mut()
                .zip(&r.fields.mean_curvature)
                .zip(&r.fields.vertex_areas)
            {
                *e = 2.0 * b.params().kappa_b * (h - h0) * (h - h0) * a;
            }
        }
        Ok([elastic, bending])
    }

    /// The stability limit of this object's laws (internal time), viscosity 1 (the reference viscosity);
    /// infinite when no law bounds the step (a rigid particle).
    fn stable_step(
        &self,
        k: usize,
        mesh: &TriMesh,
        method: Method,
        safety: f64,
        t: f64,
    ) -> Result<f64> {
        let scene_err = self.scene_err(k);
        let c = StabilityConstants::calibrated(method, self.viscosity_ratio, safety)
            .map_err(&scene_err)?;
        let mut limits = self.law_limits(k, mesh, c)?;
        if let Motion::Bubble(BubbleDrive::Gas(g)) = &self.motion {
            // The radius ODE R' = F(t, R) is stiff through the gas pressure: |dF/dR| by central differences
            // at the current radius; explicit steps are stable for dt |dF/dR| below the real stability
            // interval of the method.
            let r = volume_radius(mesh.volume());
            let d = 1e-6 * r;
            let rate = |x: f64| g.radius_rate(t, x).map_err(&scene_err);
            let lambda = ((rate(r + d)? - rate(r - d)?) / (2.0 * d)).abs();
            if lambda > 0.0 {
                limits.push(safety * method.real_stability_interval() / lambda);
            }
        }
        if let Some(p) = self.drive_period {
            limits.push(p / STEPS_PER_DRIVE_PERIOD);
        }
        if limits.is_empty() {
            return Ok(f64::INFINITY);
        }
        combined_time_step(&limits).map_err(&scene_err)
    }

    /// The stability limit of this object's laws at safety 1 (internal time), without the accuracy bound of
    /// a bubble drive: the flat-membrane mode-analysis limit of [`crate::scene::stability`], plus the stiff
    /// gas-pressure ODE of a gas-law bubble. The stable-step map of `hemobim validate stable_step_map`
    /// measured the true limit at or above this one for every law and integrator (issue 6), so a fixed
    /// step at or below it is stable. Infinite when no law bounds the step.
    fn stability_limit(&self, k: usize, mesh: &TriMesh, method: Method, t: f64) -> Result<f64> {
        let scene_err = self.scene_err(k);
        let c = StabilityConstants::from_mode_analysis(method, self.viscosity_ratio, 1.0)
            .map_err(&scene_err)?;
        let mut limits = self.law_limits(k, mesh, c)?;
        if let Motion::Bubble(BubbleDrive::Gas(g)) = &self.motion {
            let r = volume_radius(mesh.volume());
            let d = 1e-6 * r;
            let rate = |x: f64| g.radius_rate(t, x).map_err(&scene_err);
            let lambda = ((rate(r + d)? - rate(r - d)?) / (2.0 * d)).abs();
            if lambda > 0.0 {
                limits.push(method.real_stability_interval() / lambda);
            }
        }
        if limits.is_empty() {
            return Ok(f64::INFINITY);
        }
        combined_time_step(&limits).map_err(&scene_err)
    }
}

/// Refuses a fixed step `dt` (internal time) above the stability limit of any object's laws at the start
/// state `meshes` (safety 1, [`ObjectModel::stability_limit`]): such a run would blow up after a few steps.
/// The error names `time.dt_s`, its value, the limit and the object that sets it, in seconds.
fn check_fixed_step(
    models: &[ObjectModel],
    meshes: &[TriMesh],
    method: Method,
    dt: f64,
    t: f64,
    t_scale: f64,
) -> Result<()> {
    let mut worst: Option<(f64, usize)> = None;
    for (k, (m, model)) in meshes.iter().zip(models).enumerate() {
        let limit = model.stability_limit(k, m, method, t)?;
        if worst.is_none_or(|(l, _)| limit < l) {
            worst = Some((limit, k));
        }
    }
    match worst {
        Some((limit, k)) if dt > limit => Err(RunError::BadScene {
            field: "time.dt_s".into(),
            message: format!(
                "{:e} s is above the stability limit {:.4e} s of the force laws of object {k} ({}) for the \
                 {} integrator (the mode analysis of scene::stability at safety 1; the measured stable step \
                 of the stable-step map is at or above it): give dt_s at most {:.4e} s, or omit dt_s for \
                 the adaptive step",
                dt * t_scale,
                limit * t_scale,
                models[k].name,
                method.name(),
                limit * t_scale
            ),
        }),
        _ => Ok(()),
    }
}

/// The surface-intersection check of the step guard.
struct Intersections {
    faces: Vec<Vec<[usize; 3]>>,
    walls: Vec<TriMesh>,
    periodic: Option<crate::mechanics::spatial::PeriodicBox>,
}

impl IntersectionCheck for Intersections {
    fn check(
        &mut self,
        _t: f64,
        objects: &[Vec<[f64; 3]>],
    ) -> std::result::Result<(), Box<dyn std::error::Error + Send + Sync>> {
        let meshes: Vec<TriMesh> = objects
            .iter()
            .zip(&self.faces)
            .map(|(x, f)| TriMesh::new(x.clone(), f.clone()))
            .collect();
        let refs: Vec<&TriMesh> = meshes.iter().collect();
        let walls: Vec<&TriMesh> = self.walls.iter().collect();
        check_no_intersection(
            &refs,
            &walls,
            &IntersectionOptions {
                self_intersections: true,
                periodic: self.periodic,
                limit: 1,
            },
        )
        .map_err(|e| Box::new(e) as Box<dyn std::error::Error + Send + Sync>)
    }
}

/// A scene ready to run: force laws, flow and solver settings.
struct Simulation<'a> {
    scene: &'a SceneConfig,
    models: Vec<ObjectModel>,
    background: BackgroundFlow,
    domain: BimDomain,
    /// The walls (fixed, no-slip), after the objects in the solver's numbering.
    walls: Vec<TriMesh>,
    options: SolverOptions,
    evaluations: std::cell::Cell<usize>,
    /// The ranks of a distributed run (`None`: this process alone); see [`run_scene_on`].
    comm: Option<&'a dyn hemobim_fmm::comm::Comm>,
    /// The contact repulsion (`time.contact`), see [`contact_law`].
    contact: Option<ContactRepulsion>,
    /// The free-space fast far-field plan of the last evaluation, reused by the next while its
    /// parameters stay the same ([`FreeSpaceDirect::with_cached_plan`]; bit for bit a new plan's result).
    free_space_plan: std::cell::RefCell<Option<hemobim_fmm::freespace::FreeSpacePlan>>,
}

/// The boundary integral backend a run uses (chosen from the domain, logged at the first evaluation).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Backend {
    /// Free space: [`FreeSpaceDirect`], direct quadrature-point sums with sparse near-field corrections;
    /// no `3N x 3N` matrix.
    FreeSpaceDirect,
    /// Periodic box: [`FastSolver`], spectral Ewald far field with near-field corrections.
    PeriodicFast,
}

impl Simulation<'_> {
    fn meshes(&self, state: &SceneState) -> Vec<TriMesh> {
        state
            .objects
            .iter()
            .zip(&self.models)
            .map(|(x, m)| TriMesh::new(x.clone(), m.faces.clone()))
            .collect()
    }

    /// The reference points of every object at `state`, projected onto their stress-free surfaces (empty
    /// for objects without an ALE reference).
    fn references(&self, state: &SceneState) -> Result<Vec<Vec<[f64; 3]>>> {
        self.models
            .iter()
            .enumerate()
            .map(|(k, m)| m.project_references(k, state.reference(k)))
            .collect()
    }

    fn backend(&self) -> Backend {
        match self.domain {
            BimDomain::FreeSpace => Backend::FreeSpaceDirect,
            BimDomain::Periodic { .. } => Backend::PeriodicFast,
        }
    }

    fn evaluate(&self, t: f64, state: &SceneState) -> Result<Evaluation> {
        let meshes = self.meshes(state);
        let references = self.references(state)?;
        let (mut forces, contact) = self.object_forces(&meshes, &references, t)?;
        let mut objects: Vec<Object<'_>> = meshes
            .iter()
            .zip(&self.models)
            .zip(&forces)
            .map(|((mesh, model), f)| {
                let kind = match &model.motion {
                    Motion::Solved => ObjectKind::Capsule {
                        viscosity_ratio: model.viscosity_ratio,
                    },
                    Motion::Rigid(motion) => ObjectKind::Wall {
                        velocity: ObjectModel::rigid_velocity(motion, mesh),
                    },
                    Motion::Bubble(_) => ObjectKind::Bubble { flux: f.flux },
                };
                Object {
                    mesh,
                    kind,
                    traction_jump: f.traction_jump.clone(),
                }
            })
            .collect();
        objects.extend(self.walls.iter().map(|w| Object {
            mesh: w,
            kind: ObjectKind::Wall {
                velocity: vec![[0.0; 3]; w.vertices.len()],
            },
            traction_jump: Vec::new(),
        }));
        let bim_scene = Scene {
            objects,
            viscosity: 1.0,
            background: self.background.clone(),
            domain: self.domain.clone(),
        };
        let first = self.evaluations.get() == 0;
        self.evaluations.set(self.evaluations.get() + 1);
        // The solver logs its path and assembly at info level; show that for the first evaluation only.
        let solution = if first {
            self.solve(&bim_scene, true)?
        } else {
            tracing::subscriber::with_default(tracing::subscriber::NoSubscriber::default(), || {
                self.solve(&bim_scene, false)
            })?
        };
        if first {
            match &solution.path {
                SolvePath::Explicit => tracing::info!(
                    "run: every lambda = 1, no walls, no bubbles: explicit velocity \
                     u = u_inf - N Delta f/(8 pi mu), no GMRES"
                ),
                SolvePath::Gmres {
                    first_kind,
                    flux_terms,
                } => tracing::info!(
                    first_kind,
                    flux_terms,
                    "run: GMRES on eq. (3.5) at every velocity evaluation (matrix-free operator)"
                ),
            }
        }
        let n_objects = self.models.len();
        let mut velocity = solution.velocity;
        velocity.truncate(n_objects);
        let mesh_velocity = meshes
            .iter()
            .zip(&self.models)
            .zip(&velocity)
            .enumerate()
            .map(|(k, ((mesh, model), u))| model.mesh_velocity(k, mesh, u))
            .collect::<Result<Vec<_>>>()?;
        // ALE membranes: dX_v/dt = G (w_v - u_v) (module crate::scene::mesh_motion).
        let reference_rates = meshes
            .iter()
            .zip(&self.models)
            .enumerate()
            .map(|(k, (mesh, model))| match model.surface {
                Some(_) => reference_velocity(
                    mesh,
                    &references[k],
                    &model.rings,
                    &mesh_velocity[k],
                    &velocity[k],
                ),
                None => Vec::new(),
            })
            .collect();
        // A rigid particle's traction is the solver's unknown: report the solved one.
        for (k, model) in self.models.iter().enumerate() {
            if let Motion::Rigid(_) = model.motion {
                forces[k].traction_jump = solution.traction_jump[k].clone();
            }
        }
        Ok(Evaluation {
            velocity: SceneState {
                objects: velocity,
                references: Vec::new(),
                scalars: Vec::new(),
            },
            mesh_velocity: SceneState {
                objects: mesh_velocity,
                references: reference_rates,
                scalars: Vec::new(),
            },
            forces,
            contact,
            gmres_iterations: solution.gmres.map_or(0, |g| g.iterations),
        })
    }

    /// The force laws of every object at `meshes` (time `t`). On one process, computed here; over several
    /// ranks, each rank computes those of the objects it owns ([`crate::parallel::Ownership`] over the
    /// solver's numbering, the same blocks as the distributed solver's) and the results (traction jumps,
    /// curvatures, energies, fluxes) are all-gathered, exactly, so that every rank holds the same bits as a
    /// serial evaluation; a failure on any rank stops every rank with the same error.
    fn object_forces(
        &self,
        meshes: &[TriMesh],
        references: &[Vec<[f64; 3]>],
        t: f64,
    ) -> Result<(Vec<ObjectForces>, Option<ContactSummary>)> {
        let started = Instant::now();
        let comm = match self.comm {
            Some(c) if c.size() > 1 => c,
            _ => {
                let contact = self.contact_forces(meshes)?;
                let f = (0..meshes.len())
                    .map(|k| self.forces_of(k, meshes, references, t, contact.as_ref()))
                    .collect::<Result<Vec<_>>>()?;
                tracing::debug!(
                    objects = f.len(),
                    seconds = started.elapsed().as_secs_f64(),
                    "run: force laws"
                );
                return Ok((f, self.contact_summary(contact.as_ref())));
            }
        };
        let counts: Vec<usize> = meshes
            .iter()
            .map(|m| m.vertices.len())
            .chain(self.walls.iter().map(|w| w.vertices.len()))
            .collect();
        let ownership = crate::parallel::Ownership::balanced(&counts, comm.size());
        let owned = ownership.objects(comm.rank());
        let owned = owned.start.min(meshes.len())..owned.end.min(meshes.len());
        let mut summary = None;
        let local = self.contact_forces(meshes).and_then(|contact| {
            summary = self.contact_summary(contact.as_ref());
            owned
                .clone()
                .map(|k| self.forces_of(k, meshes, references, t, contact.as_ref()))
                .collect::<Result<Vec<_>>>()
        });
        let local = agree_all(self.comm, local)?;
        let seconds = started.elapsed().as_secs_f64();
        // Per object: traction jump (3 n), mean curvature (n), elastic, bending, surface energy, flux.
        let sizes: Vec<usize> = counts
            .iter()
            .enumerate()
            .map(|(k, n)| if k < meshes.len() { 4 * n + 4 } else { 0 })
            .collect();
        let mut send = Vec::with_capacity(owned.clone().map(|k| sizes[k]).sum());
        for f in &local {
            send.extend_from_slice(f.traction_jump.as_flattened());
            send.extend_from_slice(&f.mean_curvature);
            send.extend([f.elastic_energy, f.bending_energy, f.surface_energy, f.flux]);
        }
        let all = crate::parallel::all_gather_objects(comm, &ownership, &sizes, &send)?;
        tracing::debug!(
            objects = owned.len(),
            seconds,
            "run: force laws of the owned objects"
        );
        let mut at = 0;
        let forces = counts[..meshes.len()]
            .iter()
            .map(|&n| {
                let p = &all[at..at + 4 * n + 4];
                at += 4 * n + 4;
                ObjectForces {
                    traction_jump: p[..3 * n].as_chunks::<3>().0.to_vec(),
                    mean_curvature: p[3 * n..4 * n].to_vec(),
                    elastic_energy: p[4 * n],
                    bending_energy: p[4 * n + 1],
                    surface_energy: p[4 * n + 2],
                    flux: p[4 * n + 3],
                }
            })
            .collect();
        // Every rank computed the whole contact repulsion from the same replicated state: its totals agree.
        Ok((forces, summary))
    }

    /// The contact-repulsion limit of the step ([`crate::scene::stability::contact_time_step`]) at the
    /// smallest gap of `contact`, with `h` the shortest edge of all objects.
    fn contact_step(
        &self,
        meshes: &[TriMesh],
        contact: ContactSummary,
        method: Method,
        safety: f64,
    ) -> Result<f64> {
        let Some(law) = &self.contact else {
            return Ok(f64::INFINITY);
        };
        let err = |e: SceneError| RunError::Step {
            step: 0,
            time_s: 0.0,
            message: format!("contact stability limit: {e}"),
        };
        let mut h = f64::INFINITY;
        for m in meshes {
            h = h.min(shortest_edge(m).map_err(err)?);
        }
        crate::scene::stability::contact_time_step(
            method,
            safety,
            1.0,
            h,
            law.stiffness(contact.min_gap),
        )
        .map_err(err)
    }

    /// The totals of a contact evaluation for the observables.
    fn contact_summary(&self, contact: Option<&ContactForces>) -> Option<ContactSummary> {
        let (law, c) = (self.contact.as_ref()?, contact?);
        Some(ContactSummary {
            energy: c.energy,
            pairs: c.pairs,
            min_gap: c.min_distance.min(law.range()),
        })
    }

    /// One solve of eq. (3.5) with the domain's matrix-free backend.
    fn solve(&self, scene: &Scene<'_>, log: bool) -> Result<Solution> {
        match self.backend() {
            Backend::FreeSpaceDirect => {
                let meshes: Vec<&TriMesh> = scene.objects.iter().map(|o| o.mesh).collect();
                let geometry = Geometry::new(&meshes)?;
                validate_scene(scene, &geometry)?;
                let near = NearField::from_tolerance(self.options.tolerance)?;
                let double_layer: Vec<bool> = scene
                    .objects
                    .iter()
                    .map(|o| !o.kind.is_wall() && o.kind.lambda_bar() != 1.0)
                    .collect();
                let started = Instant::now();
                let cached = self.free_space_plan.borrow_mut().take();
                let op = FreeSpaceDirect::with_cached_plan(
                    &geometry,
                    &near,
                    &double_layer,
                    FarField::Auto,
                    cached,
                );
                if log {
                    let (sl, dl) = op.n_corrections();
                    tracing::info!(
                        vertices = geometry.n_vertices(),
                        sources = op.n_sources(),
                        single_layer_blocks = sl,
                        double_layer_blocks = dl,
                        seconds = started.elapsed().as_secs_f64(),
                        "run: free space, matrix-free direct sums over quadrature points with near-field \
                         corrections (no dense matrix)"
                    );
                }
                let max_lu = self.options.max_lu_block;
                let solution = solve_with(scene, &geometry, &op, &self.options, |k| {
                    wall_self_block(scene.objects[k].mesh, &near, max_lu)
                });
                *self.free_space_plan.borrow_mut() = op.into_plan();
                Ok(solution?)
            }
            Backend::PeriodicFast if self.comm.is_some_and(|c| c.size() > 1) => {
                let comm = self.comm.expect("checked in the guard");
                let started = Instant::now();
                let mut solver = crate::parallel::DistSolver::new(comm, scene, &self.options)?;
                if log {
                    let (xi, r_c, grid) = solver.fast.ewald_parameters();
                    tracing::info!(
                        vertices = solver.geometry.n_vertices(),
                        ranks = comm.size(),
                        xi,
                        r_c,
                        grid = ?grid,
                        seconds = started.elapsed().as_secs_f64(),
                        "run: periodic box, distributed Fast backend over MPI ranks (crate::parallel)"
                    );
                }
                Ok(solver.solve(comm, scene, &self.options)?)
            }
            Backend::PeriodicFast => {
                let started = Instant::now();
                let solver = FastSolver::new(scene, &self.options)?;
                if log {
                    let (xi, r_c, grid) = solver.fast.ewald_parameters();
                    tracing::info!(
                        vertices = solver.geometry.n_vertices(),
                        xi,
                        r_c,
                        grid = ?grid,
                        seconds = started.elapsed().as_secs_f64(),
                        "run: periodic box, Fast backend (spectral Ewald far field, near-field corrections)"
                    );
                }
                Ok(solver.solve(scene, &self.options)?)
            }
        }
    }

    /// The force laws of object `k` at `meshes[k]` (time `t`), with its nodal contact forces `contact`
    /// (from [`Self::contact_forces`]) added to its traction jump.
    fn forces_of(
        &self,
        k: usize,
        meshes: &[TriMesh],
        references: &[Vec<[f64; 3]>],
        t: f64,
        contact: Option<&ContactForces>,
    ) -> Result<ObjectForces> {
        let mut f = self.models[k].forces(k, &meshes[k], &references[k], t)?;
        if let Some(c) = contact {
            self.add_contact(k, &meshes[k], &c.objects[k], &mut f.traction_jump)?;
        }
        Ok(f)
    }

    /// The contact repulsion at `meshes` (every pair of objects and every object with every wall, periodic
    /// images included), once per evaluation; `None` without `time.contact`. Object `k`'s nodal forces are
    /// bitwise those of [`ContactRepulsion::forces_on`] for `k` (the same pairs added in the same order), so
    /// each rank of a distributed run may take the ones it owns.
    fn contact_forces(&self, meshes: &[TriMesh]) -> Result<Option<ContactForces>> {
        let Some(law) = &self.contact else {
            return Ok(None);
        };
        let objects: Vec<&TriMesh> = meshes.iter().collect();
        let walls: Vec<&TriMesh> = self.walls.iter().collect();
        law.forces(&objects, &walls)
            .map(Some)
            .map_err(RunError::Contact)
    }

    /// Adds the nodal contact forces `nodal` of object `k` to its traction jump, `Delta f = -F/A` like the
    /// force laws ([`crate::mechanics::traction_jump`]).
    fn add_contact(
        &self,
        k: usize,
        mesh: &TriMesh,
        nodal: &[[f64; 3]],
        traction_jump: &mut [[f64; 3]],
    ) -> Result<()> {
        let err = mech(k, &self.models[k].name);
        let dj = crate::mechanics::traction_jump(nodal, &mesh.mixed_areas()).map_err(&err)?;
        for (a, b) in traction_jump.iter_mut().zip(&dj) {
            for d in 0..3 {
                a[d] += b[d];
            }
        }
        Ok(())
    }

    /// The integrator's right-hand side: the velocity the vertices move with.
    fn velocity(&self, t: f64, state: &SceneState) -> Result<SceneState> {
        Ok(self.evaluate(t, state)?.mesh_velocity)
    }
}

/// The free-space single-layer self block of a wall (row-major `3 N_k x 3 N_k`) for the block-diagonal
/// preconditioner, assembled with the dense backend's quadrature when it is small enough to factorise.
fn wall_self_block(mesh: &TriMesh, near: &NearField, max_lu: usize) -> Option<Vec<f64>> {
    if 3 * mesh.vertices.len() > max_lu {
        return None;
    }
    let geometry = Geometry::new(&[mesh]).ok()?;
    let dense = Dense::assemble(&geometry, &FreeSpace, near, &[false]).ok()?;
    Some(dense.single_matrix().to_vec())
}

fn method_of(i: Integrator) -> Method {
    match i {
        Integrator::Euler => Method::Euler,
        Integrator::Rk2 => Method::Heun,
        Integrator::Rk4 => Method::Rk4,
        Integrator::HeunEuler21 => Method::HeunEuler21,
        Integrator::BogackiShampine32 => Method::BogackiShampine32,
    }
}

fn io_err(path: &Path) -> impl Fn(std::io::Error) -> RunError + '_ {
    move |source| RunError::Output {
        path: path.to_path_buf(),
        source,
    }
}

/// The observables columns: time, step, dt, per object the [`ObjectObservables`], three energies, the
/// `xy` component of the particle stresslet ([`crate::scene::observables::particle_stresslet`], force x
/// length) and for bubbles the volume flux `Q`; in simple shear the intrinsic viscosity
/// `sum_k S_xy^(k)/(mu gamma sum_k V_k)` (the dilute suspension's `mu_eff/mu = 1 + phi [mu]`, e.g. 5/2 for
/// rigid spheres, Einstein 1906); then the GMRES iterations and the wall time of the step.
fn columns(models: &[ObjectModel], shear: bool, contact: bool) -> Vec<Column> {
    let mut c = vec![
        Column::new("time", "s"),
        Column::new("step", "1"),
        Column::new("dt", "s"),
    ];
    for m in models {
        for (name, dim) in ObjectObservables::columns(&format!("{}_", m.name)) {
            let unit = match dim {
                "L" => "um",
                "L/T" => "m/s",
                "L^2" => "um^2",
                "L^3" => "um^3",
                other => other,
            };
            c.push(Column::new(name, unit));
        }
        for e in ["elastic_energy", "bending_energy", "surface_energy"] {
            c.push(Column::new(format!("{}_{e}", m.name), "J"));
        }
        c.push(Column::new(format!("{}_stresslet_xy", m.name), "J"));
        if let Motion::Bubble(_) = m.motion {
            c.push(Column::new(format!("{}_volume_flux", m.name), "um^3/s"));
        }
    }
    if shear {
        c.push(Column::new("intrinsic_viscosity", "1"));
    }
    if contact {
        c.push(Column::new("contact_energy", "J"));
        c.push(Column::new("contact_pairs", "1"));
        c.push(Column::new("contact_min_gap", "um"));
    }
    c.push(Column::new("gmres_iterations", "1"));
    c.push(Column::new("step_wall_time", "s"));
    c
}

/// Reads the datasets of an existing multi-part `.pvd` written by this module, keeping those at times
/// `<= t_max` (seconds).
fn read_pvd(path: &Path, t_max: f64) -> Result<Vec<PvdDataSet>> {
    let text = std::fs::read_to_string(path).map_err(|e| RunError::Resume {
        path: path.to_path_buf(),
        message: format!("cannot read the frame list: {e}"),
    })?;
    let attr = |line: &str, key: &str| -> Option<String> {
        let start = line.find(&format!(" {key}=\""))? + key.len() + 3;
        let end = line[start..].find('"')? + start;
        Some(line[start..end].to_string())
    };
    let mut out = Vec::new();
    for line in text
        .lines()
        .filter(|l| l.trim_start().starts_with("<DataSet"))
    {
        let parsed = (|| {
            Some(PvdDataSet {
                time: attr(line, "timestep")?.parse().ok()?,
                part: attr(line, "part")?.parse().ok()?,
                name: attr(line, "name")?,
                file: attr(line, "file")?,
            })
        })();
        let Some(d) = parsed else {
            return Err(RunError::Resume {
                path: path.to_path_buf(),
                message: format!("unreadable frame entry {line:?}"),
            });
        };
        if d.time <= t_max {
            out.push(d);
        }
    }
    Ok(out)
}

/// The writers of a run's outputs.
struct Outputs {
    folder: PathBuf,
    pvd: Vec<PvdDataSet>,
    frames: usize,
    #[cfg(feature = "hdf5")]
    h5: Option<crate::io::hdf5::FrameFile>,
    observables: ObservablesWriter,
    config: OutputConfig,
    /// The rate of a free-space simple shear (internal), for the intrinsic viscosity.
    shear_rate: Option<f64>,
}

impl Outputs {
    fn frame(
        &mut self,
        scene: &SceneConfig,
        models: &[ObjectModel],
        t_s: f64,
        state: &SceneState,
        eval: &Evaluation,
    ) -> Result<()> {
        let u = &scene.units;
        let l_um = u.length_um();
        let frames_dir = self.folder.join("frames");
        #[cfg(feature = "hdf5")]
        let mut h5_parts = Vec::new();
        for (k, model) in models.iter().enumerate() {
            let mesh = TriMesh::new(
                state.objects[k]
                    .iter()
                    .map(|x| x.map(|c| c * l_um))
                    .collect(),
                model.faces.clone(),
            );
            let vel: Vec<[f64; 3]> = eval.velocity.objects[k]
                .iter()
                .map(|v| v.map(|c| c * u.velocity_scale_m_per_s()))
                .collect();
            let f = &eval.forces[k];
            let tj: Vec<[f64; 3]> = f
                .traction_jump
                .iter()
                .map(|v| v.map(|c| c * u.stress_scale_pa()))
                .collect();
            let h: Vec<f64> = f.mean_curvature.iter().map(|c| c / l_um).collect();
            let tri = TriMesh::new(state.objects[k].clone(), model.faces.clone());
            let reference = model.project_references(k, state.reference(k))?;
            let [w_el, w_b] = model.vertex_energies(k, &tri, &reference)?;
            let e_j = u.energy_scale_j();
            let w_el: Vec<f64> = w_el.iter().map(|w| w * e_j).collect();
            let w_b: Vec<f64> = w_b.iter().map(|w| w * e_j).collect();
            #[cfg(feature = "hdf5")]
            if self.h5.is_some() {
                h5_parts.push((mesh, vel, tj, h, w_el, w_b));
                continue;
            }
            let file = format!("{}_{:05}.vtp", model.name, self.frames);
            let path = frames_dir.join(&file);
            write_vtp(
                &path,
                &mesh,
                &[
                    ("velocity_m_per_s", Field::Vector(&vel)),
                    ("traction_jump_pa", Field::Vector(&tj)),
                    ("mean_curvature_per_um", Field::Scalar(&h)),
                    ("elastic_energy_j", Field::Scalar(&w_el)),
                    ("bending_energy_j", Field::Scalar(&w_b)),
                ],
            )
            .map_err(io_err(&path))?;
            self.pvd.push(PvdDataSet {
                time: t_s,
                part: k,
                name: model.name.clone(),
                file: format!("frames/{file}"),
            });
        }
        #[cfg(feature = "hdf5")]
        if let Some(h5) = &mut self.h5 {
            hdf5_frame(h5, models, t_s, &h5_parts)?;
            self.frames += 1;
            return Ok(());
        }
        let pvd = self.folder.join("scene.pvd");
        write_pvd_parts(&pvd, &self.pvd).map_err(io_err(&pvd))?;
        self.frames += 1;
        Ok(())
    }

    #[allow(clippy::too_many_arguments)]
    fn row(
        &mut self,
        scene: &SceneConfig,
        models: &[ObjectModel],
        row: [f64; 3],
        state: &SceneState,
        eval: &Evaluation,
        wall: f64,
    ) -> Result<()> {
        let u = &scene.units;
        let l = u.length_um();
        let v = u.velocity_scale_m_per_s();
        let e = u.energy_scale_j();
        let mut values = row.to_vec();
        let (mut stresslet_xy, mut total_volume) = (0.0, 0.0);
        for (k, model) in models.iter().enumerate() {
            let mesh = TriMesh::new(state.objects[k].clone(), model.faces.clone());
            let obs = ObjectObservables::compute(
                &mesh,
                &model.reference,
                Some(&eval.velocity.objects[k]),
                &ShearPlane::default(),
            )
            .map_err(|err| RunError::Step {
                step: row[1] as u64,
                time_s: row[0],
                message: format!("observables of object {k} ({}): {err}", model.name),
            })?;
            let scales = [
                l,
                l,
                l,
                v,
                v,
                v,
                1.0,
                1.0,
                1.0,
                l * l,
                l * l * l,
                1.0,
                1.0,
                l,
                l,
                1.0,
            ];
            values.extend(obs.values().iter().zip(scales).map(|(x, s)| x * s));
            let f = &eval.forces[k];
            values.extend([
                f.elastic_energy * e,
                f.bending_energy * e,
                f.surface_energy * e,
            ]);
            // A rigid motion adds nothing to the symmetric stresslet, so a rigid particle takes lambda = 1.
            let lambda = match model.motion {
                Motion::Rigid(_) => 1.0,
                _ => model.viscosity_ratio,
            };
            let st = particle_stresslet(
                &mesh,
                &f.traction_jump,
                &mesh.mixed_areas(),
                Some(&eval.velocity.objects[k]),
                lambda,
                1.0,
            )
            .map_err(|err| RunError::Step {
                step: row[1] as u64,
                time_s: row[0],
                message: format!("stresslet of object {k} ({}): {err}", model.name),
            })?;
            stresslet_xy += st[0][1];
            total_volume += obs.volume;
            values.push(st[0][1] * e);
            if let Motion::Bubble(_) = model.motion {
                values.push(f.flux * l * l * l / u.time_s);
            }
        }
        if let Some(rate) = self.shear_rate {
            values.push(stresslet_xy / (rate * total_volume));
        }
        if let Some(c) = eval.contact {
            values.extend([c.energy * e, c.pairs as f64, c.min_gap * l]);
        }
        values.push(eval.gmres_iterations as f64);
        values.push(wall);
        self.observables.write_row(&values)?;
        self.observables.flush()?;
        Ok(())
    }
}

fn checkpoint_of(
    t: f64,
    step: u64,
    dt: f64,
    ctrl: &ControllerState,
    state: &SceneState,
) -> Checkpoint {
    Checkpoint {
        time: t,
        step,
        dt,
        controller: ControllerRecord {
            dt: ctrl.dt,
            accepted: ctrl.accepted,
            rejected: ctrl.rejected,
            last_error_norm: ctrl.last_error_norm,
        },
        objects: state.objects.clone(),
        references: state.references.clone(),
        scalars: Vec::new(),
        rng: Vec::new(),
    }
}

/// The solver's background flow and domain for a scene: free-space flows (shear) need free space; a
/// periodic box takes the imposed mean velocity `<u>` (zero unless `[flow] kind = "mean_velocity"`).
fn flow_and_domain(scene: &SceneConfig) -> Result<(BackgroundFlow, BimDomain)> {
    let flow = scene.run.flow.unwrap_or(FlowConfig::None);
    match scene.domain {
        Domain::FreeSpace => {
            let background = match flow {
                FlowConfig::None => BackgroundFlow::None,
                FlowConfig::Shear { rate } => BackgroundFlow::shear(rate),
                FlowConfig::Extensional { rate } => BackgroundFlow::extensional(rate),
                FlowConfig::Quadratic {
                    centreline_velocity,
                    radius,
                    axis,
                    centre,
                } => BackgroundFlow::Poiseuille {
                    centre,
                    axis,
                    centreline_velocity,
                    radius,
                },
                FlowConfig::MeanVelocity { .. } => {
                    return Err(RunError::BadScene {
                        field: "flow.kind".into(),
                        message: "\"mean_velocity\" is the imposed box average of a periodic box; in free \
                                  space use \"shear\", \"extensional\", \"quadratic\" or \"none\""
                            .into(),
                    });
                }
            };
            Ok((background, BimDomain::FreeSpace))
        }
        Domain::Periodic { lengths } => {
            let mean_velocity = match flow {
                FlowConfig::None => [0.0; 3],
                FlowConfig::MeanVelocity { velocity } => velocity,
                other => {
                    return Err(RunError::BadScene {
                        field: "flow.kind".into(),
                        message: format!(
                            "{other:?} is a free-space background flow; a periodic box takes kind = \
                             \"mean_velocity\" (the imposed box average <u>, e.g. a pressure-driven flow \
                             through a channel) or \"none\" (a sheared periodic box needs Lees-Edwards \
                             conditions, which hemobim does not have)"
                        ),
                    });
                }
            };
            Ok((
                BackgroundFlow::None,
                BimDomain::Periodic {
                    bx: hemobim_fmm::PeriodicBox { lengths },
                    mean_velocity,
                },
            ))
        }
    }
}

/// What `hemobim run` will use for a scene (`hemobim check` prints it): the backend, the imposed flow,
/// whether the velocity is explicit or a GMRES solve, and how each object's vertices move.
#[derive(Clone, Debug, PartialEq)]
pub struct RunPlan {
    /// The boundary integral backend, from the domain.
    pub backend: Backend,
    /// The imposed flow in words (free-space background flow, or the periodic box's mean velocity).
    pub flow: String,
    /// Whether the velocity is explicit, `u = u_inf - N Delta f/(8 pi mu)` (every object has
    /// `lambda = 1`, and there are no walls, bubbles or rigid particles); otherwise GMRES on eq. (3.5).
    pub explicit: bool,
    /// The mesh motion of each object, in scene order.
    pub mesh_motion: Vec<MeshMotion>,
}

impl RunPlan {
    /// The plan of `scene`, with the same decisions as [`run_scene`]; errors as `run_scene` for a flow
    /// the domain does not take.
    pub fn of(scene: &SceneConfig) -> Result<Self> {
        let (background, domain) = flow_and_domain(scene)?;
        let backend = match domain {
            BimDomain::FreeSpace => Backend::FreeSpaceDirect,
            BimDomain::Periodic { .. } => Backend::PeriodicFast,
        };
        let v = scene.units.velocity_scale_m_per_s();
        let flow = match (&domain, &background) {
            (BimDomain::Periodic { mean_velocity, .. }, _) => {
                if mean_velocity.iter().all(|c| *c == 0.0) {
                    "periodic box with mean velocity <u> = 0 (fluid at rest on average)".to_string()
                } else {
                    format!(
                        "periodic box with imposed mean velocity <u> = [{:e}, {:e}, {:e}] m/s",
                        mean_velocity[0] * v,
                        mean_velocity[1] * v,
                        mean_velocity[2] * v
                    )
                }
            }
            (BimDomain::FreeSpace, _) => match scene.run.flow.unwrap_or(FlowConfig::None) {
                FlowConfig::None => "free space, fluid at rest".to_string(),
                FlowConfig::Shear { rate } => {
                    format!(
                        "free-space simple shear at {:e} 1/s",
                        rate / scene.units.time_s
                    )
                }
                FlowConfig::Extensional { rate } => format!(
                    "free-space uniaxial extension at {:e} 1/s",
                    rate / scene.units.time_s
                ),
                FlowConfig::Quadratic {
                    centreline_velocity,
                    ..
                } => format!(
                    "free-space quadratic flow, centreline velocity {:e} m/s",
                    centreline_velocity * v
                ),
                // Refused in free space by `flow_and_domain` above.
                FlowConfig::MeanVelocity { .. } => "free space".to_string(),
            },
        };
        let explicit = scene.walls.is_empty()
            && scene.objects.iter().all(|o| match &o.physics {
                Some(ObjectPhysics::Rigid { .. } | ObjectPhysics::Bubble { .. }) => false,
                Some(p) => p.viscosity_ratio() == 1.0,
                None => true,
            });
        Ok(Self {
            backend,
            flow,
            explicit,
            mesh_motion: scene.objects.iter().map(|o| o.mesh_motion).collect(),
        })
    }
}

impl std::fmt::Display for Backend {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Backend::FreeSpaceDirect => {
                "free space, matrix-free direct sums over quadrature points with near-field corrections \
                 (FreeSpaceDirect, no dense matrix)"
            }
            Backend::PeriodicFast => {
                "periodic box, spectral Ewald far field with near-field corrections (Fast backend)"
            }
        })
    }
}

/// The smallest icosphere level of a deformable object in a run.
pub const MIN_DYNAMIC_LEVEL: u32 = 1;

/// Refuses deformable objects on the level-0 icosahedron (12 vertices). Its shape is far from a discrete
/// equilibrium of the force laws, so the linear mode analysis behind the adaptive step does not hold: the
/// measured stable step of bending and tension there is 1/3.8 to 1/1.5 of what the limits give (the stable
/// step map, validation/REPORT.md), while from level 1 on the limits are below the stable step. Rigid
/// particles have no force law and may use level 0.
/// The contact repulsion of a run ([`crate::mechanics::contact`]), `None` without `time.contact`.
///
/// Range: `r_c = range_edges h`, `h` the mean edge length of the initial objects and walls
/// (default `range_edges` = [`crate::config::run::DEFAULT_CONTACT_RANGE_EDGES`]). Strength: `contact_strength_j`
/// if given; otherwise `eps = k r_c^2/2` with `k = mu h/tau_min`, `tau_min` the shortest relaxation time of
/// all force laws at the initial state (the Euler stability limits of [`crate::scene::stability`]). The
/// pair stiffness at the cut-off, `phi''(r_c) = 2 eps/r_c^2 = k`, is then that of the stiffest law. This
/// default is a scaling choice of this code, not a published value (the seed thesis gives none). The pair
/// stiffness grows as `d^-4` below the cut-off (32 k at `r_c/2`), so the adaptive step adds the contact
/// limit at the smallest gap in range ([`crate::scene::stability::contact_time_step`]) to the laws' limits.
fn contact_law(
    scene: &SceneConfig,
    sim: &Simulation<'_>,
    settings: Option<crate::config::run::ContactSettings>,
) -> Result<Option<ContactRepulsion>> {
    let Some(settings) = settings else {
        return Ok(None);
    };
    let bad = |e: MechanicsError| RunError::BadScene {
        field: "time.contact".into(),
        message: e.to_string(),
    };
    let meshes: Vec<&TriMesh> = scene
        .objects
        .iter()
        .map(|o| &o.mesh)
        .chain(&sim.walls)
        .collect();
    let periodic = match scene.domain {
        crate::config::Domain::Periodic { lengths } => {
            Some(crate::mechanics::spatial::PeriodicBox::new(lengths).map_err(bad)?)
        }
        crate::config::Domain::FreeSpace => None,
    };
    let h = crate::mechanics::spatial::mean_edge_length(&meshes, periodic.as_ref());
    let strength = match settings.strength {
        Some(e) => e,
        None => {
            let mut rate: f64 = 0.0;
            for (k, (o, m)) in scene.objects.iter().zip(&sim.models).enumerate() {
                rate = rate.max(m.fastest_rate(k, &o.mesh)?);
            }
            if !(rate.is_finite() && rate > 0.0) {
                return Err(RunError::BadScene {
                    field: "time.contact_strength_j".into(),
                    message:
                        "no force law sets a stiffness for the default contact strength; give \
                              contact_strength_j (J)"
                            .into(),
                });
            }
            let r_c = settings.range_edges * h;
            0.5 * rate * h * r_c * r_c
        }
    };
    let law = ContactRepulsion::from_edge_length(strength, settings.range_edges, &meshes, periodic)
        .map_err(bad)?;
    tracing::info!(
        range = law.range(),
        strength = law.strength(),
        "run: contact repulsion between objects and with walls"
    );
    Ok(Some(law))
}

fn refuse_coarse_meshes(scene: &SceneConfig) -> Result<()> {
    for (k, o) in scene.objects.iter().enumerate() {
        let deformable = !matches!(o.physics, Some(ObjectPhysics::Rigid { .. }) | None);
        if let Some(level) = o.level
            && deformable
            && level < MIN_DYNAMIC_LEVEL
        {
            return Err(RunError::BadScene {
                field: format!("objects[{k}].mesh.level = {level}"),
                message: format!(
                    "`hemobim run` needs level >= {MIN_DYNAMIC_LEVEL} (42 vertices or more) for a deformable \
                     object: on the 12-vertex icosahedron the stability limits of the force laws overestimate \
                     the stable step by up to 3.8x; rigid particles may use level 0"
                ),
            });
        }
    }
    Ok(())
}

/// The adaptive time step (internal time `T0`) that `hemobim run` takes for object `object` of a scene
/// whose vertices are at `vertices` (internal lengths) at time `t`: the stability limits of its active
/// force laws by the calibrated mode analysis of [`crate::scene::stability`] (shear `mu h/kappa_S`, bending
/// `mu h^3/kappa_B`, tension `mu h/gamma`, the vesicle's area penalty), combined as `1/sum(1/dt_l)`, with
/// `h` the shortest edge and the constants for `method` at `safety` in (0, 1]; bubbles add 32 steps per
/// drive period and the stiffness of the gas-pressure law. `index` is the object's index in the scene
/// (for messages). Infinite for a rigid particle. The reference state of the elastic laws is
/// `object.mesh`, as in a run.
pub fn stable_step(
    index: usize,
    object: &ObjectConfig,
    vertices: &[[f64; 3]],
    method: Method,
    safety: f64,
    t: f64,
) -> Result<f64> {
    let model = ObjectModel::new(index, object)?;
    if vertices.len() != object.mesh.vertices.len() {
        return Err(RunError::BadScene {
            field: format!("objects[{index}] vertices"),
            message: format!(
                "{} positions given, the object's mesh has {} vertices",
                vertices.len(),
                object.mesh.vertices.len()
            ),
        });
    }
    let mesh = TriMesh::new(vertices.to_vec(), object.mesh.faces.clone());
    model.stable_step(index, &mesh, method, safety, t)
}

/// Runs `scene` to its end, writing frames, observables and checkpoints (module docs).
pub fn run_scene(scene: &SceneConfig, options: &RunOptions) -> Result<RunSummary> {
    run_scene_with(scene, options, None)
}

/// [`run_scene`] over the ranks of `comm` (a collective; every rank passes the same scene): the solve is
/// distributed ([`crate::parallel`]) when there is more than one rank; the state is replicated and
/// advanced identically on every rank; frames, observables and checkpoints are written by rank 0 only
/// (its writes agreed with the other ranks, so that a failed write stops all). A periodic box is
/// required on more than one rank.
pub fn run_scene_on(
    comm: &dyn hemobim_fmm::comm::Comm,
    scene: &SceneConfig,
    options: &RunOptions,
) -> Result<RunSummary> {
    if comm.size() > 1 && matches!(scene.domain, Domain::FreeSpace) {
        return Err(RunError::BadScene {
            field: "domain.kind".into(),
            message: format!(
                "\"free_space\" on {} MPI ranks: the distributed solver needs a periodic box (its far field \
                 is the distributed spectral Ewald sum); run free-space scenes on one rank with threads",
                comm.size()
            ),
        });
    }
    run_scene_with(scene, options, Some(comm))
}

fn run_scene_with(
    scene: &SceneConfig,
    options: &RunOptions,
    comm: Option<&dyn hemobim_fmm::comm::Comm>,
) -> Result<RunSummary> {
    // Everything a run needs, checked before any computation.
    if scene.objects.is_empty() {
        return Err(RunError::BadScene {
            field: "objects".into(),
            message: "`hemobim run` needs at least one object".into(),
        });
    }
    let Some(time) = scene.run.time else {
        return Err(RunError::BadScene {
            field: "time".into(),
            message:
                "`hemobim run` needs a [time] table (integrator, dt_s or safety, t_end_s or steps)"
                    .into(),
        });
    };
    let output = match (&scene.run.output, &options.out) {
        (Some(o), Some(dir)) => OutputConfig {
            folder: dir.clone(),
            ..o.clone()
        },
        (Some(o), None) => o.clone(),
        (None, Some(dir)) => OutputConfig {
            folder: dir.clone(),
            frame_every: 10,
            observables_every: 1,
            checkpoint_every: 100,
            format: FrameFormat::Vtk,
        },
        (None, None) => {
            return Err(RunError::BadScene {
                field: "output".into(),
                message: "`hemobim run` needs an [output] table with `folder`, or --out DIR".into(),
            });
        }
    };
    let (background, domain) = flow_and_domain(scene)?;
    refuse_coarse_meshes(scene)?;
    let models = scene
        .objects
        .iter()
        .enumerate()
        .map(|(k, o)| ObjectModel::new(k, o))
        .collect::<Result<Vec<_>>>()?;
    let sim = Simulation {
        scene,
        models,
        background,
        domain,
        walls: scene.walls.iter().map(|w| w.mesh.clone()).collect(),
        // Exact GMRES products in runs: the distributed solver (`crate::parallel`) has no relaxed Ewald
        // plans yet, and a run must give the same result on any number of ranks to round-off (issue 7).
        options: SolverOptions {
            tolerance: scene.run.tolerance,
            relaxation: false,
            ..SolverOptions::default()
        },
        evaluations: std::cell::Cell::new(0),
        comm,
        contact: None,
        free_space_plan: std::cell::RefCell::new(None),
    };
    let mut sim = sim;
    sim.contact = contact_law(scene, &sim, time.contact)?;
    integrate(&sim, &time, output, options)
}

/// `local` on one rank; over several, the outcome agreed by every rank (the same error on every rank when
/// any failed, naming the ranks).
fn agree_all<T>(comm: Option<&dyn hemobim_fmm::comm::Comm>, local: Result<T>) -> Result<T> {
    match comm {
        Some(c) if c.size() > 1 => Ok(crate::parallel::agreed(c, local)?),
        _ => local,
    }
}

/// The time loop.
fn integrate(
    sim: &Simulation<'_>,
    time: &TimeConfig,
    output: OutputConfig,
    options: &RunOptions,
) -> Result<RunSummary> {
    let scene = sim.scene;
    let method = method_of(time.integrator);
    let t_scale = scene.units.time_s;
    let folder = output.folder.clone();
    let root = sim.comm.is_none_or(|c| c.rank() == 0);
    // Fixed steps: dt from the config, adjusted so that n equal steps reach t_end; time = step * dt.
    let (fixed_dt, total_steps) = match (time.step, time.stop) {
        (TimeStep::Fixed(dt), Stop::Steps(n)) => (Some(dt), Some(n)),
        (TimeStep::Fixed(dt), Stop::Time(t_end)) => {
            let n = ((t_end / dt) - 1e-9).ceil().max(1.0) as u64;
            (Some(t_end / n as f64), Some(n))
        }
        (TimeStep::Adaptive { .. }, Stop::Steps(n)) => (None, Some(n)),
        (TimeStep::Adaptive { .. }, Stop::Time(_)) => (None, None),
    };
    if let Some(dt) = fixed_dt.filter(|_| !time.allow_unstable_dt) {
        // Before any output or computation: a fixed step above the stability limit is bad input.
        let meshes: Vec<TriMesh> = scene.objects.iter().map(|o| o.mesh.clone()).collect();
        check_fixed_step(&sim.models, &meshes, method, dt, 0.0, t_scale)?;
    }
    let made = if root {
        std::fs::create_dir_all(folder.join("frames")).map_err(io_err(&folder))
    } else {
        Ok(())
    };
    agree_all(sim.comm, made)?;
    let shear_rate = match sim.background {
        BackgroundFlow::Linear { gradient }
            if gradient[0][1] != 0.0 && {
                let mut others = gradient;
                others[0][1] = 0.0;
                others.iter().flatten().all(|g| *g == 0.0)
            } =>
        {
            Some(gradient[0][1])
        }
        _ => None,
    };
    let columns = columns(&sim.models, shear_rate.is_some(), sim.contact.is_some());
    let ck_path = folder.join("checkpoint.hcp");
    let obs_path = folder.join("observables.csv");

    let initial = SceneState {
        objects: scene
            .objects
            .iter()
            .map(|o| o.mesh.vertices.clone())
            .collect(),
        references: scene
            .objects
            .iter()
            .zip(&sim.models)
            .map(|(o, m)| m.initial_references(&o.mesh.vertices))
            .collect(),
        scalars: Vec::new(),
    };
    let mut ctrl = ControllerState::new(0.0);
    if options.resume.is_some() && options.start_from.is_some() {
        return Err(RunError::BadScene {
            field: "--start-from".into(),
            message: "cannot be combined with --resume: resume continues this scene's own run, start-from \
                      begins a new one from another scene's state"
                .into(),
        });
    }
    let (mut y, mut t, mut step, resumed) = match &options.resume {
        None if options.start_from.is_some() => {
            let from = options.start_from.as_ref().expect("checked");
            let c = read_checkpoint(&from.checkpoint)?;
            let bad = |message: String| RunError::Resume {
                path: from.checkpoint.clone(),
                message,
            };
            if c.references.iter().any(|r| !r.is_empty()) {
                return Err(bad(
                    "it holds ALE reference points; --start-from moves material meshes only \
                                (the transfer of ALE reference points is not implemented)"
                        .into(),
                ));
            }
            let objects = crate::scene::remesh::transfer_positions(&from.scene, &c.objects, scene)
                .map_err(|e| RunError::BadScene {
                    field: e.field,
                    message: format!(
                        "{} (starting from {})",
                        e.message,
                        from.checkpoint.display()
                    ),
                })?;
            tracing::info!(
                step = c.step,
                time_s = c.time * t_scale,
                "run: starting from {} (a run of {}) on this scene's meshes",
                from.checkpoint.display(),
                from.scene.origin.display()
            );
            (
                SceneState {
                    objects,
                    references: initial.references.clone(),
                    scalars: Vec::new(),
                },
                c.time,
                0,
                false,
            )
        }
        None => (initial.clone(), 0.0, 0u64, false),
        Some(path) => {
            let c = read_checkpoint(path)?;
            let shapes_match = c.objects.len() == initial.objects.len()
                && c.objects
                    .iter()
                    .zip(&initial.objects)
                    .all(|(a, b)| a.len() == b.len());
            let references_match = c.references.len() == initial.references.len()
                && c.references
                    .iter()
                    .zip(&initial.references)
                    .all(|(a, b)| a.len() == b.len());
            if shapes_match && !references_match {
                return Err(RunError::Resume {
                    path: path.clone(),
                    message: format!(
                        "it holds ALE reference points for {:?} vertices per object, the scene needs {:?} \
                         (an object's mesh_motion differs between the checkpoint's run and this scene)",
                        c.references.iter().map(Vec::len).collect::<Vec<_>>(),
                        initial.references.iter().map(Vec::len).collect::<Vec<_>>()
                    ),
                });
            }
            if !shapes_match {
                return Err(RunError::Resume {
                    path: path.clone(),
                    message: format!(
                        "it holds {} objects with vertex counts {:?}, the scene {} with {:?}",
                        c.objects.len(),
                        c.objects.iter().map(Vec::len).collect::<Vec<_>>(),
                        initial.objects.len(),
                        initial.objects.iter().map(Vec::len).collect::<Vec<_>>()
                    ),
                });
            }
            ctrl = ControllerState {
                dt: c.controller.dt,
                accepted: c.controller.accepted,
                rejected: c.controller.rejected,
                last_error_norm: c.controller.last_error_norm,
            };
            tracing::info!(
                step = c.step,
                time_s = c.time * t_scale,
                "run: resuming from {}",
                path.display()
            );
            (
                SceneState {
                    objects: c.objects,
                    references: c.references,
                    scalars: Vec::new(),
                },
                c.time,
                c.step,
                true,
            )
        }
    };
    // Rank 0 writes the outputs; its failure to open them is agreed with every rank.
    let made = (|| -> Result<Outputs> {
        let observables = if resumed {
            ObservablesWriter::resume(&obs_path, &columns, t * t_scale)?
        } else {
            let mut comments = vec![format!(
                "hemobim run {}: observables; lengths in um, velocities in m/s, energies in J",
                scene.origin.display()
            )];
            if let Some(from) = &options.start_from {
                comments.push(format!(
                    "started at t = {:e} s from {} (a run of {}) on this scene's meshes",
                    t * t_scale,
                    from.checkpoint.display(),
                    from.scene.origin.display()
                ));
            }
            let comments: Vec<&str> = comments.iter().map(String::as_str).collect();
            ObservablesWriter::create(&obs_path, &columns, &comments)?
        };
        let pvd = if resumed && output.format == FrameFormat::Vtk {
            read_pvd(&folder.join("scene.pvd"), t * t_scale)?
        } else {
            Vec::new()
        };
        let n_parts = sim.models.len();
        let frames = pvd.len() / n_parts.max(1);
        #[cfg(feature = "hdf5")]
        let h5 = match output.format {
            FrameFormat::Vtk => None,
            FrameFormat::Hdf5 => Some(hdf5_frames(&folder, resumed, t * t_scale, scene)?),
        };
        #[cfg(feature = "hdf5")]
        let frames = h5.as_ref().map_or(frames, |h| h.frames());
        Ok(Outputs {
            folder: folder.clone(),
            frames,
            #[cfg(feature = "hdf5")]
            h5,
            pvd,
            observables,
            config: output.clone(),
            shear_rate,
        })
    })();
    let made = if root { made.map(Some) } else { Ok(None) };
    let mut out = agree_all(sim.comm, made)?;

    let t_end = match time.stop {
        Stop::Time(te) => Some(te),
        Stop::Steps(_) => None,
    };

    let mut guard = StepGuard::new(
        sim.models.iter().map(|m| m.faces.clone()).collect(),
        initial.objects.clone(),
    )
    .map_err(|e| RunError::Step {
        step,
        time_s: t * t_scale,
        message: e.to_string(),
    })?
    .with_intersection_check(Box::new(Intersections {
        faces: sim.models.iter().map(|m| m.faces.clone()).collect(),
        walls: sim.walls.clone(),
        periodic: match &sim.domain {
            BimDomain::Periodic { bx, .. } => Some(
                crate::mechanics::spatial::PeriodicBox::new(bx.lengths).map_err(|e| {
                    RunError::BadScene {
                        field: "domain.lengths".into(),
                        message: e.to_string(),
                    }
                })?,
            ),
            BimDomain::FreeSpace => None,
        },
    }));

    let bar = if options.progress && root {
        match total_steps {
            Some(n) => indicatif::ProgressBar::new(n),
            None => indicatif::ProgressBar::new(1000),
        }
    } else {
        indicatif::ProgressBar::hidden()
    };
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{elapsed_precise} [{bar:40}] {pos}/{len} {msg} (ETA {eta})",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let progress = |step: u64, t: f64| match (total_steps, t_end) {
        (Some(_), _) => step,
        (None, Some(te)) => ((t / te) * 1000.0).min(1000.0) as u64,
        (None, None) => 0,
    };
    bar.set_position(progress(step, t));

    let embedded = match time.error_control {
        None => None,
        Some(ec) => Some(
            AdaptiveSettings::new(ec.rtol, ec.atol, ec.dt_min, f64::INFINITY).map_err(|e| {
                RunError::BadScene {
                    field: "time.error_tolerance_um".into(),
                    message: e.to_string(),
                }
            })?,
        ),
    };
    let mut last_dt = fixed_dt.unwrap_or(0.0);
    let mut first_iteration = true;
    let mut step_wall = 0.0;
    loop {
        let done = match (total_steps, t_end) {
            (Some(n), _) => step >= n,
            (None, Some(te)) => t >= te * (1.0 - 1e-12),
            (None, None) => true,
        };
        let started = Instant::now();
        // The controller as it was at (t, y), for the failure checkpoint.
        let ctrl_now = ctrl;
        let failure = |e: RunError, y: &SceneState| -> RunError {
            if !root {
                return e;
            }
            let path = folder.join("failure.hcp");
            match write_checkpoint(&path, &checkpoint_of(t, step, last_dt, &ctrl_now, y)) {
                Ok(()) => {
                    tracing::error!("run: failed; the last good state is in {}", path.display())
                }
                Err(w) => {
                    tracing::error!("run: failed, and the last state could not be saved: {w}")
                }
            }
            e
        };
        let eval = match sim.evaluate(t, &y) {
            Ok(e) => e,
            Err(e) => {
                return Err(failure(
                    RunError::Step {
                        step,
                        time_s: t * t_scale,
                        message: e.to_string(),
                    },
                    &y,
                ));
            }
        };
        // Outputs due at this step (skipped on the first step of a resumed run: written before its checkpoint).
        let written = (|| -> Result<()> {
            let Some(out) = out.as_mut() else {
                return Ok(());
            };
            if resumed && first_iteration {
                return Ok(());
            }
            if step % out.config.frame_every == 0 || done {
                out.frame(scene, &sim.models, t * t_scale, &y, &eval)?;
            }
            if step % out.config.observables_every == 0 || done {
                out.row(
                    scene,
                    &sim.models,
                    [t * t_scale, step as f64, last_dt * t_scale],
                    &y,
                    &eval,
                    step_wall,
                )?;
            }
            if (step % out.config.checkpoint_every == 0 && step > 0) || done {
                write_checkpoint(&ck_path, &checkpoint_of(t, step, last_dt, &ctrl, &y))?;
            }
            Ok(())
        })();
        agree_all(sim.comm, written)?;
        first_iteration = false;
        if done {
            break;
        }
        let dt = match (fixed_dt, time.step) {
            (Some(dt), _) => dt,
            (None, TimeStep::Adaptive { safety }) => {
                let meshes = sim.meshes(&y);
                let mut limits = Vec::new();
                for (k, (m, model)) in meshes.iter().zip(&sim.models).enumerate() {
                    limits.push(
                        model
                            .stable_step(k, m, method, safety, t)
                            .map_err(|e| failure(e, &y))?,
                    );
                }
                let mut dt = limits.iter().copied().fold(f64::INFINITY, f64::min);
                if let Some(c) = eval.contact.filter(|c| c.pairs > 0) {
                    // The pair's rate adds to the fastest object's: dt = 1/(1/dt + 1/dt_contact).
                    let dt_c = sim
                        .contact_step(&meshes, c, method, safety)
                        .map_err(|e| failure(e, &y))?;
                    dt = combined_time_step(&[dt, dt_c]).map_err(|e| {
                        failure(
                            RunError::Step {
                                step,
                                time_s: t * t_scale,
                                message: format!("contact stability limit: {e}"),
                            },
                            &y,
                        )
                    })?;
                }
                if let Some(te) = t_end {
                    dt = dt.min(te - t);
                }
                if !(dt > 0.0 && (dt.is_finite() || embedded.is_some())) {
                    return Err(failure(
                        RunError::Step {
                            step,
                            time_s: t * t_scale,
                            message: format!(
                                "no finite stability limit (dt = {dt:e}): the objects have no force law that \
                                 bounds the step; give [time] dt_s"
                            ),
                        },
                        &y,
                    ));
                }
                dt
            }
            (None, TimeStep::Fixed(dt)) => dt,
        };
        let mut velocity = |t: f64, s: &SceneState| sim.velocity(t, s);
        let stepped = match &embedded {
            None => rk_step(method, t, &y, dt, Some(&eval.mesh_velocity), &mut velocity).map(|s| {
                ctrl = ControllerState {
                    dt,
                    accepted: step + 1,
                    rejected: 0,
                    last_error_norm: 0.0,
                };
                (s.y, dt)
            }),
            Some(settings) => {
                if ctrl.dt <= 0.0 {
                    // The first proposal: the stability limit (the controller shrinks it if too large).
                    ctrl.dt = if dt.is_finite() { dt } else { settings.dt_min };
                }
                let horizon = t_end.unwrap_or(f64::MAX);
                adaptive_step(
                    method,
                    settings,
                    &mut ctrl,
                    t,
                    &y,
                    horizon,
                    dt,
                    Some(&eval.mesh_velocity),
                    &mut velocity,
                )
                .map(|a| (a.y, a.dt))
            }
        };
        let (mut next, dt) = match stepped {
            Ok(s) => s,
            Err(e) => {
                return Err(failure(
                    RunError::Step {
                        step,
                        time_s: t * t_scale,
                        message: e.to_string(),
                    },
                    &y,
                ));
            }
        };
        let t_next = match fixed_dt {
            Some(dt) => (step + 1) as f64 * dt,
            None => t + dt,
        };
        // ALE reference points back onto their stress-free surfaces (a second-order drift per step).
        match sim.references(&next) {
            Ok(r) => next.references = r,
            Err(e) => {
                return Err(failure(
                    RunError::Step {
                        step,
                        time_s: t * t_scale,
                        message: e.to_string(),
                    },
                    &y,
                ));
            }
        }
        if time.volume_correction {
            for (k, (x, model)) in next.objects.iter_mut().zip(&sim.models).enumerate() {
                let Some(target) = model.target_volume(t_next) else {
                    continue;
                };
                let mut mesh = TriMesh::new(std::mem::take(x), model.faces.clone());
                let r = correct_volume(&mut mesh, target, VOLUME_CORRECTION_TOLERANCE);
                *x = mesh.vertices;
                if let Err(e) = r {
                    return Err(failure(
                        RunError::Mechanics {
                            object: k,
                            name: model.name.clone(),
                            source: e,
                        },
                        &y,
                    ));
                }
            }
        }
        if let Err(e) = guard.check_step(t_next, &y, &next, None) {
            return Err(failure(
                RunError::Step {
                    step,
                    time_s: t * t_scale,
                    message: e.to_string(),
                },
                &y,
            ));
        }
        y = next;
        t = t_next;
        step += 1;
        last_dt = dt;
        step_wall = started.elapsed().as_secs_f64();
        bar.set_position(progress(step, t));
        bar.set_message(format!("t = {:.3e} s", t * t_scale));
        tracing::debug!(step, time_s = t * t_scale, wall_s = step_wall, "run: step");
    }
    bar.finish_and_clear();
    tracing::info!(
        steps = step,
        time_s = t * t_scale,
        frames = out.as_ref().map_or(0, |o| o.frames),
        "run: done; outputs in {}",
        folder.display()
    );
    Ok(RunSummary {
        folder,
        steps: step,
        time_s: t * t_scale,
        positions: y.objects,
        frames: out.as_ref().map_or(0, |o| o.frames),
    })
}

/// One object's frame for the HDF5 file: positions (um), velocity (m/s), traction jump (Pa), H (1/um),
/// per-vertex elastic and bending energy (J).
#[cfg(feature = "hdf5")]
type Hdf5Part = (
    TriMesh,
    Vec<[f64; 3]>,
    Vec<[f64; 3]>,
    Vec<f64>,
    Vec<f64>,
    Vec<f64>,
);

/// The HDF5 frame file `frames.h5` of a run (feature `hdf5`, [`crate::io::hdf5`]): created, or on resume
/// reopened with the frames after the checkpoint's time `t_s` dropped.
#[cfg(feature = "hdf5")]
fn hdf5_frames(
    folder: &Path,
    resumed: bool,
    t_s: f64,
    scene: &SceneConfig,
) -> Result<crate::io::hdf5::FrameFile> {
    use crate::io::hdf5::FrameFile;
    let path = folder.join("frames.h5");
    if resumed {
        return FrameFile::resume(&path, t_s).map_err(|e| RunError::Resume {
            path: path.clone(),
            message: e.to_string(),
        });
    }
    let origin = scene.origin.display().to_string();
    let units = [
        ("time_unit", "s"),
        ("length_unit", "um"),
        ("scene", origin.as_str()),
    ];
    FrameFile::create(&path, &units).map_err(|e| RunError::Output {
        path,
        source: std::io::Error::other(e),
    })
}

/// Appends one frame (the same point fields as the `.vtp` frames) to the HDF5 frame file.
#[cfg(feature = "hdf5")]
fn hdf5_frame(
    h5: &mut crate::io::hdf5::FrameFile,
    models: &[ObjectModel],
    t_s: f64,
    parts: &[Hdf5Part],
) -> Result<()> {
    let fields: Vec<[(&str, Field); 5]> = parts
        .iter()
        .map(|(_, vel, tj, h, w_el, w_b)| {
            [
                ("velocity_m_per_s", Field::Vector(vel)),
                ("traction_jump_pa", Field::Vector(tj)),
                ("mean_curvature_per_um", Field::Scalar(h)),
                ("elastic_energy_j", Field::Scalar(w_el)),
                ("bending_energy_j", Field::Scalar(w_b)),
            ]
        })
        .collect();
    let frame: Vec<crate::io::hdf5::FramePart> = models
        .iter()
        .zip(parts)
        .zip(&fields)
        .map(|((m, (mesh, ..)), f)| crate::io::hdf5::FramePart {
            name: &m.name,
            mesh,
            point_data: f,
        })
        .collect();
    match h5.write_frame(t_s, &frame) {
        Ok(_) => Ok(()),
        Err(e) => Err(RunError::Output {
            path: h5.path().to_path_buf(),
            source: std::io::Error::other(e),
        }),
    }
}
