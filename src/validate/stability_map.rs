//! The stable-time-step map: for each force law (Skalak, neo-Hookean, Helfrich bending, surface tension)
//! and explicit integrator (Euler, Heun's RK2, RK4), the largest stable fixed step against mesh level,
//! found by bisection on short runs, beside the step that `hemobim run` picks adaptively.
//!
//! # The trial
//!
//! A sphere of radius `a = 1` (icosphere of the level) in fluid of viscosity `mu = 1` at rest, `lambda = 1`,
//! so that the velocity is explicit, `u = -N Delta f/(8 pi mu)` ([`crate::bim::solve_dense`]). The
//! sphere is the force-free state of each law (the stress-free reference of the elastic laws, an
//! equilibrium of bending with `H0 = 0` and of tension), and the initial state is the sphere with every
//! vertex moved along its normal by `1e-3 h xi_i`, `xi_i` uniform in `[-1, 1]` (ChaCha8, seed 6), `h` the
//! shortest edge. The linearised dynamics relaxes every mode; a step `dt` is *stable* when, after `steps`
//! fixed steps, the largest vertex speed is below its initial value and every value is finite. Above the
//! limit the finest modes, which carry most of the initial speed, grow by `|R(z)|^steps` with the
//! method's amplification factor `R`, so the criterion separates the two sides to within the bisection's
//! resolution once `|R|^steps` is well away from 1; close to the limit (`|R| = 1 + delta`) a run of
//! `steps` steps cannot see growth below about `1/steps`, which biases the found step up by a few per cent
//! (the registry uses 20 steps).
//!
//! # The search
//!
//! Start at the mode-analysis limit `dt_mode` ([`mode_step`]: [`crate::scene::stability`], safety 1, without
//! the calibration the map itself motivates); double (or halve)
//! until the bracket `[stable, unstable]` is found, then `bisections` geometric bisections: the bracket
//! ratio is `2^(1/2^bisections)` (4 bisections: 4.4 %).
//!
//! # The adaptive step
//!
//! `dt_adaptive` is what `hemobim run` takes for that law: [`crate::scene::run::stable_step`] at the scene's
//! default safety ([`DEFAULT_SAFETY`]) for an object of the run's schema carrying that law on the trial's
//! perturbed sphere ([`run_adaptive_step`]): a capsule (Skalak or neo-Hookean, `G_s = 1`), a capsule with
//! bending `kappa_B = 1` and a negligible shear modulus (`1e-12`: its limit, `1e12` times the bending one at
//! level 2, moves the combined step by `1e-12` relative), and a drop of tension 1; every one with
//! `lambda = 1`. It agrees with the calibrated formula [`adaptive_step`] (`tests/validate_quick.rs` holds
//! it to 1e-9 on the unperturbed sphere). The map shows `dt_adaptive <= dt_stable`.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::error::{Result, ValidateError};
use crate::bim::{
    BackgroundFlow, Domain as BimDomain, Object, ObjectKind, Scene, SolverOptions, solve_dense,
};
use crate::mechanics::bending::{BendingLaw, CotangentStrongBending, HelfrichParams};
use crate::mechanics::elastic::ElasticMembrane;
use crate::mechanics::shell::{BubbleShell, TensionLaw};
use crate::mechanics::{ForceLaw, SurfaceForce};
use crate::mesh::{TriMesh, icosphere};
use crate::scene::SceneState;
use crate::scene::integrate::{Method, rk_step};
use crate::scene::stability::{
    DEFAULT_SAFETY, StabilityConstants, bending_time_step, shear_time_step, shortest_edge,
    tension_time_step,
};

/// Skalak area ratio `C` of the map (as in `configs/quickstart.toml`).
pub const SKALAK_AREA_RATIO: f64 = 10.0;

