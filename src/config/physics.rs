//! Object physics in a scene: `type`, `viscosity_ratio` and `membrane` of an `[[objects]]` entry, in physical
//! units, with literature defaults.
//!
//! ```toml
//! [[objects]]
//! type = "rbc"                      # "rbc", "capsule", "drop", "vesicle", "rigid" or "bubble"
//! viscosity_ratio = 5.0             # lambda = mu_inside/mu_outside (dimensionless)
//! membrane = { shear_modulus_n_per_m = 5e-6, area_ratio = 100.0, bending_modulus_j = 2e-19 }
//! ```
//!
//! | type | law | `membrane` fields (unit) | defaults |
//! |---|---|---|---|
//! | `rbc` | Skalak + Helfrich (method C) | `shear_modulus_n_per_m` (N/m), `area_ratio` C (1), `bending_modulus_j` (J), `spontaneous_curvature_per_um` (1/um), `bending_method` | 5e-6 N/m, 100, 2e-19 J, 0, `"cotangent_strong"`; lambda 5 |
//! | `capsule` | `law = "neo_hookean"` (default) or `"skalak"`, optional Helfrich bending | `law`, `shear_modulus_n_per_m` (required), `area_ratio` (Skalak only, required), `bending_modulus_j` (optional), `bending_method` (with `bending_modulus_j`) | lambda 1, `"cotangent_strong"` |
//! | `drop` | constant surface tension, `Delta f = 2 sigma H n` | `surface_tension_n_per_m` (required) | lambda 1 |
//! | `vesicle` | Helfrich bending (method C) + global area and volume penalties | `bending_modulus_j` (J), `spontaneous_curvature_per_um` (1/um), `area_penalty_n_per_m` (N/m), `volume_penalty_pa` (Pa), `bending_method` | 0.9e-19 J, 0, `1e3 kappa_B/R^2`, `1e3 kappa_B/R^3`, `"cotangent_strong"`; lambda 1 |
//! | `rigid` | rigid body, prescribed motion `motion = { kind = "prescribed", velocity_m_per_s, angular_velocity_rad_per_s }` | no `membrane` | at rest |
//! | `bubble` | Young-Laplace with a lipid shell: `membrane = { shell = "marmottant", elasticity_n_per_m, buckling_radius_um, water_tension_n_per_m, shell_viscosity_kg_per_s }` or `{ shell = "constant", surface_tension_n_per_m }`; volume drive `drive = { ... }` (below) | 0.55 N/m, the rest radius, 0.072 N/m, 0 |
//!
//! `bending_method` selects the Helfrich discretisation of [`crate::mechanics::bending`] (Guckenberger et
//! al. 2016, CPC 207, 1-23): `"dihedral"` (A), `"cotangent_energy"` (B), `"cotangent_strong"` (C, the
//! default, DESIGN.md section 6), `"belkin"` (D) or `"fitting"` (E); validation/bending/README.md gives their
//! measured accuracy. A and B are exact gradients of a discrete energy; C, D and E are strong forms. In the
//! RBC shear runs of validation/NOTES.md (finding 3) the choice moves the level-2 fold but none prevents it.
//!
//! Vesicles (seed section 2.3): lipid bilayers with bending rigidity, a very strong resistance against area
//! dilatation and a conserved volume, but no shear elasticity. The bending modulus default 0.9e-19 J is
//! the SOPC bilayer value of Rawicz et al. (2000, Biophys. J. 79, 328). The area and volume constraints are
//! the penalties of [`crate::mechanics::constraints`] (Krueger 2012), strong by default: `k_A = 1e3
//! kappa_B/R^2` and `k_V = 1e3 kappa_B/R^3` with `R` the equivalent radius of the initial area, so that
//! bending stresses `~ kappa_B/R^2` change the area by `~ 0.1 %`.
//!
//! Rigid particles move with the prescribed rigid motion `u = U + Omega x (x - c)` about their volume
//! centroid `c`; the solver treats them like a wall (first kind, the traction is the unknown). Force-free
//! rigid particles need six rigid-body unknowns and the force and torque balances in eq. (3.5), which the
//! boundary integral solver does not have: `motion.kind = "force_free"` is refused.
//!
//! Bubbles (seed chapter 2, [Pub3]): the Marmottant lipid shell (Marmottant et al. 2005, J. Acoust. Soc.
//! Am. 118, 3499), whose elasticity `chi = 0.55 N/m` and shell viscosity `kappa_s = 7.2e-9 kg/s` they
//! fitted to SonoVue; the default `kappa_s` is 0 (the run supplies the area rate `A' = 2 Q/R` of a sphere
//! when it is given). The buckling radius defaults to the rest radius (tension-free at rest), the ruptured
//! tension to that of water, 0.072 N/m. The `drive` table:
//!
//! ```toml
//! drive = { kind = "prescribed", form = "volume", amplitude = 0.1, frequency_hz = 1e5, t_on_s = 0.0, t_off_s = 1e-4, ramp_s = 1e-5 }
//! drive = { kind = "gas_pressure", pressure_amplitude_pa = 5e4, frequency_hz = 1e5, t_on_s = 0.0, t_off_s = 1e-4,
//!           ambient_pressure_pa = 101325.0, polytropic_exponent = 1.07 }
//! drive = { kind = "none" }   # Q = 0: a passive bubble of fixed volume
//! ```
//!
//! `prescribed`: `V(t) = V0 (1 + eps s(t))` (or `R(t) = R0 (1 + eps s(t))` with `form = "radius"`),
//! `s(t) = w(t) sin(2 pi f (t - t_on))` in the pulse window (sharp edges, or `sin^2` ramps of `ramp_s`), with
//! the exact flux `Q = dV/dt` ([`crate::scene::drive`]); `gas_pressure`: the inertialess Rayleigh-Plesset
//! balance with the far-field pressure `p0 + p_a s(t)` gives `R'` at the bubble's current equivalent radius
//! and `Q = 4 pi R^2 R'` (polytropic exponent 1.07 as Marmottant et al. 2005; `t_off_s` may be omitted for a
//! drive that never stops, with sharp edges). A drive whose period is shorter than a fixed time step is
//! refused.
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
use crate::mechanics::bending::BendingMethod;
use crate::scene::drive::{PulseEdge, PulseWindow, SinusoidalPhase};

