//! Object physics in a scene: `type`, `viscosity_ratio` and `membrane` of an `[[objects]]` entry, in physical
//! units, with literature defaults.
//!
//! ```toml
//! [[objects]]
//! type = "rbc"                      # "rbc", "capsule" or "drop" (vesicle, rigid, bubble: not yet implemented)
//! viscosity_ratio = 5.0             # lambda = mu_inside/mu_outside (dimensionless)
//! membrane = { shear_modulus_n_per_m = 5e-6, area_ratio = 100.0, bending_modulus_j = 2e-19 }
//! ```
//!
//! | type | law | `membrane` fields (unit) | defaults |
//! |---|---|---|---|
//! | `rbc` | Skalak + Helfrich (method C) | `shear_modulus_n_per_m` (N/m), `area_ratio` C (1), `bending_modulus_j` (J), `spontaneous_curvature_per_um` (1/um) | 5e-6 N/m, 100, 2e-19 J, 0; lambda 5 |
//! | `capsule` | `law = "neo_hookean"` (default) or `"skalak"`, optional Helfrich bending | `law`, `shear_modulus_n_per_m` (required), `area_ratio` (Skalak only, required), `bending_modulus_j` (optional) | lambda 1 |
//! | `drop` | constant surface tension, `Delta f = 2 sigma H n` | `surface_tension_n_per_m` (required) | lambda 1 |
//!
//! The RBC defaults follow the seed thesis (chapter 2) and the literature it cites: shear modulus
//! `kappa_S ~ 5e-6 N/m` and bending modulus `kappa_B ~ 2e-19 J` (Evans and Skalak 1980; Mohandas and Evans
//! 1994), a Skalak area-dilatation ratio `C ~ 100` large enough to keep the membrane area nearly constant
//! (Skalak et al. 1973; Barthes-Biesel et al. 2002 take C >= 10), and an inner viscosity of about 5 times
//! that of plasma (cytoplasm about 6 mPa s against plasma 1.2 mPa s; Pozrikidis 2003). The stress-free
//! shape of an RBC is its initial mesh (the discocyte or whatever shape is given). A capsule's shear modulus
//! and a drop's surface tension have no universal value and must be given.
//!
//! Internally the moduli are divided by `mu0 L0/T0`, the bending modulus by `mu0 L0^3/T0`
//! ([`super::units`]).

use serde::Deserialize;

use super::error::{ConfigError, Result};
use super::schema::ObjectSpec;
use super::units::Units;

/// RBC shear modulus default, N/m (Evans and Skalak 1980).
pub const RBC_SHEAR_MODULUS_N_PER_M: f64 = 5e-6;
/// RBC Skalak area ratio default `C` (dimensionless; Skalak et al. 1973).
pub const RBC_AREA_RATIO: f64 = 100.0;
/// RBC bending modulus default, J (Mohandas and Evans 1994).
pub const RBC_BENDING_MODULUS_J: f64 = 2e-19;
/// RBC inner/outer viscosity ratio default (Pozrikidis 2003).
pub const RBC_VISCOSITY_RATIO: f64 = 5.0;

/// The in-plane elastic law of a capsule.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum CapsuleLaw {
    /// Neo-Hookean (shear modulus `G_s`).
    NeoHookean,
    /// Skalak with area ratio `C`.
    Skalak {
        /// `C` (dimensionless).
        area_ratio: f64,
    },
}

/// The validated physics of one object, in internal units.
#[derive(Clone, Debug, PartialEq)]
pub enum ObjectPhysics {
    /// A red blood cell: Skalak membrane with Helfrich bending; the initial mesh is stress-free.
    RedBloodCell {
        /// Skalak shear modulus `kappa_S` (internal `mu0 L0/T0`).
        shear_modulus: f64,
        /// Skalak area ratio `C`.
        area_ratio: f64,
        /// Helfrich bending modulus `kappa_B` (internal `mu0 L0^3/T0`).
        bending_modulus: f64,
        /// Spontaneous curvature `H0` (internal `1/L0`).
        spontaneous_curvature: f64,
        /// `lambda`.
        viscosity_ratio: f64,
    },
    /// An elastic capsule; the initial mesh is stress-free.
    Capsule {
        /// The in-plane law.
        law: CapsuleLaw,
        /// Shear modulus `G_s` (internal).
        shear_modulus: f64,
        /// Optional Helfrich bending modulus (internal), with `H0 = 0`.
        bending_modulus: Option<f64>,
        /// `lambda`.
        viscosity_ratio: f64,
    },
    /// A drop of constant surface tension.
    Drop {
        /// Surface tension `sigma` (internal `mu0 L0/T0`).
        surface_tension: f64,
        /// `lambda`.
        viscosity_ratio: f64,
    },
}

