//! Physical units and the one nondimensionalisation of hemobim.
//!
//! A scene file is written in physical units, stated field by field:
//!
//! | quantity                          | unit in the scene file | internal scale                 |
//! |-----------------------------------|------------------------|--------------------------------|
//! | length (positions, radii, box)    | micrometre (um)        | `L0`                           |
//! | dynamic viscosity                 | mPa s                  | `mu0`                          |
//! | time                              | s                      | `T0`                           |
//! | velocity                          | m/s                    | `L0/T0`                        |
//! | stress, pressure, traction jump   | Pa                     | `mu0/T0`                       |
//! | surface tension, elastic modulus  | N/m                    | `mu0 L0/T0`                    |
//! | bending modulus, energy           | J                      | `mu0 L0^3/T0`                  |
//! | force                             | N                      | `mu0 L0^2/T0`                  |
//!
//! Inside hemobim every quantity is divided by its scale: `x_hat = x/L0`, `mu_hat = mu/mu0`, `t_hat = t/T0`,
//! and so on. The three reference scales `L0`, `mu0` and `T0` come from the optional `[units]` table of the
//! scene file, with defaults `L0 = 1 um`, `mu0 = 1 mPa s` (water at 20 C) and `T0 = 1 ms`. With these
//! defaults a red blood cell (radius 3.91 um, shear modulus about 5e-6 N/m, bending modulus about 2e-19 J)
//! has dimensionless radius 3.91, shear modulus 5 and bending modulus 0.2: numbers of order one. The Stokes
//! equations carry no dimensionless group of their own, so the choice of scales changes only the numbers,
//! never the physics.

use super::error::{ConfigError, Result, num};

/// Micrometres per metre.
const UM_PER_M: f64 = 1e6;
/// mPa s per Pa s.
const MPA_S_PER_PA_S: f64 = 1e3;

/// The reference scales of the nondimensionalisation (see the module documentation), in SI units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Units {
    /// Reference length `L0` in metres.
    pub length_m: f64,
    /// Reference dynamic viscosity `mu0` in Pa s.
    pub viscosity_pa_s: f64,
    /// Reference time `T0` in seconds.
    pub time_s: f64,
}

impl Default for Units {
    /// `L0 = 1 um`, `mu0 = 1 mPa s`, `T0 = 1 ms`.
    fn default() -> Self {
        Units {
            length_m: 1e-6,
            viscosity_pa_s: 1e-3,
            time_s: 1e-3,
        }
    }
}