/// The force laws of the map, each with modulus 1 in internal units (`G_s`, `kappa_B`, `gamma`); the
/// limits scale as 1/modulus, so the ratios to the mode analysis do not depend on it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MapLaw {
    /// Skalak, `G_s = 1`, `C` = [`SKALAK_AREA_RATIO`].
    Skalak,
    /// Neo-Hookean, `G_s = 1`.
    NeoHookean,
    /// Helfrich bending (method C), `kappa_B = 1`, `H0 = 0`.
    Bending,
    /// Constant surface tension `gamma = 1`.
    Tension,
}

impl MapLaw {
    /// Every law, in the report's order.
    pub const ALL: [MapLaw; 4] = [
        MapLaw::Skalak,
        MapLaw::NeoHookean,
        MapLaw::Bending,
        MapLaw::Tension,
    ];

    /// The name in the report.
    pub fn name(self) -> &'static str {
        match self {
            MapLaw::Skalak => "skalak",
            MapLaw::NeoHookean => "neo_hookean",
            MapLaw::Bending => "bending",
            MapLaw::Tension => "tension",
        }
    }
}

/// The integrators of the map (those of `[time] integrator`).
pub const MAP_METHODS: [Method; 3] = [Method::Euler, Method::Heun, Method::Rk4];

/// One point of the map.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MapEntry {
    /// The law.
    pub law: MapLaw,
    /// The integrator.
    pub method: Method,
    /// Icosphere level.
    pub level: u32,
    /// Shortest edge `h` (radius 1).
    pub h: f64,
    /// Largest step found stable (internal time, `mu a/modulus` units).
    pub dt_stable: f64,
    /// Smallest step found unstable.
    pub dt_unstable: f64,
    /// The mode-analysis limit at safety 1.
    pub dt_mode: f64,
    /// The step `hemobim run` takes adaptively at [`DEFAULT_SAFETY`].
    pub dt_adaptive: f64,
}

struct Trial {
    law: MapLaw,
    method: Method,
    reference: TriMesh,
    start: Vec<[f64; 3]>,
    elastic: Option<Box<dyn ForceLaw>>,
}

fn fail(what: &str, e: impl std::fmt::Display) -> ValidateError {
    ValidateError::StabilityMap {
        what: what.into(),
        message: e.to_string(),
    }
}

impl Trial {
    fn new(law: MapLaw, method: Method, level: u32) -> Result<Self> {
        let what = format!("{} {} level {level}", law.name(), method.name());
        let reference = icosphere(level, 1.0).map_err(|e| fail(&what, e))?;
        let h = shortest_edge(&reference).map_err(|e| fail(&what, e))?;
        let normals = reference.vertex_normals();
        let mut rng = ChaCha8Rng::seed_from_u64(6);
        let start = reference
            .vertices
            .iter()
            .zip(&normals)
            .map(|(x, n)| {
                let s = 1e-3 * h * rng.gen_range(-1.0..=1.0);
                [x[0] + s * n[0], x[1] + s * n[1], x[2] + s * n[2]]
            })
            .collect();
        let elastic = match law {
            MapLaw::Skalak => Some(Box::new(
                ElasticMembrane::skalak(&reference, 1.0, SKALAK_AREA_RATIO)
                    .map_err(|e| fail(&what, e))?,
            ) as Box<dyn ForceLaw>),
            MapLaw::NeoHookean => Some(Box::new(
                ElasticMembrane::neo_hookean(&reference, 1.0).map_err(|e| fail(&what, e))?,
            ) as Box<dyn ForceLaw>),
            _ => None,
        };
        Ok(Self {
            law,
            method,
            reference,
            start,
            elastic,
        })
    }

    fn what(&self) -> String {
        format!(
            "{} {} ({} vertices)",
            self.law.name(),
            self.method.name(),
            self.reference.vertices.len()
        )
    }