impl ObjectPhysics {
    /// The viscosity ratio `lambda`.
    pub fn viscosity_ratio(&self) -> f64 {
        match self {
            ObjectPhysics::RedBloodCell {
                viscosity_ratio, ..
            }
            | ObjectPhysics::Capsule {
                viscosity_ratio, ..
            }
            | ObjectPhysics::Drop {
                viscosity_ratio, ..
            } => *viscosity_ratio,
        }
    }

    /// The type's name as written in the scene file.
    pub fn type_name(&self) -> &'static str {
        match self {
            ObjectPhysics::RedBloodCell { .. } => "rbc",
            ObjectPhysics::Capsule { .. } => "capsule",
            ObjectPhysics::Drop { .. } => "drop",
        }
    }
}

/// Raw `membrane = { ... }` table: every field any type takes; [`object_physics`] checks which are allowed.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct MembraneSpec {
    law: Option<String>,
    shear_modulus_n_per_m: Option<f64>,
    area_ratio: Option<f64>,
    bending_modulus_j: Option<f64>,
    spontaneous_curvature_per_um: Option<f64>,
    surface_tension_n_per_m: Option<f64>,
}

fn positive(field: String, value: f64, what: &str) -> Result<f64> {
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

fn refuse_fields(path: &str, kind: &str, given: &[(&str, bool)]) -> Result<()> {
    for (name, present) in given {
        if *present {
            return Err(ConfigError::conflict(
                format!("{path}.membrane.{name}"),
                format!("not a parameter of type = \"{kind}\"; remove it"),
            ));
        }
    }
    Ok(())
}

/// Validates `type`, `viscosity_ratio` and `membrane` of object `path` (`objects[2]`); `None` when the
/// object has no `type` (geometry only: `hemobim check` and `mesh` accept it, `hemobim run` refuses it).
pub fn object_physics(
    path: &str,
    spec: &ObjectSpec,
    units: &Units,
) -> Result<Option<ObjectPhysics>> {
    let Some(kind) = &spec.physics else {
        if spec.membrane.is_some() || spec.viscosity_ratio.is_some() {
            return Err(ConfigError::conflict(
                format!("{path}.type"),
                "`membrane` and `viscosity_ratio` need a `type` (\"rbc\", \"capsule\" or \"drop\")",
            ));
        }
        return Ok(None);
    };
    let kind = kind.as_str().ok_or_else(|| {
        ConfigError::invalid(
            format!("{path}.type"),
            kind,
            "a string: \"rbc\", \"capsule\" or \"drop\"",
        )
    })?;
    let membrane: MembraneSpec = match &spec.membrane {
        None => MembraneSpec::default(),
        Some(v) => v
            .clone()
            .try_into()
            .map_err(|e: toml::de::Error| ConfigError::Schema {
                field: format!("{path}.membrane"),
                message: e.message().trim().replace('\n', "; "),
                origin: String::new(),
                location: None,
            })?,
    };
    let lambda_field = format!("{path}.viscosity_ratio");
    let lambda = match &spec.viscosity_ratio {
        None => None,
        Some(v) => {
            let x = v.as_float().or_else(|| v.as_integer().map(|i| i as f64));
            match x {
                Some(x) if x.is_finite() && x > 0.0 => Some(x),
                _ => {
                    return Err(ConfigError::invalid(
                        lambda_field,
                        v,
                        "the viscosity ratio mu_inside/mu_outside must be a finite number > 0",
                    ));
                }
            }
        }
    };
    let g = |name: &str, v: f64| -> Result<f64> {
        Ok(units.modulus_from_n_per_m(positive(
            format!("{path}.membrane.{name}"),
            v,
            "a modulus in N/m",
        )?))
    };
    let kb = |v: f64| -> Result<f64> {
        Ok(units.bending_from_j(positive(
            format!("{path}.membrane.bending_modulus_j"),
            v,
            "the bending modulus in J",
        )?))
    };
    let m = &membrane;
    match kind {
        "rbc" => {
            refuse_fields(
                path,
                kind,
                &[
                    ("law", m.law.is_some()),
                    (
                        "surface_tension_n_per_m",
                        m.surface_tension_n_per_m.is_some(),
                    ),
                ],
            )?;
            let c = positive(
                format!("{path}.membrane.area_ratio"),
                m.area_ratio.unwrap_or(RBC_AREA_RATIO),
                "the Skalak area ratio C",
            )?;
            let h0 = m.spontaneous_curvature_per_um.unwrap_or(0.0);
            if !h0.is_finite() {
                return Err(ConfigError::invalid(
                    format!("{path}.membrane.spontaneous_curvature_per_um"),
                    h0,
                    "a finite curvature in 1/um",
                ));
            }
            Ok(Some(ObjectPhysics::RedBloodCell {
                shear_modulus: g(
                    "shear_modulus_n_per_m",
                    m.shear_modulus_n_per_m.unwrap_or(RBC_SHEAR_MODULUS_N_PER_M),
                )?,
                area_ratio: c,
                bending_modulus: kb(m.bending_modulus_j.unwrap_or(RBC_BENDING_MODULUS_J))?,
                spontaneous_curvature: h0 * units.length_um(),
                viscosity_ratio: lambda.unwrap_or(RBC_VISCOSITY_RATIO),
            }))
        }
        "capsule" => {
            refuse_fields(
                path,
                kind,
                &[
                    (
                        "surface_tension_n_per_m",
                        m.surface_tension_n_per_m.is_some(),
                    ),
                    (
                        "spontaneous_curvature_per_um",
                        m.spontaneous_curvature_per_um.is_some(),
                    ),
                ],
            )?;
            let Some(gs) = m.shear_modulus_n_per_m else {
                return Err(ConfigError::conflict(
                    format!("{path}.membrane.shear_modulus_n_per_m"),
                    "required for type = \"capsule\": the membrane shear modulus G_s in N/m",
                ));
            };
            let law = match m.law.as_deref() {
                None | Some("neo_hookean") => {
                    if m.area_ratio.is_some() {
                        return Err(ConfigError::conflict(
                            format!("{path}.membrane.area_ratio"),
                            "only for law = \"skalak\"; the neo-Hookean law has no area ratio",
                        ));
                    }
                    CapsuleLaw::NeoHookean
                }
                Some("skalak") => {
                    let Some(c) = m.area_ratio else {
                        return Err(ConfigError::conflict(
                            format!("{path}.membrane.area_ratio"),
                            "required for law = \"skalak\": the area ratio C (dimensionless, > 0)",
                        ));
                    };
                    CapsuleLaw::Skalak {
                        area_ratio: positive(
                            format!("{path}.membrane.area_ratio"),
                            c,
                            "the Skalak area ratio C",
                        )?,
                    }
                }
                Some(other) => {
                    return Err(ConfigError::invalid(
                        format!("{path}.membrane.law"),
                        format!("{other:?}"),
                        "\"neo_hookean\" or \"skalak\"",
                    ));
                }
            };
            Ok(Some(ObjectPhysics::Capsule {
                law,
                shear_modulus: g("shear_modulus_n_per_m", gs)?,
                bending_modulus: m.bending_modulus_j.map(kb).transpose()?,
                viscosity_ratio: lambda.unwrap_or(1.0),
            }))
        }
        "drop" => {
            refuse_fields(
                path,
                kind,
                &[
                    ("law", m.law.is_some()),
                    ("shear_modulus_n_per_m", m.shear_modulus_n_per_m.is_some()),
                    ("area_ratio", m.area_ratio.is_some()),
                    ("bending_modulus_j", m.bending_modulus_j.is_some()),
                    (
                        "spontaneous_curvature_per_um",
                        m.spontaneous_curvature_per_um.is_some(),
                    ),
                ],
            )?;
            let Some(sigma) = m.surface_tension_n_per_m else {
                return Err(ConfigError::conflict(
                    format!("{path}.membrane.surface_tension_n_per_m"),
                    "required for type = \"drop\": the surface tension sigma in N/m",
                ));
            };
            Ok(Some(ObjectPhysics::Drop {
                surface_tension: g("surface_tension_n_per_m", sigma)?,
                viscosity_ratio: lambda.unwrap_or(1.0),
            }))
        }
        "vesicle" | "rigid" | "bubble" => Err(ConfigError::not_implemented(
            format!("{path}.type"),
            format!("object type \"{kind}\""),
            "hemobim run simulates type = \"rbc\", \"capsule\" and \"drop\" so far",
        )),
        other => Err(ConfigError::invalid(
            format!("{path}.type"),
            format!("{other:?}"),
            "\"rbc\", \"capsule\" or \"drop\" (\"vesicle\", \"rigid\" and \"bubble\" are not yet \
             implemented)",
        )),
    }
}
