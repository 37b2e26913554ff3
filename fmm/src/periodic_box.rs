//! The rectangular, triply periodic unit cell.

use crate::error::{FmmError, Result};

/// A rectangular periodic box `[0, L1) x [0, L2) x [0, L3)` (units of length). Positions outside are
/// identified with their periodic images.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PeriodicBox {
    /// The side lengths `[L1, L2, L3]`, each finite and positive.
    pub lengths: [f64; 3],
}

impl PeriodicBox {
    /// A box with the given side lengths; refuses non-finite or non-positive lengths.
    pub fn new(lengths: [f64; 3]) -> Result<Self> {
        let b = PeriodicBox { lengths };
        b.validate()?;
        Ok(b)
    }

    /// A cube of side `l`.
    pub fn cube(l: f64) -> Result<Self> {
        Self::new([l; 3])
    }

    /// Checks the side lengths (finite and positive).
    pub fn validate(&self) -> Result<()> {
        for (d, &l) in self.lengths.iter().enumerate() {
            if !(l.is_finite() && l > 0.0) {
                return Err(FmmError::InvalidParameter {
                    name: ["box.L1", "box.L2", "box.L3"][d],
                    value: format!("{l}"),
                    allowed: "a finite length > 0".into(),
                });
            }
        }
        Ok(())
    }

    /// The volume `V = L1 L2 L3`.
    pub fn volume(&self) -> f64 {
        self.lengths[0] * self.lengths[1] * self.lengths[2]
    }

    /// The shortest side.
    pub fn min_length(&self) -> f64 {
        self.lengths[0].min(self.lengths[1]).min(self.lengths[2])
    }

    /// `x` mapped into `[0, L)` per component.
    #[inline]
    pub fn wrap(&self, x: [f64; 3]) -> [f64; 3] {
        let mut y = [0.0; 3];
        for d in 0..3 {
            let l = self.lengths[d];
            let mut v = x[d].rem_euclid(l);
            if v >= l {
                v -= l;
            }
            y[d] = v;
        }
        y
    }

    /// The minimum-image representative of a separation `r`, each component in `[-L/2, L/2]`.
    #[inline]
    pub fn min_image(&self, r: [f64; 3]) -> [f64; 3] {
        let mut y = [0.0; 3];
        for d in 0..3 {
            let l = self.lengths[d];
            y[d] = r[d] - l * (r[d] / l).round();
        }
        y
    }

    /// The wave vector `k = 2 pi (n1/L1, n2/L2, n3/L3)` of the integer mode `n`.
    #[inline]
    pub fn wave_vector(&self, n: [i64; 3]) -> [f64; 3] {
        let tp = 2.0 * std::f64::consts::PI;
        [
            tp * n[0] as f64 / self.lengths[0],
            tp * n[1] as f64 / self.lengths[1],
            tp * n[2] as f64 / self.lengths[2],
        ]
    }
}