    fn velocity(&self, x: &[[f64; 3]]) -> std::result::Result<Vec<[f64; 3]>, String> {
        let mesh = TriMesh::new(x.to_vec(), self.reference.faces.clone());
        let force: SurfaceForce = match self.law {
            MapLaw::Skalak | MapLaw::NeoHookean => match &self.elastic {
                Some(e) => e.forces(&mesh).map_err(|e| e.to_string())?,
                None => return Err("elastic law missing".into()),
            },
            MapLaw::Bending => {
                CotangentStrongBending::new(
                    HelfrichParams::new(1.0, 0.0).map_err(|e| e.to_string())?,
                )
                .evaluate(&mesh)
                .map_err(|e| e.to_string())?
                .force
            }
            MapLaw::Tension => {
                BubbleShell::new(TensionLaw::Constant(1.0), 0.0)
                    .and_then(|s| s.evaluate(&mesh, 0.0))
                    .map_err(|e| e.to_string())?
                    .force
            }
        };
        let tj = force
            .traction_jump(&mesh.mixed_areas())
            .map_err(|e| e.to_string())?;
        let scene = Scene {
            objects: vec![Object {
                mesh: &mesh,
                kind: ObjectKind::Capsule {
                    viscosity_ratio: 1.0,
                },
                traction_jump: tj,
            }],
            viscosity: 1.0,
            background: BackgroundFlow::None,
            domain: BimDomain::FreeSpace,
        };
        let options = SolverOptions {
            tolerance: 1e-4,
            ..SolverOptions::default()
        };
        let solution =
            tracing::subscriber::with_default(tracing::subscriber::NoSubscriber::default(), || {
                solve_dense(&scene, &options)
            })
            .map_err(|e| e.to_string())?;
        solution
            .velocity
            .into_iter()
            .next()
            .ok_or_else(|| "no velocity".to_string())
    }

    /// Whether `steps` fixed steps of `dt` from the perturbed sphere keep the speed below its start.
    fn stable(&self, dt: f64, steps: usize) -> Result<bool> {
        let speed = |u: &[[f64; 3]]| {
            u.iter()
                .map(|v| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt())
                .fold(
                    0.0_f64,
                    |m, s| if s.is_nan() { f64::INFINITY } else { m.max(s) },
                )
        };
        let u0 = self
            .velocity(&self.start)
            .map_err(|e| fail(&self.what(), format!("initial velocity: {e}")))?;
        let s0 = speed(&u0);
        let mut y = SceneState {
            objects: vec![self.start.clone()],
            references: Vec::new(),
            scalars: Vec::new(),
        };
        #[derive(Debug)]
        struct StepFailed(String);
        impl std::fmt::Display for StepFailed {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str(&self.0)
            }
        }
        impl std::error::Error for StepFailed {}
        let mut velocity =
            |_t: f64, s: &SceneState| -> std::result::Result<SceneState, StepFailed> {
                if s.objects[0].iter().flatten().any(|c| !c.is_finite()) {
                    return Err(StepFailed("non-finite positions".into()));
                }
                Ok(SceneState {
                    objects: vec![self.velocity(&s.objects[0]).map_err(StepFailed)?],
                    references: Vec::new(),
                    scalars: Vec::new(),
                })
            };
        for n in 0..steps {
            match rk_step(self.method, n as f64 * dt, &y, dt, None, &mut velocity) {
                Ok(s) => y = s.y,
                // A force law that fails on the grown perturbation (degenerate or inverted triangles) is
                // the instability seen early.
                Err(_) => return Ok(false),
            }
        }
        match self.velocity(&y.objects[0]) {
            Ok(u) => Ok(speed(&u) < s0),
            Err(_) => Ok(false),
        }
    }
}

/// The step `hemobim run` takes for `law` on a mesh with shortest edge `h` at safety `safety`: the
/// calibrated limit ([`StabilityConstants::calibrated`], module docs).
pub fn adaptive_step(law: MapLaw, method: Method, h: f64, safety: f64) -> Result<f64> {
    let what = format!("{} {}", law.name(), method.name());
    let c = StabilityConstants::calibrated(method, 1.0, safety).map_err(|e| fail(&what, e))?;
    law_step(law, c, h).map_err(|e| fail(&what, e))
}

