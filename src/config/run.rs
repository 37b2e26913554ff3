//! The run settings of a scene: the imposed flow `[flow]`, the time integration `[time]`, the outputs
//! `[output]` and the solver `tolerance`, in physical units.
//!
//! ```toml
//! tolerance = 1e-5            # relative accuracy of quadrature and GMRES, 1e-12 ..= 1e-2 (default 1e-5)
//!
//! [flow]
//! kind = "shear"              # see the table below
//! shear_rate_per_s = 100.0    # 1/s (shear only)
//!
//! [time]
//! integrator = "rk2"          # "euler", "rk2" (Heun), "rk4"; or an embedded pair with error control:
//!                             # "heun_euler" (2(1)) or "bogacki_shampine" (3(2)), which take
//!                             # error_tolerance_um (local error of vertex positions, um), optional
//!                             # error_rtol (default 0) and dt_min_s (default 1e-12 s), and no dt_s
//! dt_s = 1e-5                 # fixed step in s; omit it for the adaptive step from the stability limits
//!                             # (a fixed step above the limit at safety 1 is refused before the run starts)
//! allow_unstable_dt = false   # expert override: run a fixed dt_s above that limit (instability studies)
//! safety = 0.5                # adaptive only: fraction of the mode-analysis stability limit (0, 1]
//! t_end_s = 1e-2              # end time in s, or `steps = 100` (exactly one of the two)
//! volume_correction = true    # restore every object's initial volume after each step (default true)
//! contact = false             # short-range contact repulsion between objects and with walls (default false;
//!                             # crate::mechanics::contact), with
//! contact_range_edges = 0.5   # its cut-off r_c in mean edge lengths of the initial meshes (default 0.5)
//! contact_strength_j = 1e-19  # its pair energy eps in J (optional; default from the stiffest force law,
//!                             # see crate::scene::run: eps = k r_c^2/2 with k = mu h / tau_min)
//!
//! [output]
//! folder = "out/quickstart"   # relative to the working directory; `hemobim run --out DIR` overrides it
//! frame_every = 10            # steps between .vtp frames (default 10)
//! observables_every = 1       # steps between observables rows (default 1)
//! checkpoint_every = 50       # steps between checkpoints (default 100)
//! format = "vtk"              # frames as .vtp + scene.pvd (default), or "hdf5": frames.h5 + frames.xmf
//! ```
//!
//! | `[flow] kind` | domain | velocity | fields (unit) |
//! |---|---|---|---|
//! | `"none"` | any | fluid at rest (periodic: `<u> = 0`) | |
//! | `"shear"` | free space | `u = (rate y, 0, 0)` | `shear_rate_per_s` (1/s) |
//! | `"extensional"` | free space | `u = rate (x, -y/2, -z/2)` | `extension_rate_per_s` (1/s) |
//! | `"quadratic"` | free space | `u = U (1 - rho^2/R^2) e`, `rho` the distance from the axis | `centreline_velocity_m_per_s` (m/s), `radius_um` (um), `axis` (default `[1, 0, 0]`), `centre_um` (um, default origin) |
//! | `"mean_velocity"` | periodic box | imposed box average `<u>` of fluid and objects | `velocity_m_per_s` (m/s, 3 components) |
//!
//! A sheared periodic box would need Lees-Edwards conditions and is refused; a pressure-driven flow through
//! a periodic channel is imposed as its mean velocity.
//!
//! The viscosity of the suspending fluid is the reference viscosity `mu0` of `[units]`.

use std::path::PathBuf;

use serde::Deserialize;

use super::error::{ConfigError, Result};
use super::units::Units;

/// The default solver tolerance.
pub const DEFAULT_TOLERANCE: f64 = 1e-5;

