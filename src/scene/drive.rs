//! Ultrasound volume drives of bubbles (DESIGN.md section 6): a prescribed sinusoidal volume or radius in a
//! pulse window, with its exact volume flux `Q = dV/dt`, and the inertialess gas-pressure law that gives the
//! radius rate `R'` for the time integrator.
//!
//! # Pulse window
//!
//! The envelope `w(t)` is 1 inside `[t_on, t_off]` and 0 outside. With sharp edges it jumps; with smooth
//! edges of length `tau` it rises as `sin^2(pi (t - t_on)/(2 tau))` on `[t_on, t_on + tau]` and falls as
//! `sin^2(pi (t_off - t)/(2 tau))` on `[t_off - tau, t_off]`, so `w` and `w'` are continuous
//! (`w' = (pi/(2 tau)) sin(pi (t - t_on)/tau)` on the rise).
//!
//! # Prescribed oscillation
//!
//! With the phase `s(t) = w(t) sin(2 pi f (t - t_on))`, the drive is either
//!
//! ```text
//! volume form:  V(t) = V0 (1 + eps s(t)),        Q = dV/dt = V0 eps s'(t)
//! radius form:  R(t) = R0 (1 + eps s(t)),        V = (4/3) pi R^3,  Q = 4 pi R^2 R0 eps s'(t)
//! ```
//!
//! with `R0 = (3 V0/(4 pi))^(1/3)`, `s' = w' sin(2 pi f (t - t_on)) + 2 pi f w cos(2 pi f (t - t_on))`, and
//! `|eps| < 1` so that the volume stays positive. The oscillation starts at zero phase at `t_on`, so `V` is
//! continuous there. With sharp edges `V` is continuous at `t_off` only after a whole number of cycles, so the
//! window must hold one (`f (t_off - t_on)` an integer to 1e-9); `Q` jumps at sharp edges, and its value at
//! `t_on` and `t_off` is the one inside the window.
//!
//! # Gas-pressure law
//!
//! An inertialess spherical bubble of radius `R` in liquid of viscosity `mu` obeys (Rayleigh-Plesset without
//! inertia; Marmottant et al. 2005, J. Acoust. Soc. Am. 118, 3499, with the shell viscosity `kappa_s`)
//!
//! ```text
//! p_g(R) - p_inf(t) = 2 sigma(R)/R + 4 mu R'/R + 4 kappa_s R'/R^2,
//! p_g(R) = p_g0 (R0/R)^(3 kappa),   p_g0 = p0 + 2 sigma(R0)/R0,
//! ```
//!
//! with polytropic exponent `kappa` (1 isothermal, 1.4 adiabatic air) and the gas pressure `p_g0` that holds
//! the bubble at rest at `R0` under the ambient pressure `p0`. The far-field pressure is
//! `p_inf(t) = p0 + p_a s(t)` with the acoustic amplitude `p_a` and the windowed phase `s(t)` of a
//! [`SinusoidalPhase`]. Solved for the rate:
//!
//! ```text
//! R' = (p_g(R) - p_inf(t) - 2 sigma(R)/R) / (4 mu/R + 4 kappa_s/R^2),    Q = 4 pi R^2 R'.
//! ```
//!
//! Units: any consistent set; internally lengths `L0`, times `T0`, pressures and `mu/T` in `mu0/T0`,
//! tensions in `mu0 L0/T0`, `kappa_s` in `mu0 L0`.

use std::f64::consts::PI;

use crate::mechanics::shell::{MarmottantShell, TensionLaw};
use crate::scene::error::{Result, SceneError, finite, non_negative, positive};

/// How the pulse window switches on and off.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PulseEdge {
    /// The envelope jumps between 0 and 1.
    Sharp,
    /// `sin^2` ramps of length `ramp` (time) at both ends (module docs).
    Smooth {
        /// Ramp duration `tau > 0`, at most half the window.
        ramp: f64,
    },
}

/// The pulse window `[t_on, t_off]` of a drive, with its edges (module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PulseWindow {
    /// Start time.
    pub t_on: f64,
    /// End time, `> t_on` (may be infinite for a drive that never stops, with sharp edges).
    pub t_off: f64,
    /// Edge shape.
    pub edge: PulseEdge,
}

