//! The run settings of a scene: the imposed flow `[flow]`, the time integration `[time]`, the outputs
//! `[output]` and the solver `tolerance`, in physical units.
//!
//! ```toml
//! tolerance = 1e-5            # relative accuracy of quadrature and GMRES, 1e-12 ..= 1e-2 (default 1e-5)
//!
//! [flow]
//! kind = "shear"              # "shear": u = (rate y, 0, 0) in free space; "none": fluid at rest
//! shear_rate_per_s = 100.0    # 1/s (shear only)
//!
//! [time]
//! integrator = "rk2"          # "euler", "rk2" (Heun) or "rk4"
//! dt_s = 1e-5                 # fixed step in s; omit it for the adaptive step from the stability limits
//! safety = 0.5                # adaptive only: fraction of the mode-analysis stability limit (0, 1]
//! t_end_s = 1e-2              # end time in s, or `steps = 100` (exactly one of the two)
//! volume_correction = true    # restore every object's initial volume after each step (default true)
//!
//! [output]
//! folder = "out/quickstart"   # relative to the working directory; `hemobim run --out DIR` overrides it
//! frame_every = 10            # steps between .vtp frames (default 10)
//! observables_every = 1       # steps between observables rows (default 1)
//! checkpoint_every = 50       # steps between checkpoints (default 100)
//! ```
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
    /// Simple shear `u = (rate y, 0, 0)`, rate in `1/T0`.
    Shear {
        /// The shear rate (internal `1/T0`).
        rate: f64,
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
}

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
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct OutputSpec {
    folder: PathBuf,
    frame_every: Option<i64>,
    observables_every: Option<i64>,
    checkpoint_every: Option<i64>,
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
            match s.kind.as_str() {
                "none" => {
                    if s.shear_rate_per_s.is_some() {
                        return Err(ConfigError::conflict(
                            "flow.shear_rate_per_s",
                            "only for kind = \"shear\"; remove it",
                        ));
                    }
                    Ok(FlowConfig::None)
                }
                "shear" => {
                    let Some(r) = s.shear_rate_per_s else {
                        return Err(ConfigError::conflict(
                            "flow.shear_rate_per_s",
                            "required for kind = \"shear\": the shear rate in 1/s",
                        ));
                    };
                    if !r.is_finite() {
                        return Err(ConfigError::invalid(
                            "flow.shear_rate_per_s",
                            r,
                            "a finite shear rate in 1/s",
                        ));
                    }
                    Ok(FlowConfig::Shear {
                        rate: r * units.time_s,
                    })
                }
                "extensional" | "quadratic" | "mean_flow" => Err(ConfigError::not_implemented(
                    "flow.kind",
                    format!("flow kind \"{}\"", s.kind),
                    "use kind = \"shear\" or \"none\"",
                )),
                other => Err(ConfigError::invalid(
                    "flow.kind",
                    format!("{other:?}"),
                    "\"shear\" or \"none\"",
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
                other => {
                    return Err(ConfigError::invalid(
                        "time.integrator",
                        format!("{other:?}"),
                        "\"euler\", \"rk2\" or \"rk4\"",
                    ));
                }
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
            Ok(TimeConfig {
                integrator,
                step,
                stop,
                volume_correction: s.volume_correction.unwrap_or(true),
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