/// The flat-membrane mode-analysis limit of `law` on a mesh with shortest edge `h` (safety 1, no
/// calibration): the `dt_mode` of the map.
pub fn mode_step(law: MapLaw, method: Method, h: f64) -> Result<f64> {
    let what = format!("{} {}", law.name(), method.name());
    let c = StabilityConstants::from_mode_analysis(method, 1.0, 1.0).map_err(|e| fail(&what, e))?;
    law_step(law, c, h).map_err(|e| fail(&what, e))
}

/// The limit of `law` (modulus 1, `mu = 1`) with the constants `c` on a mesh with shortest edge `h`.
fn law_step(
    law: MapLaw,
    c: StabilityConstants,
    h: f64,
) -> std::result::Result<f64, crate::scene::SceneError> {
    match law {
        MapLaw::Skalak => shear_time_step(c.shear, 1.0, h, 1.0 + SKALAK_AREA_RATIO),
        MapLaw::NeoHookean => shear_time_step(c.shear, 1.0, h, 2.0),
        MapLaw::Bending => bending_time_step(c.bending, 1.0, h, 1.0),
        MapLaw::Tension => tension_time_step(c.tension, 1.0, h, 1.0),
    }
}

/// The shear modulus of the bending-only object of [`run_adaptive_step`] (internal units): `hemobim run`
/// has no object with bending alone, so the map takes a capsule whose in-plane law is negligible.
pub const NEGLIGIBLE_SHEAR_MODULUS: f64 = 1e-12;

/// The adaptive step (internal time, `mu a/modulus`) that `hemobim run` takes,
/// [`crate::scene::run::stable_step`] at `safety`, for an object of radius 1 at icosphere `level` with
/// modulus 1 of `law` and `lambda = 1` (module docs), whose vertices are at `vertices` (those of
/// `icosphere(level, 1)`, or a perturbation of them).
pub fn run_adaptive_step(
    law: MapLaw,
    method: Method,
    level: u32,
    vertices: &[[f64; 3]],
    safety: f64,
) -> Result<f64> {
    use crate::config::physics::{CapsuleLaw, ObjectPhysics};
    use crate::config::scene::{ObjectConfig, Shape};
    let what = format!(
        "{} {} level {level} (hemobim run)",
        law.name(),
        method.name()
    );
    let capsule = |law: CapsuleLaw, shear_modulus: f64, bending_modulus: Option<f64>| {
        ObjectPhysics::Capsule {
            law,
            shear_modulus,
            bending_modulus,
            bending_method: crate::mechanics::bending::BendingMethod::CotangentStrongC,
            viscosity_ratio: 1.0,
        }
    };
    let physics = match law {
        MapLaw::Skalak => capsule(
            CapsuleLaw::Skalak {
                area_ratio: SKALAK_AREA_RATIO,
            },
            1.0,
            None,
        ),
        MapLaw::NeoHookean => capsule(CapsuleLaw::NeoHookean, 1.0, None),
        MapLaw::Bending => capsule(CapsuleLaw::NeoHookean, NEGLIGIBLE_SHEAR_MODULUS, Some(1.0)),
        MapLaw::Tension => ObjectPhysics::Drop {
            surface_tension: 1.0,
            viscosity_ratio: 1.0,
        },
    };
    let object = ObjectConfig {
        name: law.name().into(),
        shape: Shape::Sphere { radius: 1.0 },
        level: Some(level),
        position: [0.0; 3],
        rotation: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        scale: 1.0,
        mesh: icosphere(level, 1.0).map_err(|e| fail(&what, e))?,
        physics: Some(physics),
        mesh_motion: crate::scene::mesh_motion::MeshMotion::Material,
    };
    crate::scene::run::stable_step(0, &object, vertices, method, safety, 0.0)
        .map_err(|e| fail(&what, e))
}

