//! The neo-Hookean membrane law for a thin incompressible sheet (Barthes-Biesel and Rallison 1981,
//! J. Fluid Mech. 113, 251; Barthes-Biesel, Diaz and Dhenin 2002, J. Fluid Mech. 460, 211).

use super::StrainEnergy;
use crate::mechanics::{MechanicsError, Result};

/// Neo-Hookean strain-energy density per reference area of a thin sheet of incompressible material,
/// `w = (G_s/2) (lambda_1^2 + lambda_2^2 + 1/(lambda_1^2 lambda_2^2) - 3) = (G_s/2) (I_1 - 1 + 1/(1 + I_2))`,
/// with surface shear modulus `G_s` (force per length).
///
/// Principal tensions (force per deformed length):
/// `T_1 = (G_s/(lambda_1 lambda_2)) (lambda_1^2 - 1/(lambda_1 lambda_2)^2)`. Small deformations: shear modulus
/// `G_s`, area-dilatation modulus `3 G_s`, and Young's modulus `E_s = 3 G_s` (DESIGN.md section 8).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NeoHookean {
    shear_modulus: f64,
}

impl NeoHookean {
    /// A neo-Hookean law with surface shear modulus `G_s > 0` (force per length).
    pub fn new(shear_modulus: f64) -> Result<Self> {
        if !(shear_modulus.is_finite() && shear_modulus > 0.0) {
            return Err(MechanicsError::InvalidParameter {
                name: "shear_modulus (G_s)",
                value: shear_modulus,
                allowed: "must be finite and > 0",
            });
        }
        Ok(Self { shear_modulus })
    }

    /// The surface shear modulus `G_s` (force per length).
    pub fn shear_modulus(&self) -> f64 {
        self.shear_modulus
    }
}

impl StrainEnergy for NeoHookean {
    fn density(&self, i1: f64, i2: f64) -> f64 {
        0.5 * self.shear_modulus * (i1 - 1.0 + 1.0 / (1.0 + i2))
    }

    fn density_gradient(&self, _i1: f64, i2: f64) -> [f64; 2] {
        let j2 = 1.0 + i2;
        [
            0.5 * self.shear_modulus,
            -0.5 * self.shear_modulus / (j2 * j2),
        ]
    }
}