/// RBC shear modulus default, N/m (Evans and Skalak 1980).
pub const RBC_SHEAR_MODULUS_N_PER_M: f64 = 5e-6;
/// RBC Skalak area ratio default `C` (dimensionless; Skalak et al. 1973).
pub const RBC_AREA_RATIO: f64 = 100.0;
/// RBC bending modulus default, J (Mohandas and Evans 1994).
pub const RBC_BENDING_MODULUS_J: f64 = 2e-19;
/// RBC inner/outer viscosity ratio default (Pozrikidis 2003).
pub const RBC_VISCOSITY_RATIO: f64 = 5.0;
/// Default bending discretisation of an RBC (`membrane.bending_method`): see the module documentation.
pub const RBC_BENDING_METHOD: BendingMethod = BendingMethod::CotangentStrongC;

/// Vesicle bending modulus default, J (SOPC bilayer; Rawicz et al. 2000).
pub const VESICLE_BENDING_MODULUS_J: f64 = 0.9e-19;
/// Vesicle penalty strength: `k_A = VESICLE_PENALTY kappa_B/R^2`, `k_V = VESICLE_PENALTY kappa_B/R^3`.
pub const VESICLE_PENALTY: f64 = 1e3;
/// Marmottant shell elasticity default `chi`, N/m (SonoVue fit of Marmottant et al. 2005).
pub const BUBBLE_SHELL_ELASTICITY_N_PER_M: f64 = 0.55;
/// Surface tension of water, the ruptured-shell tension default, N/m.
pub const WATER_TENSION_N_PER_M: f64 = 0.072;
/// Ambient pressure default, Pa (one atmosphere).
pub const AMBIENT_PRESSURE_PA: f64 = 101_325.0;
/// Polytropic exponent default of the gas-pressure law (Marmottant et al. 2005).
pub const POLYTROPIC_EXPONENT: f64 = 1.07;

/// The prescribed rigid motion of a rigid particle (internal units).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RigidMotion {
    /// Translational velocity `U` of the volume centroid (internal `L0/T0`).
    pub velocity: [f64; 3],
    /// Angular velocity `Omega` (internal `1/T0`).
    pub angular_velocity: [f64; 3],
}

/// The tension law of a bubble's interface (internal units).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum BubbleShellLaw {
    /// Marmottant lipid shell.
    Marmottant {
        /// Elasticity `chi` (internal `mu0 L0/T0`).
        elasticity: f64,
        /// Buckling radius `R_b` (internal `L0`); `None`: the rest radius of the initial mesh.
        buckling_radius: Option<f64>,
        /// Ruptured (water) tension (internal `mu0 L0/T0`).
        water_tension: f64,
    },
    /// Constant surface tension (internal `mu0 L0/T0`).
    Constant(f64),
}