/// The largest stable fixed step of `law` with `method` at icosphere `level` (module docs).
pub fn stable_step(
    law: MapLaw,
    method: Method,
    level: u32,
    steps: usize,
    bisections: usize,
) -> Result<MapEntry> {
    let trial = Trial::new(law, method, level)?;
    let h = shortest_edge(&trial.reference).map_err(|e| fail(&trial.what(), e))?;
    let dt_mode = mode_step(law, method, h)?;
    let (mut lo, mut hi);
    if trial.stable(dt_mode, steps)? {
        lo = dt_mode;
        hi = 2.0 * dt_mode;
        let mut k = 0;
        while trial.stable(hi, steps)? {
            lo = hi;
            hi *= 2.0;
            k += 1;
            if k > 12 {
                return Err(fail(
                    &trial.what(),
                    format!("still stable at {hi:e} = 2^13 times the mode-analysis limit"),
                ));
            }
        }
    } else {
        hi = dt_mode;
        lo = 0.5 * dt_mode;
        let mut k = 0;
        while !trial.stable(lo, steps)? {
            hi = lo;
            lo *= 0.5;
            k += 1;
            if k > 12 {
                return Err(fail(
                    &trial.what(),
                    format!("unstable down to {lo:e} = 2^-13 times the mode-analysis limit"),
                ));
            }
        }
    }
    for _ in 0..bisections {
        let mid = (lo * hi).sqrt();
        if trial.stable(mid, steps)? {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Ok(MapEntry {
        law,
        method,
        level,
        h,
        dt_stable: lo,
        dt_unstable: hi,
        dt_mode,
        dt_adaptive: run_adaptive_step(law, method, level, &trial.start, DEFAULT_SAFETY)?,
    })
}

/// The whole map over `levels`, every law and every integrator of [`MAP_METHODS`].
pub fn stable_step_map(levels: &[u32], steps: usize, bisections: usize) -> Result<Vec<MapEntry>> {
    let mut out = Vec::new();
    for &level in levels {
        for law in MapLaw::ALL {
            for method in MAP_METHODS {
                let e = stable_step(law, method, level, steps, bisections)?;
                tracing::info!(
                    law = law.name(),
                    method = method.name(),
                    level,
                    dt_stable = e.dt_stable,
                    dt_mode = e.dt_mode,
                    dt_adaptive = e.dt_adaptive,
                    "validate: stable step"
                );
                out.push(e);
            }
        }
    }
    Ok(out)
}

/// The scene of [`level_zero_answer`]: a neo-Hookean capsule on the level-0 icosahedron.
const LEVEL_ZERO_SCENE: &str = r#"
[domain]
kind = "free_space"
[flow]
kind = "shear"
shear_rate_per_s = 100.0
[time]
integrator = "rk2"
t_end_s = 1e-3
[[objects]]
name = "capsule"
type = "capsule"
shape = { kind = "sphere", radius = 2.0 }
mesh = { level = 0 }
position = [0.0, 0.0, 0.0]
viscosity_ratio = 1.0
membrane = { law = "neo_hookean", shear_modulus_n_per_m = 1e-6 }
"#;

/// What `hemobim run` answers for a deformable object (a neo-Hookean capsule) on the level-0 icosahedron:
/// `Err` with its refusal, which it gives before any computation, or `Ok` if it would run it (then the map
/// must cover level 0). The output goes to a scratch folder under the system's temporary directory.
pub fn level_zero_answer() -> std::result::Result<(), String> {
    let origin = std::path::Path::new("<level-0 probe>");
    let scene = crate::config::parse_scene(LEVEL_ZERO_SCENE, origin, std::path::Path::new("."))
        .map_err(|e| e.to_string())?;
    let out = std::env::temp_dir().join("hemobim-level0-probe");
    let ran = crate::scene::run::run_scene(
        &scene,
        &crate::scene::run::RunOptions {
            out: Some(out.clone()),
            resume: None,
            start_from: None,
            progress: false,
        },
    );
    let _ = std::fs::remove_dir_all(&out);
    ran.map(|_| ()).map_err(|e| e.to_string())
}

#[cfg(test)]
mod level_zero_tests {
    /// `hemobim run` refuses level 0 for a deformable object, so the map starts at level 1.
    #[test]
    fn run_refuses_level_zero() {
        let e = super::level_zero_answer().unwrap_err();
        assert!(e.contains("level >= 1"), "{e}");
    }
}