impl Units {
    /// Reference scales from the scene-file values: `L0` in micrometres, `mu0` in mPa s and `T0` in seconds.
    /// Each must be finite and positive; an error names the field under `[units]`.
    pub fn from_scene(length_um: f64, viscosity_mpa_s: f64, time_s: f64) -> Result<Units> {
        for (field, value, unit) in [
            ("units.length_um", length_um, "micrometres"),
            ("units.viscosity_mpa_s", viscosity_mpa_s, "mPa s"),
            ("units.time_s", time_s, "seconds"),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(ConfigError::invalid(
                    field,
                    num(value),
                    format!("a reference scale must be a finite number > 0 ({unit})"),
                ));
            }
        }
        if !(1e-6..=1e6).contains(&length_um) {
            return Err(ConfigError::invalid(
                "units.length_um",
                num(length_um),
                "the reference length must lie in [1e-6, 1e6] micrometres",
            ));
        }
        Ok(Units {
            length_m: length_um / UM_PER_M,
            viscosity_pa_s: viscosity_mpa_s / MPA_S_PER_PA_S,
            time_s,
        })
    }

    /// Reference length `L0` in micrometres.
    pub fn length_um(&self) -> f64 {
        self.length_m * UM_PER_M
    }

    /// Dimensionless length `x/L0` of a length `x` given in micrometres.
    pub fn length_from_um(&self, x_um: f64) -> f64 {
        x_um / self.length_um()
    }

    /// Length in micrometres of a dimensionless length `x_hat`: `x_hat L0`.
    pub fn length_to_um(&self, x_hat: f64) -> f64 {
        x_hat * self.length_um()
    }

    /// Dimensionless viscosity `mu/mu0` of a viscosity given in mPa s.
    pub fn viscosity_from_mpa_s(&self, mu_mpa_s: f64) -> f64 {
        mu_mpa_s / MPA_S_PER_PA_S / self.viscosity_pa_s
    }

    /// Dimensionless time `t/T0` of a time given in seconds.
    pub fn time_from_s(&self, t_s: f64) -> f64 {
        t_s / self.time_s
    }

    /// Velocity scale `L0/T0` in m/s.
    pub fn velocity_scale_m_per_s(&self) -> f64 {
        self.length_m / self.time_s
    }

    /// Stress scale `mu0/T0` in Pa (stresses, pressures, traction jumps).
    pub fn stress_scale_pa(&self) -> f64 {
        self.viscosity_pa_s / self.time_s
    }

    /// Surface-tension and elastic-modulus scale `mu0 L0/T0` in N/m.
    pub fn modulus_scale_n_per_m(&self) -> f64 {
        self.viscosity_pa_s * self.length_m / self.time_s
    }

    /// Dimensionless surface modulus (tension, shear or area modulus) of a value given in N/m.
    pub fn modulus_from_n_per_m(&self, g_n_per_m: f64) -> f64 {
        g_n_per_m / self.modulus_scale_n_per_m()
    }

    /// Bending-modulus and energy scale `mu0 L0^3/T0` in J.
    pub fn energy_scale_j(&self) -> f64 {
        self.viscosity_pa_s * self.length_m.powi(3) / self.time_s
    }

    /// Dimensionless bending modulus (or energy) of a value given in J.
    pub fn bending_from_j(&self, kappa_j: f64) -> f64 {
        kappa_j / self.energy_scale_j()
    }

    /// Force scale `mu0 L0^2/T0` in N.
    pub fn force_scale_n(&self) -> f64 {
        self.viscosity_pa_s * self.length_m.powi(2) / self.time_s
    }
}

#[cfg(test)]
mod tests {
    use super::Units;

    #[test]
    fn defaults_give_order_one_rbc_parameters() {
        // Values quoted in the module docs: R = 3.91 um, G_s = 5e-6 N/m, kappa_B = 2e-19 J.
        // Each conversion is one or two floating-point divisions, so a relative 1e-14 covers round-off.
        let u = Units::default();
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-14 * b.abs();
        assert!(close(u.length_from_um(3.91), 3.91));
        assert!(close(u.modulus_from_n_per_m(5e-6), 5.0));
        assert!(close(u.bending_from_j(2e-19), 0.2));
        assert!(close(u.viscosity_from_mpa_s(1.2), 1.2));
        assert!(close(u.time_from_s(0.5), 500.0));
    }

    #[test]
    fn scales_are_consistent_with_dimensional_analysis() {
        // A modulus is a stress times a length, an energy a modulus times a length squared, a force a
        // stress times a length squared: each identity holds to round-off.
        let u = Units::from_scene(2.5, 1.2, 3e-4).unwrap();
        let rel = |a: f64, b: f64| ((a - b) / b).abs();
        assert!(rel(u.modulus_scale_n_per_m(), u.stress_scale_pa() * u.length_m) < 1e-14);
        assert!(
            rel(
                u.energy_scale_j(),
                u.modulus_scale_n_per_m() * u.length_m.powi(2)
            ) < 1e-14
        );
        assert!(rel(u.force_scale_n(), u.stress_scale_pa() * u.length_m.powi(2)) < 1e-14);
        assert!(rel(u.velocity_scale_m_per_s(), 2.5e-6 / 3e-4) < 1e-14);
        assert!(rel(u.length_to_um(u.length_from_um(7.3)), 7.3) < 1e-15);
    }

    #[test]
    fn bad_scales_name_their_field() {
        let e = Units::from_scene(1.0, -1.0, 1.0).unwrap_err().to_string();
        assert!(e.contains("units.viscosity_mpa_s"), "{e}");
        let e = Units::from_scene(f64::NAN, 1.0, 1.0)
            .unwrap_err()
            .to_string();
        assert!(e.contains("units.length_um") && e.contains("NaN"), "{e}");
    }
}