impl PulseWindow {
    /// A window, validated: `t_on` finite, `t_off > t_on`, a smooth ramp in `(0, (t_off - t_on)/2]`.
    pub fn new(t_on: f64, t_off: f64, edge: PulseEdge) -> Result<Self> {
        finite("t_on", t_on)?;
        if t_off.is_nan() || t_off <= t_on {
            return Err(SceneError::InvalidParameter {
                name: "t_off",
                value: t_off,
                allowed: format!("must be later than t_on = {t_on}"),
            });
        }
        if let PulseEdge::Smooth { ramp } = edge {
            positive("ramp", ramp)?;
            if ramp > 0.5 * (t_off - t_on) {
                return Err(SceneError::InvalidParameter {
                    name: "ramp",
                    value: ramp,
                    allowed: format!(
                        "must be at most half the window (t_off - t_on)/2 = {}",
                        0.5 * (t_off - t_on)
                    ),
                });
            }
        }
        Ok(Self { t_on, t_off, edge })
    }

    /// The envelope `w(t)` and its derivative `w'(t)` (module docs).
    pub fn envelope(&self, t: f64) -> (f64, f64) {
        if t < self.t_on || t > self.t_off {
            return (0.0, 0.0);
        }
        match self.edge {
            PulseEdge::Sharp => (1.0, 0.0),
            PulseEdge::Smooth { ramp } => {
                let rise = t - self.t_on;
                let fall = self.t_off - t;
                if rise < ramp {
                    let a = PI * rise / (2.0 * ramp);
                    (a.sin().powi(2), PI / (2.0 * ramp) * (2.0 * a).sin())
                } else if fall < ramp {
                    let a = PI * fall / (2.0 * ramp);
                    (a.sin().powi(2), -PI / (2.0 * ramp) * (2.0 * a).sin())
                } else {
                    (1.0, 0.0)
                }
            }
        }
    }
}

/// The windowed phase `s(t) = w(t) sin(2 pi f (t - t_on))` shared by the prescribed drives and the acoustic
/// pressure (module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SinusoidalPhase {
    /// Frequency `f > 0` (1/time).
    pub frequency: f64,
    /// The pulse window.
    pub window: PulseWindow,
}

impl SinusoidalPhase {
    /// A phase of frequency `f > 0` in `window`. With sharp edges and a finite window, the window must hold a
    /// whole number of cycles (module docs).
    pub fn new(frequency: f64, window: PulseWindow) -> Result<Self> {
        positive("frequency", frequency)?;
        if window.edge == PulseEdge::Sharp && window.t_off.is_finite() {
            let cycles = frequency * (window.t_off - window.t_on);
            if (cycles - cycles.round()).abs() > 1e-9 * cycles.max(1.0) || cycles.round() < 1.0 {
                return Err(SceneError::InvalidParameter {
                    name: "t_off",
                    value: window.t_off,
                    allowed: format!(
                        "with sharp edges the window [t_on, t_off] must hold a whole number (>= 1) of cycles, \
                         frequency (t_off - t_on) = {cycles}; use smooth edges or t_off = t_on + n/frequency"
                    ),
                });
            }
        }
        Ok(Self { frequency, window })
    }

    /// `s(t)` and `s'(t)`.
    pub fn value_and_rate(&self, t: f64) -> (f64, f64) {
        let (w, dw) = self.window.envelope(t);
        if w == 0.0 && dw == 0.0 {
            return (0.0, 0.0);
        }
        let omega = 2.0 * PI * self.frequency;
        let (sn, cs) = (omega * (t - self.window.t_on)).sin_cos();
        (w * sn, dw * sn + w * omega * cs)
    }

    /// Errors when the period `1/f` is shorter than the time step `dt` (which could not resolve it).
    pub fn validate_time_step(&self, dt: f64) -> Result<()> {
        positive("dt", dt)?;
        let period = 1.0 / self.frequency;
        if period < dt {
            return Err(SceneError::PeriodShorterThanStep {
                frequency: self.frequency,
                period,
                dt,
            });
        }
        Ok(())
    }
}