/// The imposed flow (internal units).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FlowConfig {
    /// Fluid at rest at infinity.
    None,
    /// Simple shear `u = (rate y, 0, 0)`, rate in `1/T0` (free space).
    Shear {
        /// The shear rate (internal `1/T0`).
        rate: f64,
    },
    /// Uniaxial extension `u = rate (x, -y/2, -z/2)` (free space).
    Extensional {
        /// The extension rate (internal `1/T0`).
        rate: f64,
    },
    /// Unbounded quadratic (Poiseuille-like) flow `u = U (1 - rho^2/R^2) e` about the axis through `centre`
    /// along `axis` (free space): a Stokes flow driven by the uniform pressure gradient `-4 mu U/R^2` along `e`.
    Quadratic {
        /// Centreline velocity `U` (internal `L0/T0`).
        centreline_velocity: f64,
        /// Radius `R` at which the velocity vanishes (internal `L0`).
        radius: f64,
        /// Direction `e` of the axis (unit).
        axis: [f64; 3],
        /// A point on the axis (internal `L0`).
        centre: [f64; 3],
    },
    /// The imposed box average `<u>` of the velocity of fluid and objects together in a periodic box
    /// (internal `L0/T0`): with walls, the mean flow that a pressure gradient drives through a channel.
    MeanVelocity {
        /// `<u>`.
        velocity: [f64; 3],
    },
}

/// The explicit integrator.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Integrator {
    /// Explicit Euler.
    Euler,
    /// Heun's RK2.
    Rk2,
    /// Classical RK4.
    Rk4,
    /// Heun-Euler 2(1) embedded pair with error control.
    HeunEuler21,
    /// Bogacki-Shampine 3(2) embedded pair with error control.
    BogackiShampine32,
}

impl Integrator {
    /// Whether this is an embedded pair (the step is error-controlled).
    pub fn is_embedded(self) -> bool {
        matches!(
            self,
            Integrator::HeunEuler21 | Integrator::BogackiShampine32
        )
    }
}

/// The local error control of an embedded pair (internal units).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ErrorControl {
    /// Absolute tolerance on vertex positions (internal `L0`).
    pub atol: f64,
    /// Relative tolerance on vertex positions.
    pub rtol: f64,
    /// Smallest step before the run stops with a diagnostic (internal `T0`).
    pub dt_min: f64,
}

/// The time step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum TimeStep {
    /// A fixed step (internal `T0`).
    Fixed(f64),
    /// The stability limit of the active force laws times `safety`, recomputed every step.
    Adaptive {
        /// Safety factor in (0, 1].
        safety: f64,
    },
}

/// When the run ends.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Stop {
    /// At this time (internal).
    Time(f64),
    /// After this many steps.
    Steps(u64),
}

/// `[time]`, validated.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TimeConfig {
    /// The integrator.
    pub integrator: Integrator,
    /// The step.
    pub step: TimeStep,
    /// The end.
    pub stop: Stop,
    /// Whether every object's volume is restored after each step.
    pub volume_correction: bool,
    /// The error control of an embedded pair (`Some` exactly for the embedded integrators).
    pub error_control: Option<ErrorControl>,
    /// The contact repulsion (`time.contact = true`), `None` without.
    pub contact: Option<ContactSettings>,
    /// `time.allow_unstable_dt = true`: an expert override that runs a fixed `dt_s` above the stability
    /// limit of the force laws (which is otherwise refused before the run starts), for studies of the
    /// instability itself; such a run stops with a diagnostic and a last checkpoint when it blows up.
    pub allow_unstable_dt: bool,
}

/// The contact repulsion of `[time]` (internal units).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactSettings {
    /// Cut-off range `r_c` in mean edge lengths of the initial meshes.
    pub range_edges: f64,
    /// Pair energy `eps` (internal energy `mu0 L0^3/T0`); `None`: the run's default from its force laws.
    pub strength: Option<f64>,
}

/// The default contact range in mean edge lengths: half an edge keeps the surfaces apart by more than the
/// quadrature's near-singular zone needs to resolve, and below the distance at which coarse meshes
/// interpenetrate between vertices (a vertex sees the triangles of the other surface, not its edges).
pub const DEFAULT_CONTACT_RANGE_EDGES: f64 = 0.5;

