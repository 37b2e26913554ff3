//! The Skalak membrane law (Skalak, Tozeren, Zarda and Chien 1973, Biophys. J. 13, 245).

use super::StrainEnergy;
use crate::mechanics::{MechanicsError, Result};

/// Skalak strain-energy density per reference area,
/// `w = (kappa_S/4) (I_1^2 + 2 I_1 - 2 I_2 + C I_2^2)`,
/// with shear modulus `kappa_S` (force per length) and dimensionless area-dilatation ratio `C`.
///
/// Small deformations: surface shear modulus `kappa_S`, area-dilatation modulus `kappa_S (1 + 2 C)`.
/// Krüger's convention `w = (k_S/12)(I_1^2 + 2 I_1 - 2 I_2) + (k_A/12) I_2^2` (used in the seed, footnote 2 of
/// chapter 2) maps to this one by `k_S = 3 kappa_S` and `k_A = 3 C kappa_S`.
/// Principal tensions (force per deformed length, Barthes-Biesel 2016):
/// `T_1 = kappa_S (lambda_1/lambda_2) [lambda_1^2 - 1 + C lambda_2^2 (lambda_1^2 lambda_2^2 - 1)]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Skalak {
    shear_modulus: f64,
    area_ratio: f64,
}

impl Skalak {
    /// A Skalak law with shear modulus `kappa_S > 0` (force per length) and area ratio `C >= 0`.
    pub fn new(shear_modulus: f64, area_ratio: f64) -> Result<Self> {
        if !(shear_modulus.is_finite() && shear_modulus > 0.0) {
            return Err(MechanicsError::InvalidParameter {
                name: "shear_modulus (kappa_S)",
                value: shear_modulus,
                allowed: "must be finite and > 0",
            });
        }
        if !(area_ratio.is_finite() && area_ratio >= 0.0) {
            return Err(MechanicsError::InvalidParameter {
                name: "area_ratio (C)",
                value: area_ratio,
                allowed: "must be finite and >= 0",
            });
        }
        Ok(Self {
            shear_modulus,
            area_ratio,
        })
    }

    /// A Skalak law in Krüger's convention (the seed's, chapter 2 footnote 2),
    /// `w = (k_S/12)(I_1^2 + 2 I_1 - 2 I_2) + (k_A/12) I_2^2`: the same law as
    /// `Skalak::new(k_S/3, k_A/k_S)` (both moduli force per length, `k_S > 0`, `k_A >= 0`).
    pub fn from_kruger(k_s: f64, k_a: f64) -> Result<Self> {
        if !(k_s.is_finite() && k_s > 0.0) {
            return Err(MechanicsError::InvalidParameter {
                name: "shear_modulus (k_S, Krüger convention)",
                value: k_s,
                allowed: "must be finite and > 0",
            });
        }
        if !(k_a.is_finite() && k_a >= 0.0) {
            return Err(MechanicsError::InvalidParameter {
                name: "area_dilatation_modulus (k_A, Krüger convention)",
                value: k_a,
                allowed: "must be finite and >= 0",
            });
        }
        Self::new(k_s / 3.0, k_a / k_s)
    }

    /// The shear modulus `kappa_S` (force per length).
    pub fn shear_modulus(&self) -> f64 {
        self.shear_modulus
    }

    /// The area ratio `C` (the area-dilatation modulus is `C kappa_S` in the energy).
    pub fn area_ratio(&self) -> f64 {
        self.area_ratio
    }
}

impl StrainEnergy for Skalak {
    fn density(&self, i1: f64, i2: f64) -> f64 {
        0.25 * self.shear_modulus * (i1 * i1 + 2.0 * i1 - 2.0 * i2 + self.area_ratio * i2 * i2)
    }

    fn density_gradient(&self, i1: f64, i2: f64) -> [f64; 2] {
        [
            0.5 * self.shear_modulus * (i1 + 1.0),
            0.5 * self.shear_modulus * (self.area_ratio * i2 - 1.0),
        ]
    }
}