/// Which quantity oscillates sinusoidally in a [`PrescribedDrive`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DriveForm {
    /// `V(t) = V0 (1 + eps s(t))`.
    Volume,
    /// `R(t) = R0 (1 + eps s(t))`.
    Radius,
}

/// A prescribed sinusoidal bubble volume in a pulse window (module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PrescribedDrive {
    /// Rest volume `V0 > 0` (length^3).
    pub rest_volume: f64,
    /// Relative amplitude `eps`, `|eps| < 1`.
    pub amplitude: f64,
    /// Frequency and window.
    pub phase: SinusoidalPhase,
    /// Volume or radius form.
    pub form: DriveForm,
}

impl PrescribedDrive {
    /// A drive, validated: `V0 > 0`, `|eps| < 1`.
    pub fn new(
        rest_volume: f64,
        amplitude: f64,
        phase: SinusoidalPhase,
        form: DriveForm,
    ) -> Result<Self> {
        positive("rest_volume", rest_volume)?;
        if !(amplitude.is_finite() && amplitude.abs() < 1.0) {
            return Err(SceneError::InvalidParameter {
                name: "amplitude",
                value: amplitude,
                allowed: "the relative amplitude must satisfy |amplitude| < 1".into(),
            });
        }
        Ok(Self {
            rest_volume,
            amplitude,
            phase,
            form,
        })
    }

    /// The rest radius `R0 = (3 V0/(4 pi))^(1/3)`.
    pub fn rest_radius(&self) -> f64 {
        (3.0 * self.rest_volume / (4.0 * PI)).cbrt()
    }

    /// The volume `V(t)` (length^3).
    pub fn volume(&self, t: f64) -> f64 {
        let (s, _) = self.phase.value_and_rate(t);
        match self.form {
            DriveForm::Volume => self.rest_volume * (1.0 + self.amplitude * s),
            DriveForm::Radius => {
                let r = self.rest_radius() * (1.0 + self.amplitude * s);
                4.0 / 3.0 * PI * r.powi(3)
            }
        }
    }

    /// The exact volume flux `Q(t) = dV/dt` (length^3/time) out of the bubble into the liquid.
    pub fn flux(&self, t: f64) -> f64 {
        let (s, ds) = self.phase.value_and_rate(t);
        match self.form {
            DriveForm::Volume => self.rest_volume * self.amplitude * ds,
            DriveForm::Radius => {
                let r0 = self.rest_radius();
                let r = r0 * (1.0 + self.amplitude * s);
                4.0 * PI * r * r * r0 * self.amplitude * ds
            }
        }
    }

    /// Errors when the drive's period is shorter than the time step `dt`.
    pub fn validate_time_step(&self, dt: f64) -> Result<()> {
        self.phase.validate_time_step(dt)
    }
}

/// A surface-tension law `sigma(R)` of a spherical bubble (tension, `mu0 L0/T0`), for the gas-pressure law.
/// Closures `Fn(f64) -> f64`, the mechanics module's [`MarmottantShell`] and its bubble
/// [`TensionLaw`] (constant or Marmottant) are radius-tension laws.
pub trait RadiusTension {
    /// The tension at radius `r`.
    fn tension(&self, r: f64) -> f64;
}

impl<F: Fn(f64) -> f64> RadiusTension for F {
    fn tension(&self, r: f64) -> f64 {
        self(r)
    }
}

impl RadiusTension for MarmottantShell {
    fn tension(&self, r: f64) -> f64 {
        MarmottantShell::tension(self, r)
    }
}

impl RadiusTension for TensionLaw {
    fn tension(&self, r: f64) -> f64 {
        match self {
            TensionLaw::Constant(sigma) => *sigma,
            TensionLaw::Marmottant(shell) => shell.tension(r),
        }
    }
}

/// The inertialess gas-pressure law of a spherical bubble (module docs).
#[derive(Clone)]
pub struct GasPressureBubble<T> {
    rest_radius: f64,
    ambient_pressure: f64,
    polytropic_exponent: f64,
    viscosity: f64,
    shell_viscosity: f64,
    tension: T,
    acoustic_amplitude: f64,
    acoustic: Option<SinusoidalPhase>,
    gas_pressure_at_rest: f64,
}