/// `[output]`, validated.
#[derive(Clone, Debug, PartialEq)]
pub struct OutputConfig {
    /// The output folder.
    pub folder: PathBuf,
    /// Steps between frames.
    pub frame_every: u64,
    /// Steps between observables rows.
    pub observables_every: u64,
    /// Steps between checkpoints.
    pub checkpoint_every: u64,
    /// How frames are written.
    pub format: FrameFormat,
}

/// `[output] format`: how frames are written.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum FrameFormat {
    /// `"vtk"`: one `.vtp` file per object and frame, listed in `scene.pvd` (module `crate::io::vtk`).
    #[default]
    Vtk,
    /// `"hdf5"`: one `frames.h5` with the sidecar `frames.xmf` (module `crate::io::hdf5`, feature `hdf5`).
    Hdf5,
}

/// Everything `hemobim run` needs beyond the geometry; each part is `None` when the table is absent.
#[derive(Clone, Debug, PartialEq)]
pub struct RunSettings {
    /// `[flow]`.
    pub flow: Option<FlowConfig>,
    /// `[time]`.
    pub time: Option<TimeConfig>,
    /// `[output]`.
    pub output: Option<OutputConfig>,
    /// `tolerance`.
    pub tolerance: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct FlowSpec {
    kind: String,
    shear_rate_per_s: Option<f64>,
    extension_rate_per_s: Option<f64>,
    centreline_velocity_m_per_s: Option<f64>,
    radius_um: Option<f64>,
    axis: Option<[f64; 3]>,
    centre_um: Option<[f64; 3]>,
    velocity_m_per_s: Option<[f64; 3]>,
}

impl FlowSpec {
    /// Refuse the fields that `kind` does not take.
    fn only(&self, allowed: &[&str]) -> Result<()> {
        let given = [
            ("shear_rate_per_s", self.shear_rate_per_s.is_some()),
            ("extension_rate_per_s", self.extension_rate_per_s.is_some()),
            (
                "centreline_velocity_m_per_s",
                self.centreline_velocity_m_per_s.is_some(),
            ),
            ("radius_um", self.radius_um.is_some()),
            ("axis", self.axis.is_some()),
            ("centre_um", self.centre_um.is_some()),
            ("velocity_m_per_s", self.velocity_m_per_s.is_some()),
        ];
        for (name, present) in given {
            if present && !allowed.contains(&name) {
                return Err(ConfigError::conflict(
                    format!("flow.{name}"),
                    format!("not a parameter of kind = \"{}\"; remove it", self.kind),
                ));
            }
        }
        Ok(())
    }
}

fn required<T>(kind: &str, field: &str, v: Option<T>, what: &str) -> Result<T> {
    v.ok_or_else(|| {
        ConfigError::conflict(
            format!("flow.{field}"),
            format!("required for kind = \"{kind}\": {what}"),
        )
    })
}

fn finite_vec(field: &str, v: [f64; 3], what: &str) -> Result<[f64; 3]> {
    if v.iter().all(|c| c.is_finite()) {
        Ok(v)
    } else {
        Err(ConfigError::invalid(
            field,
            format!("{v:?}"),
            format!("{what} with finite components"),
        ))
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct TimeSpec {
    integrator: String,
    dt_s: Option<f64>,
    safety: Option<f64>,
    t_end_s: Option<f64>,
    steps: Option<i64>,
    volume_correction: Option<bool>,
    contact: Option<bool>,
    contact_range_edges: Option<f64>,
    contact_strength_j: Option<f64>,
    error_tolerance_um: Option<f64>,
    error_rtol: Option<f64>,
    dt_min_s: Option<f64>,
    allow_unstable_dt: Option<bool>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct OutputSpec {
    folder: PathBuf,
    frame_every: Option<i64>,
    observables_every: Option<i64>,
    checkpoint_every: Option<i64>,
    format: Option<String>,
}

fn table<T: serde::de::DeserializeOwned>(field: &str, v: &toml::Value) -> Result<T> {
    v.clone()
        .try_into()
        .map_err(|e: toml::de::Error| ConfigError::Schema {
            field: field.to_string(),
            message: e.message().trim().replace('\n', "; "),
            origin: String::new(),
            location: None,
        })
}

fn positive(field: &str, value: f64, what: &str) -> Result<f64> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(ConfigError::invalid(
            field,
            value,
            format!("{what} must be a finite number > 0"),
        ))
    }
}

fn count(field: &str, value: Option<i64>, default: u64) -> Result<u64> {
    match value {
        None => Ok(default),
        Some(n) if n >= 1 => Ok(n as u64),
        Some(n) => Err(ConfigError::invalid(field, n, "a number of steps >= 1")),
    }
}

/// Validates the run tables of a scene (raw TOML values from the schema).
pub fn run_settings(
    flow: Option<&toml::Value>,
    time: Option<&toml::Value>,
    output: Option<&toml::Value>,
    tolerance: Option<&toml::Value>,
    units: &Units,
) -> Result<RunSettings> {
    let flow = flow
        .map(|v| -> Result<FlowConfig> {
            let s: FlowSpec = table("flow", v)?;
            let rate = |field: &str, v: f64| -> Result<f64> {
                if v.is_finite() {
                    Ok(v * units.time_s)
                } else {
                    Err(ConfigError::invalid(
                        format!("flow.{field}"),
                        v,
                        "a finite rate in 1/s",
                    ))
                }
            };
            let velocity = |v: f64| v / units.velocity_scale_m_per_s();
            match s.kind.as_str() {
                "none" => {
                    s.only(&[])?;
                    Ok(FlowConfig::None)
                }
                "shear" => {
                    s.only(&["shear_rate_per_s"])?;
                    let r = required(
                        "shear",
                        "shear_rate_per_s",
                        s.shear_rate_per_s,
                        "the shear rate in 1/s",
                    )?;
                    Ok(FlowConfig::Shear {
                        rate: rate("shear_rate_per_s", r)?,
                    })
                }
                "extensional" => {
                    s.only(&["extension_rate_per_s"])?;
                    let r = required(
                        "extensional",
                        "extension_rate_per_s",
                        s.extension_rate_per_s,
                        "the extension rate in 1/s of u = rate (x, -y/2, -z/2)",
                    )?;
                    Ok(FlowConfig::Extensional {
                        rate: rate("extension_rate_per_s", r)?,
                    })
                }
                "quadratic" => {
                    s.only(&[
                        "centreline_velocity_m_per_s",
                        "radius_um",
                        "axis",
                        "centre_um",
                    ])?;
                    let u = required(
                        "quadratic",
                        "centreline_velocity_m_per_s",
                        s.centreline_velocity_m_per_s,
                        "the velocity on the axis in m/s",
                    )?;
                    if !u.is_finite() {
                        return Err(ConfigError::invalid(
                            "flow.centreline_velocity_m_per_s",
                            u,
                            "a finite velocity in m/s",
                        ));
                    }
                    let r = required(
                        "quadratic",
                        "radius_um",
                        s.radius_um,
                        "the radius in um at which the velocity vanishes",
                    )?;
                    let r = positive("flow.radius_um", r, "the radius in um")?;
                    let axis = finite_vec("flow.axis", s.axis.unwrap_or([1.0, 0.0, 0.0]), "a direction")?;
                    let len = (axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2]).sqrt();
                    if len.is_nan() || len <= 0.0 {
                        return Err(ConfigError::invalid(
                            "flow.axis",
                            format!("{axis:?}"),
                            "a non-zero direction",
                        ));
                    }
                    let centre =
                        finite_vec("flow.centre_um", s.centre_um.unwrap_or([0.0; 3]), "a point in um")?;
                    Ok(FlowConfig::Quadratic {
                        centreline_velocity: velocity(u),
                        radius: units.length_from_um(r),
                        axis: axis.map(|c| c / len),
                        centre: centre.map(|c| units.length_from_um(c)),
                    })
                }
                "mean_velocity" => {
                    s.only(&["velocity_m_per_s"])?;
                    let v = required(
                        "mean_velocity",
                        "velocity_m_per_s",
                        s.velocity_m_per_s,
                        "the box-average velocity <u> in m/s",
                    )?;
                    let v = finite_vec("flow.velocity_m_per_s", v, "a velocity in m/s")?;
                    Ok(FlowConfig::MeanVelocity {
                        velocity: v.map(velocity),
                    })
                }
                other => Err(ConfigError::invalid(
                    "flow.kind",
                    format!("{other:?}"),
                    "\"shear\", \"extensional\", \"quadratic\" (free space), \"mean_velocity\" (periodic \
                     box) or \"none\"",
                )),
            }
        })
        .transpose()?;
    let time = time
        .map(|v| -> Result<TimeConfig> {
            let s: TimeSpec = table("time", v)?;
            let integrator = match s.integrator.as_str() {
                "euler" => Integrator::Euler,
                "rk2" => Integrator::Rk2,
                "rk4" => Integrator::Rk4,
                "heun_euler" => Integrator::HeunEuler21,
                "bogacki_shampine" => Integrator::BogackiShampine32,
                other => {
                    return Err(ConfigError::invalid(
                        "time.integrator",
                        format!("{other:?}"),
                        "\"euler\", \"rk2\", \"rk4\" (fixed or stability-bounded step), \"heun_euler\" \
                         or \"bogacki_shampine\" (embedded pairs with error control)",
                    ));
                }
            };
            let error_control = if integrator.is_embedded() {
                if s.dt_s.is_some() {
                    return Err(ConfigError::conflict(
                        "time.dt_s",
                        "an embedded pair chooses its own step from error_tolerance_um (bounded by the \
                         stability limit times `safety`); remove dt_s, or use integrator = \"rk2\"",
                    ));
                }
                let Some(atol) = s.error_tolerance_um else {
                    return Err(ConfigError::conflict(
                        "time.error_tolerance_um",
                        "required for an embedded pair: the local error tolerance on vertex positions in um",
                    ));
                };
                let rtol = s.error_rtol.unwrap_or(0.0);
                if !(rtol.is_finite() && rtol >= 0.0) {
                    return Err(ConfigError::invalid(
                        "time.error_rtol",
                        rtol,
                        "a relative tolerance >= 0",
                    ));
                }
                let dt_min = positive(
                    "time.dt_min_s",
                    s.dt_min_s.unwrap_or(1e-12),
                    "the smallest time step in s",
                )?;
                Some(ErrorControl {
                    atol: units.length_from_um(positive(
                        "time.error_tolerance_um",
                        atol,
                        "the error tolerance in um",
                    )?),
                    rtol,
                    dt_min: units.time_from_s(dt_min),
                })
            } else {
                for (name, given) in [
                    ("error_tolerance_um", s.error_tolerance_um.is_some()),
                    ("error_rtol", s.error_rtol.is_some()),
                    ("dt_min_s", s.dt_min_s.is_some()),
                ] {
                    if given {
                        return Err(ConfigError::conflict(
                            format!("time.{name}"),
                            "only for the embedded pairs (integrator = \"heun_euler\" or \
                             \"bogacki_shampine\"); remove it",
                        ));
                    }
                }
                None
            };
            let step = match (s.dt_s, s.safety) {
                (Some(_), Some(_)) => {
                    return Err(ConfigError::conflict(
                        "time.safety",
                        "only for the adaptive step (no dt_s); remove one of dt_s and safety",
                    ));
                }
                (Some(dt), None) => TimeStep::Fixed(units.time_from_s(positive(
                    "time.dt_s",
                    dt,
                    "the time step in s",
                )?)),
                (None, safety) => {
                    let safety = safety.unwrap_or(crate::scene::stability::DEFAULT_SAFETY);
                    if !(safety.is_finite() && safety > 0.0 && safety <= 1.0) {
                        return Err(ConfigError::invalid(
                            "time.safety",
                            safety,
                            "a fraction of the stability limit in (0, 1]",
                        ));
                    }
                    TimeStep::Adaptive { safety }
                }
            };
            let stop = match (s.t_end_s, s.steps) {
                (Some(t), None) => {
                    Stop::Time(units.time_from_s(positive("time.t_end_s", t, "the end time in s")?))
                }
                (None, Some(n)) => Stop::Steps(count("time.steps", Some(n), 1)?),
                _ => {
                    return Err(ConfigError::conflict(
                        "time",
                        "give exactly one of t_end_s (end time in s) and steps (number of steps)",
                    ));
                }
            };
            let contact = if s.contact.unwrap_or(false) {
                let range_edges = positive(
                    "time.contact_range_edges",
                    s.contact_range_edges
                        .unwrap_or(DEFAULT_CONTACT_RANGE_EDGES),
                    "the contact range in mean edge lengths",
                )?;
                let strength = s
                    .contact_strength_j
                    .map(|e| positive("time.contact_strength_j", e, "the contact pair energy in J"))
                    .transpose()?
                    .map(|e| e / units.energy_scale_j());
                Some(ContactSettings {
                    range_edges,
                    strength,
                })
            } else {
                for (name, given) in [
                    ("contact_range_edges", s.contact_range_edges.is_some()),
                    ("contact_strength_j", s.contact_strength_j.is_some()),
                ] {
                    if given {
                        return Err(ConfigError::conflict(
                            format!("time.{name}"),
                            "a parameter of the contact repulsion: set contact = true, or remove it",
                        ));
                    }
                }
                None
            };
            let allow_unstable_dt = s.allow_unstable_dt.unwrap_or(false);
            if allow_unstable_dt && s.dt_s.is_none() {
                return Err(ConfigError::conflict(
                    "time.allow_unstable_dt",
                    "only for a fixed step (dt_s); the adaptive step is stable by construction: remove it",
                ));
            }
            Ok(TimeConfig {
                integrator,
                step,
                stop,
                volume_correction: s.volume_correction.unwrap_or(true),
                error_control,
                contact,
                allow_unstable_dt,
            })
        })
        .transpose()?;
    let output = output
        .map(|v| -> Result<OutputConfig> {
            let s: OutputSpec = table("output", v)?;
            if s.folder.as_os_str().is_empty() {
                return Err(ConfigError::invalid(
                    "output.folder",
                    "\"\"",
                    "a folder path (relative to the working directory)",
                ));
            }
            Ok(OutputConfig {
                folder: s.folder,
                frame_every: count("output.frame_every", s.frame_every, 10)?,
                observables_every: count("output.observables_every", s.observables_every, 1)?,
                checkpoint_every: count("output.checkpoint_every", s.checkpoint_every, 100)?,
                format: match s.format.as_deref() {
                    None | Some("vtk") => FrameFormat::Vtk,
                    Some("hdf5") if cfg!(feature = "hdf5") => FrameFormat::Hdf5,
                    Some(f) => {
                        let allowed = match f {
                            "hdf5" => "format = \"hdf5\" needs a build with --features hdf5 (and libhdf5-dev); \
                                 this build writes \"vtk\"",
                            _ => "\"vtk\" or \"hdf5\"",
                        };
                        return Err(ConfigError::invalid("output.format", format!("{f:?}"), allowed));
                    }
                },
            })
        })
        .transpose()?;
    let tolerance = match tolerance {
        None => DEFAULT_TOLERANCE,
        Some(v) => match v.as_float() {
            Some(x) if (1e-12..=1e-2).contains(&x) => x,
            _ => {
                return Err(ConfigError::invalid(
                    "tolerance",
                    v,
                    "a relative tolerance in [1e-12, 1e-2]",
                ));
            }
        },
    };
    Ok(RunSettings {
        flow,
        time,
        output,
        tolerance,
    })
}