/// The pulse window of a bubble drive (internal times).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DriveWindow {
    /// Frequency `f` (internal `1/T0`).
    pub frequency: f64,
    /// Start of the window.
    pub t_on: f64,
    /// End of the window (infinite: never stops).
    pub t_off: f64,
    /// Ramp of smooth edges; `None`: sharp edges.
    pub ramp: Option<f64>,
}

/// The volume drive of a bubble (internal units).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum BubbleDriveConfig {
    /// No drive: `Q = 0`.
    None,
    /// Prescribed sinusoidal volume or radius ([`crate::scene::drive::PrescribedDrive`]).
    Prescribed {
        /// Relative amplitude `eps`, `|eps| < 1`.
        amplitude: f64,
        /// Whether the radius (not the volume) oscillates sinusoidally.
        radius_form: bool,
        /// Frequency and window.
        window: DriveWindow,
    },
    /// Inertialess gas-pressure law ([`crate::scene::drive::GasPressureBubble`]).
    GasPressure {
        /// Acoustic pressure amplitude `p_a` (internal `mu0/T0`).
        pressure_amplitude: f64,
        /// Ambient pressure `p0` (internal `mu0/T0`).
        ambient_pressure: f64,
        /// Polytropic exponent `kappa`.
        polytropic_exponent: f64,
        /// Frequency and window.
        window: DriveWindow,
    },
}

impl DriveWindow {
    /// The windowed sinusoidal phase of [`crate::scene::drive`], with its checks (a ramp at most half the
    /// window; a whole number of cycles in a finite window with sharp edges).
    pub fn phase(&self) -> std::result::Result<SinusoidalPhase, crate::scene::SceneError> {
        let edge = match self.ramp {
            None => PulseEdge::Sharp,
            Some(ramp) => PulseEdge::Smooth { ramp },
        };
        SinusoidalPhase::new(
            self.frequency,
            PulseWindow::new(self.t_on, self.t_off, edge)?,
        )
    }
}

impl BubbleDriveConfig {
    /// The drive's frequency, if it oscillates.
    pub fn frequency(&self) -> Option<f64> {
        match self {
            BubbleDriveConfig::None => None,
            BubbleDriveConfig::Prescribed { window, .. }
            | BubbleDriveConfig::GasPressure { window, .. } => Some(window.frequency),
        }
    }
}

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
        /// The bending discretisation (`membrane.bending_method`; default [`RBC_BENDING_METHOD`]).
        bending_method: BendingMethod,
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
        /// The bending discretisation (`membrane.bending_method`, only with a bending modulus; default
        /// method C).
        bending_method: BendingMethod,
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
    /// A vesicle: Helfrich bending with strong global area and volume penalties, no shear elasticity.
    Vesicle {
        /// Helfrich bending modulus `kappa_B` (internal `mu0 L0^3/T0`).
        bending_modulus: f64,
        /// Spontaneous curvature `H0` (internal `1/L0`).
        spontaneous_curvature: f64,
        /// Area penalty `k_A` (internal `mu0 L0/T0`); `None`: `1e3 kappa_B/R^2` of the initial mesh.
        area_penalty: Option<f64>,
        /// Volume penalty `k_V` (internal `mu0/T0`); `None`: `1e3 kappa_B/R^3` of the initial mesh.
        volume_penalty: Option<f64>,
        /// The bending discretisation (`membrane.bending_method`; default method C).
        bending_method: BendingMethod,
        /// `lambda`.
        viscosity_ratio: f64,
    },
    /// A rigid particle with prescribed motion.
    Rigid {
        /// The motion.
        motion: RigidMotion,
    },
    /// A gas bubble (`lambda = 0`) with a lipid shell and a volume drive.
    Bubble {
        /// The tension law.
        shell: BubbleShellLaw,
        /// Shell dilatational viscosity `kappa_s` (internal `mu0 L0`).
        shell_viscosity: f64,
        /// The volume drive.
        drive: BubbleDriveConfig,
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
            }
            | ObjectPhysics::Vesicle {
                viscosity_ratio, ..
            } => *viscosity_ratio,
            // A rigid particle is the limit lambda -> infinity; the solver treats it as a wall (lb = 1).
            ObjectPhysics::Rigid { .. } => 1.0,
            ObjectPhysics::Bubble { .. } => 0.0,
        }
    }

    /// The type's name as written in the scene file.
    pub fn type_name(&self) -> &'static str {
        match self {
            ObjectPhysics::RedBloodCell { .. } => "rbc",
            ObjectPhysics::Capsule { .. } => "capsule",
            ObjectPhysics::Drop { .. } => "drop",
            ObjectPhysics::Vesicle { .. } => "vesicle",
            ObjectPhysics::Rigid { .. } => "rigid",
            ObjectPhysics::Bubble { .. } => "bubble",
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
    area_penalty_n_per_m: Option<f64>,
    volume_penalty_pa: Option<f64>,
    shell: Option<String>,
    elasticity_n_per_m: Option<f64>,
    buckling_radius_um: Option<f64>,
    water_tension_n_per_m: Option<f64>,
    shell_viscosity_kg_per_s: Option<f64>,
    bending_method: Option<String>,
}

