//! Imposed background flows in free space: Stokes flows defined everywhere, entering eq. (3.5) as `u_inf`.

use super::error::{BimError, Result};
use crate::mesh::vec3::{add, add_scaled, dot, mat_vec, norm, scale, sub};

/// A background Stokes flow `u_inf(x)` (velocity, dimensionless units of the scene).
#[derive(Clone, Debug, PartialEq)]
pub enum BackgroundFlow {
    /// No imposed flow.
    None,
    /// Uniform velocity.
    Uniform([f64; 3]),
    /// Linear flow `u_i = G_ij x_j` with a traceless velocity gradient `G` (shear, extension).
    Linear {
        /// Velocity gradient `G_ij = d u_i/d x_j`, traceless.
        gradient: [[f64; 3]; 3],
    },
    /// Unbounded Poiseuille flow `u = u_max (1 - rho^2/R^2) e` about the axis through `centre` along unit `e`,
    /// driven by the uniform pressure gradient `-4 mu u_max/R^2` along `e`.
    Poiseuille {
        /// A point on the axis.
        centre: [f64; 3],
        /// Direction of the axis (normalised on use).
        axis: [f64; 3],
        /// Velocity on the axis.
        centreline_velocity: f64,
        /// Radius at which the velocity vanishes.
        radius: f64,
    },
}

impl BackgroundFlow {
    /// Simple shear `u = (rate y, 0, 0)`.
    pub fn shear(rate: f64) -> Self {
        Self::Linear {
            gradient: [[0.0, rate, 0.0], [0.0; 3], [0.0; 3]],
        }
    }

    /// Uniaxial extension `u = rate (x, -y/2, -z/2)`.
    pub fn extensional(rate: f64) -> Self {
        Self::Linear {
            gradient: [
                [rate, 0.0, 0.0],
                [0.0, -0.5 * rate, 0.0],
                [0.0, 0.0, -0.5 * rate],
            ],
        }
    }

    /// Check finiteness, tracelessness and positive radius.
    pub fn validate(&self) -> Result<()> {
        match self {
            Self::None => Ok(()),
            Self::Uniform(u) => finite("background.uniform", u),
            Self::Linear { gradient } => {
                for row in gradient {
                    finite("background.gradient", row)?;
                }
                let tr = gradient[0][0] + gradient[1][1] + gradient[2][2];
                let scale = gradient
                    .iter()
                    .flatten()
                    .map(|g| g.abs())
                    .fold(0.0, f64::max);
                if tr.abs() > 1e-12 * scale.max(1e-300) {
                    return Err(BimError::invalid(
                        "background.gradient",
                        format!("trace {tr:e}"),
                        "a traceless velocity gradient (incompressible flow)",
                    ));
                }
                Ok(())
            }
            Self::Poiseuille {
                centre,
                axis,
                centreline_velocity,
                radius,
            } => {
                finite("background.centre", centre)?;
                finite("background.axis", axis)?;
                if norm(*axis).is_nan() || norm(*axis) <= 0.0 {
                    return Err(BimError::invalid(
                        "background.axis",
                        format!("{axis:?}"),
                        "a non-zero vector",
                    ));
                }
                if !centreline_velocity.is_finite() {
                    return Err(BimError::invalid(
                        "background.centreline_velocity",
                        centreline_velocity,
                        "finite",
                    ));
                }
                if !(*radius > 0.0 && radius.is_finite()) {
                    return Err(BimError::invalid(
                        "background.radius",
                        radius,
                        "a positive finite length",
                    ));
                }
                Ok(())
            }
        }
    }

    /// Whether the flow is identically zero.
    pub fn is_none(&self) -> bool {
        matches!(self, Self::None)
    }

    /// The velocity at `x`.
    pub fn velocity(&self, x: [f64; 3]) -> [f64; 3] {
        match self {
            Self::None => [0.0; 3],
            Self::Uniform(u) => *u,
            Self::Linear { gradient } => mat_vec(*gradient, x),
            Self::Poiseuille {
                centre,
                axis,
                centreline_velocity,
                radius,
            } => {
                let e = scale(*axis, 1.0 / norm(*axis));
                let d = sub(x, *centre);
                let along = dot(d, e);
                let perp = add_scaled(d, -along, e);
                let rho2 = dot(perp, perp);
                scale(e, centreline_velocity * (1.0 - rho2 / (radius * radius)))
            }
        }
    }
}

fn finite(name: &'static str, v: &[f64; 3]) -> Result<()> {
    if v.iter().all(|c| c.is_finite()) {
        Ok(())
    } else {
        Err(BimError::invalid(
            name,
            format!("{v:?}"),
            "finite components",
        ))
    }
}

/// Sum of two velocities (kept here so the system code reads as the equation).
#[inline]
pub(crate) fn plus(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    add(a, b)
}