impl<T> std::fmt::Debug for GasPressureBubble<T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("GasPressureBubble")
            .field("rest_radius", &self.rest_radius)
            .field("ambient_pressure", &self.ambient_pressure)
            .field("polytropic_exponent", &self.polytropic_exponent)
            .field("viscosity", &self.viscosity)
            .field("shell_viscosity", &self.shell_viscosity)
            .field("acoustic_amplitude", &self.acoustic_amplitude)
            .field("acoustic", &self.acoustic)
            .field("gas_pressure_at_rest", &self.gas_pressure_at_rest)
            .finish_non_exhaustive()
    }
}

impl<T: RadiusTension> GasPressureBubble<T> {
    /// A bubble of rest radius `R0 > 0` (length) at ambient pressure `p0 > 0`, polytropic exponent
    /// `kappa > 0`, liquid viscosity `mu > 0`, shell viscosity `kappa_s >= 0` and tension law `sigma(R)`;
    /// optionally driven by an acoustic pressure `p_a s(t)` (amplitude `p_a`, any sign). The rest gas
    /// pressure `p_g0 = p0 + 2 sigma(R0)/R0` must be `> 0`.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        rest_radius: f64,
        ambient_pressure: f64,
        polytropic_exponent: f64,
        viscosity: f64,
        shell_viscosity: f64,
        tension: T,
        acoustic_amplitude: f64,
        acoustic: Option<SinusoidalPhase>,
    ) -> Result<Self> {
        positive("rest_radius (R0)", rest_radius)?;
        positive("ambient_pressure (p0)", ambient_pressure)?;
        positive("polytropic_exponent (kappa)", polytropic_exponent)?;
        positive("viscosity (mu)", viscosity)?;
        non_negative("shell_viscosity (kappa_s)", shell_viscosity)?;
        finite("acoustic_amplitude (p_a)", acoustic_amplitude)?;
        let sigma0 = finite("tension sigma(R0)", tension.tension(rest_radius))?;
        let gas_pressure_at_rest = ambient_pressure + 2.0 * sigma0 / rest_radius;
        positive(
            "rest gas pressure p0 + 2 sigma(R0)/R0",
            gas_pressure_at_rest,
        )?;
        Ok(Self {
            rest_radius,
            ambient_pressure,
            polytropic_exponent,
            viscosity,
            shell_viscosity,
            tension,
            acoustic_amplitude,
            acoustic,
            gas_pressure_at_rest,
        })
    }

    /// The rest radius `R0`.
    pub fn rest_radius(&self) -> f64 {
        self.rest_radius
    }

    /// The gas pressure `p_g(R) = p_g0 (R0/R)^(3 kappa)`.
    pub fn gas_pressure(&self, r: f64) -> f64 {
        self.gas_pressure_at_rest * (self.rest_radius / r).powf(3.0 * self.polytropic_exponent)
    }

    /// The far-field pressure `p_inf(t) = p0 + p_a s(t)`.
    pub fn far_field_pressure(&self, t: f64) -> f64 {
        let s = self.acoustic.map_or(0.0, |p| p.value_and_rate(t).0);
        self.ambient_pressure + self.acoustic_amplitude * s
    }

    /// The radius rate `R'(t, R)` (length/time) of the law. Errors when `R` is not finite and positive or the
    /// tension is not finite.
    pub fn radius_rate(&self, t: f64, r: f64) -> Result<f64> {
        positive("bubble radius R", r)?;
        let sigma = finite("tension sigma(R)", self.tension.tension(r))?;
        let drive = self.gas_pressure(r) - self.far_field_pressure(t) - 2.0 * sigma / r;
        let resistance = 4.0 * self.viscosity / r + 4.0 * self.shell_viscosity / (r * r);
        Ok(drive / resistance)
    }

    /// The volume flux `Q = 4 pi R^2 R'` (length^3/time).
    pub fn flux(&self, t: f64, r: f64) -> Result<f64> {
        Ok(4.0 * PI * r * r * self.radius_rate(t, r)?)
    }

    /// Errors when the acoustic period is shorter than the time step `dt`.
    pub fn validate_time_step(&self, dt: f64) -> Result<()> {
        match &self.acoustic {
            Some(p) => p.validate_time_step(dt),
            None => positive("dt", dt).map(|_| ()),
        }
    }
}