impl MembraneSpec {
    /// The names of the fields that are given.
    fn given(&self) -> Vec<&'static str> {
        let all = [
            ("law", self.law.is_some()),
            (
                "shear_modulus_n_per_m",
                self.shear_modulus_n_per_m.is_some(),
            ),
            ("area_ratio", self.area_ratio.is_some()),
            ("bending_modulus_j", self.bending_modulus_j.is_some()),
            (
                "spontaneous_curvature_per_um",
                self.spontaneous_curvature_per_um.is_some(),
            ),
            (
                "surface_tension_n_per_m",
                self.surface_tension_n_per_m.is_some(),
            ),
            ("area_penalty_n_per_m", self.area_penalty_n_per_m.is_some()),
            ("volume_penalty_pa", self.volume_penalty_pa.is_some()),
            ("shell", self.shell.is_some()),
            ("elasticity_n_per_m", self.elasticity_n_per_m.is_some()),
            ("buckling_radius_um", self.buckling_radius_um.is_some()),
            (
                "water_tension_n_per_m",
                self.water_tension_n_per_m.is_some(),
            ),
            (
                "shell_viscosity_kg_per_s",
                self.shell_viscosity_kg_per_s.is_some(),
            ),
            ("bending_method", self.bending_method.is_some()),
        ];
        all.into_iter()
            .filter(|(_, g)| *g)
            .map(|(n, _)| n)
            .collect()
    }

    /// Refuse every given field not in `allowed`.
    fn only(&self, path: &str, kind: &str, allowed: &[&str]) -> Result<()> {
        for name in self.given() {
            if !allowed.contains(&name) {
                return Err(ConfigError::conflict(
                    format!("{path}.membrane.{name}"),
                    format!("not a parameter of type = \"{kind}\"; remove it"),
                ));
            }
        }
        Ok(())
    }
}

/// Raw `motion = { ... }` of a rigid particle.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct MotionSpec {
    kind: String,
    velocity_m_per_s: Option<[f64; 3]>,
    angular_velocity_rad_per_s: Option<[f64; 3]>,
}

/// Raw `drive = { ... }` of a bubble.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct DriveSpec {
    kind: String,
    form: Option<String>,
    amplitude: Option<f64>,
    frequency_hz: Option<f64>,
    t_on_s: Option<f64>,
    t_off_s: Option<f64>,
    ramp_s: Option<f64>,
    pressure_amplitude_pa: Option<f64>,
    ambient_pressure_pa: Option<f64>,
    polytropic_exponent: Option<f64>,
}

fn sub_table<T: serde::de::DeserializeOwned>(field: String, v: &toml::Value) -> Result<T> {
    v.clone()
        .try_into()
        .map_err(|e: toml::de::Error| ConfigError::Schema {
            field,
            message: e.message().trim().replace('\n', "; "),
            origin: String::new(),
            location: None,
        })
}

fn finite3(field: String, v: [f64; 3], what: &str) -> Result<[f64; 3]> {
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

/// The prescribed motion of rigid particle `path` (internal units).
fn rigid_motion(path: &str, spec: Option<&toml::Value>, units: &Units) -> Result<RigidMotion> {
    let Some(v) = spec else {
        return Ok(RigidMotion {
            velocity: [0.0; 3],
            angular_velocity: [0.0; 3],
        });
    };
    let m: MotionSpec = sub_table(format!("{path}.motion"), v)?;
    match m.kind.as_str() {
        "prescribed" => {
            let u = finite3(
                format!("{path}.motion.velocity_m_per_s"),
                m.velocity_m_per_s.unwrap_or([0.0; 3]),
                "a velocity in m/s",
            )?;
            let w = finite3(
                format!("{path}.motion.angular_velocity_rad_per_s"),
                m.angular_velocity_rad_per_s.unwrap_or([0.0; 3]),
                "an angular velocity in rad/s",
            )?;
            Ok(RigidMotion {
                velocity: u.map(|c| c / units.velocity_scale_m_per_s()),
                angular_velocity: w.map(|c| c * units.time_s),
            })
        }
        "force_free" => Err(ConfigError::not_implemented(
            format!("{path}.motion.kind"),
            "force-free rigid particles (six rigid-body unknowns with the force and torque balances in \
             eq. (3.5); the boundary integral solver has prescribed motion only)",
            "give motion = { kind = \"prescribed\", velocity_m_per_s = [..], angular_velocity_rad_per_s = [..] }, \
             or model the particle as a capsule or drop with a large viscosity_ratio",
        )),
        other => Err(ConfigError::invalid(
            format!("{path}.motion.kind"),
            format!("{other:?}"),
            "\"prescribed\" (\"force_free\" is not implemented)",
        )),
    }
}

/// The drive of bubble `path` (internal units).
fn bubble_drive(
    path: &str,
    spec: Option<&toml::Value>,
    units: &Units,
) -> Result<BubbleDriveConfig> {
    let Some(v) = spec else {
        return Err(ConfigError::conflict(
            format!("{path}.drive"),
            "required for type = \"bubble\": drive = { kind = \"prescribed\" | \"gas_pressure\" | \"none\", ... }",
        ));
    };
    let d: DriveSpec = sub_table(format!("{path}.drive"), v)?;
    let given = [
        ("form", d.form.is_some()),
        ("amplitude", d.amplitude.is_some()),
        ("frequency_hz", d.frequency_hz.is_some()),
        ("t_on_s", d.t_on_s.is_some()),
        ("t_off_s", d.t_off_s.is_some()),
        ("ramp_s", d.ramp_s.is_some()),
        ("pressure_amplitude_pa", d.pressure_amplitude_pa.is_some()),
        ("ambient_pressure_pa", d.ambient_pressure_pa.is_some()),
        ("polytropic_exponent", d.polytropic_exponent.is_some()),
    ];
    let only = |allowed: &[&str]| -> Result<()> {
        for (name, present) in given {
            if present && !allowed.contains(&name) {
                return Err(ConfigError::conflict(
                    format!("{path}.drive.{name}"),
                    format!("not a parameter of drive kind = \"{}\"; remove it", d.kind),
                ));
            }
        }
        Ok(())
    };
    let window = |d: &DriveSpec| -> Result<DriveWindow> {
        let Some(f) = d.frequency_hz else {
            return Err(ConfigError::conflict(
                format!("{path}.drive.frequency_hz"),
                "required: the ultrasound frequency in Hz",
            ));
        };
        let f = positive(
            format!("{path}.drive.frequency_hz"),
            f,
            "the frequency in Hz",
        )?;
        let t_on = d.t_on_s.unwrap_or(0.0);
        if !t_on.is_finite() {
            return Err(ConfigError::invalid(
                format!("{path}.drive.t_on_s"),
                t_on,
                "a finite start time in s",
            ));
        }
        let t_off = d.t_off_s.unwrap_or(f64::INFINITY);
        if t_off.is_nan() || t_off <= t_on {
            return Err(ConfigError::invalid(
                format!("{path}.drive.t_off_s"),
                t_off,
                format!("the end of the pulse window must be later than t_on_s = {t_on} s"),
            ));
        }
        let ramp = d
            .ramp_s
            .map(|r| positive(format!("{path}.drive.ramp_s"), r, "the ramp duration in s"))
            .transpose()?;
        let w = DriveWindow {
            frequency: f * units.time_s,
            t_on: units.time_from_s(t_on),
            t_off: if t_off.is_finite() {
                units.time_from_s(t_off)
            } else {
                t_off
            },
            ramp: ramp.map(|r| units.time_from_s(r)),
        };
        // The drive module's own checks (ramp at most half the window, whole cycles with sharp edges).
        w.phase().map_err(|e| {
            ConfigError::invalid(format!("{path}.drive"), format!("{d:?}"), e.to_string())
        })?;
        Ok(w)
    };
    match d.kind.as_str() {
        "none" => {
            only(&[])?;
            Ok(BubbleDriveConfig::None)
        }
        "prescribed" => {
            only(&[
                "form",
                "amplitude",
                "frequency_hz",
                "t_on_s",
                "t_off_s",
                "ramp_s",
            ])?;
            let Some(eps) = d.amplitude else {
                return Err(ConfigError::conflict(
                    format!("{path}.drive.amplitude"),
                    "required for drive kind = \"prescribed\": the relative amplitude eps, |eps| < 1",
                ));
            };
            if !(eps.is_finite() && eps.abs() < 1.0) {
                return Err(ConfigError::invalid(
                    format!("{path}.drive.amplitude"),
                    eps,
                    "a relative amplitude with |amplitude| < 1 (the volume must stay positive)",
                ));
            }
            let radius_form = match d.form.as_deref() {
                None | Some("volume") => false,
                Some("radius") => true,
                Some(other) => {
                    return Err(ConfigError::invalid(
                        format!("{path}.drive.form"),
                        format!("{other:?}"),
                        "\"volume\" (V = V0 (1 + eps s)) or \"radius\" (R = R0 (1 + eps s))",
                    ));
                }
            };
            Ok(BubbleDriveConfig::Prescribed {
                amplitude: eps,
                radius_form,
                window: window(&d)?,
            })
        }
        "gas_pressure" => {
            only(&[
                "pressure_amplitude_pa",
                "frequency_hz",
                "t_on_s",
                "t_off_s",
                "ramp_s",
                "ambient_pressure_pa",
                "polytropic_exponent",
            ])?;
            let Some(pa) = d.pressure_amplitude_pa else {
                return Err(ConfigError::conflict(
                    format!("{path}.drive.pressure_amplitude_pa"),
                    "required for drive kind = \"gas_pressure\": the acoustic pressure amplitude in Pa",
                ));
            };
            if !pa.is_finite() {
                return Err(ConfigError::invalid(
                    format!("{path}.drive.pressure_amplitude_pa"),
                    pa,
                    "a finite pressure in Pa",
                ));
            }
            let p0 = positive(
                format!("{path}.drive.ambient_pressure_pa"),
                d.ambient_pressure_pa.unwrap_or(AMBIENT_PRESSURE_PA),
                "the ambient pressure in Pa",
            )?;
            let kappa = positive(
                format!("{path}.drive.polytropic_exponent"),
                d.polytropic_exponent.unwrap_or(POLYTROPIC_EXPONENT),
                "the polytropic exponent",
            )?;
            Ok(BubbleDriveConfig::GasPressure {
                pressure_amplitude: pa / units.stress_scale_pa(),
                ambient_pressure: p0 / units.stress_scale_pa(),
                polytropic_exponent: kappa,
                window: window(&d)?,
            })
        }
        other => Err(ConfigError::invalid(
            format!("{path}.drive.kind"),
            format!("{other:?}"),
            "\"prescribed\", \"gas_pressure\" or \"none\"",
        )),
    }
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

/// The bending method of `membrane.bending_method` of object `path` ([`BendingMethod::name`]), or `default`
/// when it is not given.
fn bending_method(
    path: &str,
    given: Option<&str>,
    default: BendingMethod,
) -> Result<BendingMethod> {
    match given {
        None => Ok(default),
        Some(name) => BendingMethod::from_name(name).ok_or_else(|| {
            ConfigError::invalid(
                format!("{path}.membrane.bending_method"),
                format!("{name:?}"),
                "\"dihedral\" (A), \"cotangent_energy\" (B), \"cotangent_strong\" (C), \"belkin\" (D) or \
                 \"fitting\" (E)",
            )
        }),
    }
}

/// Validates `mesh_motion` of object `path` (`objects[2]`) against its physics and gives the default by type
/// ([`crate::scene::mesh_motion`]): `"normal_relaxed"` for drops, vesicles and bubbles (no reference
/// state: the normal velocity plus a tangential mesh relaxation keeps the mesh regular), `"material"` for
/// RBCs, capsules and rigid particles. RBCs and capsules may also take `"normal_relaxed"`: an ALE mesh,
/// whose vertices carry their material points on the stress-free surface (the shape must then be analytic;
/// checked with the shape by [`super::validate`]). A rigid particle moves rigidly and must be `"material"`.
/// An object without `type` is geometry only and stays `"material"`.
pub fn mesh_motion(
    path: &str,
    spec: &ObjectSpec,
    physics: Option<&ObjectPhysics>,
) -> Result<crate::scene::mesh_motion::MeshMotion> {
    use crate::scene::mesh_motion::MeshMotion;
    let field = format!("{path}.mesh_motion");
    let free = matches!(
        physics,
        Some(
            ObjectPhysics::Drop { .. }
                | ObjectPhysics::Vesicle { .. }
                | ObjectPhysics::Bubble { .. }
        )
    );
    let elastic = matches!(
        physics,
        Some(ObjectPhysics::RedBloodCell { .. } | ObjectPhysics::Capsule { .. })
    );
    let given = match spec.mesh_motion.as_deref() {
        None => None,
        Some("material") => Some(MeshMotion::Material),
        Some("normal_relaxed") => Some(MeshMotion::NormalRelaxed),
        Some(other) => {
            return Err(ConfigError::invalid(
                field,
                format!("{other:?}"),
                "\"material\" (vertices move with the fluid) or \"normal_relaxed\" (normal velocity plus a \
                 tangential mesh relaxation; drops, vesicles, bubbles, and RBCs and capsules with an ALE \
                 reference)",
            ));
        }
    };
    match (given, free || elastic) {
        (None, _) if free => Ok(MeshMotion::NormalRelaxed),
        (None, _) => Ok(MeshMotion::Material),
        (Some(MeshMotion::NormalRelaxed), false) => Err(ConfigError::invalid(
            field,
            "\"normal_relaxed\"",
            format!(
                "only \"material\" for type = \"{}\": it moves rigidly (or has no physics); \
                 \"normal_relaxed\" is for drops, vesicles, bubbles, RBCs and capsules",
                physics.map_or("(none)", ObjectPhysics::type_name)
            ),
        )),
        (Some(m), _) => Ok(m),
    }
}

/// Validates `type`, `viscosity_ratio` and `membrane` of object `path` (`objects[2]`); `None` when the
/// object has no `type` (geometry only: `hemobim check` and `mesh` accept it, `hemobim run` refuses it).
pub fn object_physics(
    path: &str,
    spec: &ObjectSpec,
    units: &Units,
) -> Result<Option<ObjectPhysics>> {
    let Some(kind) = &spec.physics else {
        if spec.membrane.is_some()
            || spec.viscosity_ratio.is_some()
            || spec.motion.is_some()
            || spec.drive.is_some()
        {
            return Err(ConfigError::conflict(
                format!("{path}.type"),
                "`membrane`, `viscosity_ratio`, `motion` and `drive` need a `type` (\"rbc\", \"capsule\", \"drop\", \"vesicle\", \
                 \"rigid\" or \"bubble\")",
            ));
        }
        return Ok(None);
    };
    let kind = kind.as_str().ok_or_else(|| {
        ConfigError::invalid(
            format!("{path}.type"),
            kind,
            "a string: \"rbc\", \"capsule\", \"drop\", \"vesicle\", \"rigid\" or \"bubble\"",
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
    if spec.motion.is_some() && kind != "rigid" {
        return Err(ConfigError::conflict(
            format!("{path}.motion"),
            format!("only for type = \"rigid\", not \"{kind}\"; remove it"),
        ));
    }
    if spec.drive.is_some() && kind != "bubble" {
        return Err(ConfigError::conflict(
            format!("{path}.drive"),
            format!("only for type = \"bubble\", not \"{kind}\"; remove it"),
        ));
    }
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
                bending_method: bending_method(
                    path,
                    m.bending_method.as_deref(),
                    RBC_BENDING_METHOD,
                )?,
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
            if m.bending_method.is_some() && m.bending_modulus_j.is_none() {
                return Err(ConfigError::conflict(
                    format!("{path}.membrane.bending_method"),
                    "only with bending_modulus_j: a capsule without a bending modulus has no bending",
                ));
            }
            Ok(Some(ObjectPhysics::Capsule {
                law,
                shear_modulus: g("shear_modulus_n_per_m", gs)?,
                bending_modulus: m.bending_modulus_j.map(kb).transpose()?,
                bending_method: bending_method(
                    path,
                    m.bending_method.as_deref(),
                    BendingMethod::CotangentStrongC,
                )?,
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
                    ("bending_method", m.bending_method.is_some()),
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
        "vesicle" => {
            m.only(
                path,
                kind,
                &[
                    "bending_modulus_j",
                    "spontaneous_curvature_per_um",
                    "area_penalty_n_per_m",
                    "volume_penalty_pa",
                    "bending_method",
                ],
            )?;
            let h0 = m.spontaneous_curvature_per_um.unwrap_or(0.0);
            if !h0.is_finite() {
                return Err(ConfigError::invalid(
                    format!("{path}.membrane.spontaneous_curvature_per_um"),
                    h0,
                    "a finite curvature in 1/um",
                ));
            }
            let area_penalty = m
                .area_penalty_n_per_m
                .map(|k| g("area_penalty_n_per_m", k))
                .transpose()?;
            let volume_penalty = m
                .volume_penalty_pa
                .map(|k| {
                    positive(
                        format!("{path}.membrane.volume_penalty_pa"),
                        k,
                        "the volume penalty (a pressure) in Pa",
                    )
                    .map(|k| k / units.stress_scale_pa())
                })
                .transpose()?;
            Ok(Some(ObjectPhysics::Vesicle {
                bending_modulus: kb(m.bending_modulus_j.unwrap_or(VESICLE_BENDING_MODULUS_J))?,
                spontaneous_curvature: h0 * units.length_um(),
                area_penalty,
                volume_penalty,
                bending_method: bending_method(
                    path,
                    m.bending_method.as_deref(),
                    BendingMethod::CotangentStrongC,
                )?,
                viscosity_ratio: lambda.unwrap_or(1.0),
            }))
        }
        "rigid" => {
            m.only(path, kind, &[])?;
            if spec.viscosity_ratio.is_some() {
                return Err(ConfigError::conflict(
                    format!("{path}.viscosity_ratio"),
                    "a rigid particle has no inner flow; remove viscosity_ratio",
                ));
            }
            Ok(Some(ObjectPhysics::Rigid {
                motion: rigid_motion(path, spec.motion.as_ref(), units)?,
            }))
        }
        "bubble" => {
            if spec.viscosity_ratio.is_some() {
                return Err(ConfigError::conflict(
                    format!("{path}.viscosity_ratio"),
                    "a gas bubble has viscosity ratio 0 by definition; remove viscosity_ratio",
                ));
            }
            let shell = match m.shell.as_deref() {
                None | Some("marmottant") => {
                    m.only(
                        path,
                        kind,
                        &[
                            "shell",
                            "elasticity_n_per_m",
                            "buckling_radius_um",
                            "water_tension_n_per_m",
                            "shell_viscosity_kg_per_s",
                        ],
                    )?;
                    BubbleShellLaw::Marmottant {
                        elasticity: g(
                            "elasticity_n_per_m",
                            m.elasticity_n_per_m
                                .unwrap_or(BUBBLE_SHELL_ELASTICITY_N_PER_M),
                        )?,
                        buckling_radius: m
                            .buckling_radius_um
                            .map(|r| {
                                positive(
                                    format!("{path}.membrane.buckling_radius_um"),
                                    r,
                                    "the buckling radius in um",
                                )
                                .map(|r| units.length_from_um(r))
                            })
                            .transpose()?,
                        water_tension: g(
                            "water_tension_n_per_m",
                            m.water_tension_n_per_m.unwrap_or(WATER_TENSION_N_PER_M),
                        )?,
                    }
                }
                Some("constant") => {
                    m.only(
                        path,
                        kind,
                        &[
                            "shell",
                            "surface_tension_n_per_m",
                            "shell_viscosity_kg_per_s",
                        ],
                    )?;
                    let Some(sigma) = m.surface_tension_n_per_m else {
                        return Err(ConfigError::conflict(
                            format!("{path}.membrane.surface_tension_n_per_m"),
                            "required for shell = \"constant\": the surface tension in N/m",
                        ));
                    };
                    BubbleShellLaw::Constant(g("surface_tension_n_per_m", sigma)?)
                }
                Some(other) => {
                    return Err(ConfigError::invalid(
                        format!("{path}.membrane.shell"),
                        format!("{other:?}"),
                        "\"marmottant\" (lipid shell) or \"constant\" (clean interface)",
                    ));
                }
            };
            let kappa_s = m.shell_viscosity_kg_per_s.unwrap_or(0.0);
            if !(kappa_s.is_finite() && kappa_s >= 0.0) {
                return Err(ConfigError::invalid(
                    format!("{path}.membrane.shell_viscosity_kg_per_s"),
                    kappa_s,
                    "a shell viscosity >= 0 in kg/s",
                ));
            }
            Ok(Some(ObjectPhysics::Bubble {
                shell,
                shell_viscosity: kappa_s / (units.viscosity_pa_s * units.length_m),
                drive: bubble_drive(path, spec.drive.as_ref(), units)?,
            }))
        }
        other => Err(ConfigError::invalid(
            format!("{path}.type"),
            format!("{other:?}"),
            "\"rbc\", \"capsule\", \"drop\", \"vesicle\", \"rigid\" or \"bubble\"",
        )),
    }
}
