//! Published reference values (`validation/reference/*.toml`) with their citations, and the closed-form
//! results they come from.
//!
//! ```toml
//! [[value]]
//! name = "taylor_drop_ca005"
//! quantity = "steady Taylor deformation D = (L - B)/(L + B)"
//! formula = "taylor_drop"                 # one of the formulas below
//! parameters = { ca = 0.05, lambda = 1.0 }
//! value = 0.0546875                       # must equal the formula to 1e-9 (relative)
//! citation = "G. I. Taylor, Proc. R. Soc. Lond. A 138 (1932) 41-48"
//! ```
//!
//! Formulas (dimensionless):
//! - `taylor_drop`: `D = Ca (19 lambda + 16)/(16 lambda + 16)`, `Ca = mu gamma a/sigma` (Taylor 1932, 1934);
//! - `capsule_small_deformation`: `D = (25/4) Ca`, `Ca = mu gamma a/G_s` with the surface shear modulus
//!   `G_s` (Barthes-Biesel and Rallison 1981, J. Fluid Mech. 113, 251; leading order, for the
//!   neo-Hookean membrane);
//! - `jeffery_period`: `gamma T = 2 pi (r + 1/r)` for a rigid spheroid of aspect ratio `r` (Jeffery 1922).

use std::f64::consts::PI;
use std::path::{Path, PathBuf};

use serde::Deserialize;

use super::error::{Result, ValidateError};

/// One published value.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReferenceValue {
    /// The name cases refer to.
    pub name: String,
    /// What it is.
    pub quantity: String,
    /// The closed form it comes from.
    pub formula: String,
    /// The formula's parameters.
    pub parameters: toml::Table,
    /// The value.
    pub value: f64,
    /// Where it is published.
    pub citation: String,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ReferenceFile {
    value: Vec<ReferenceValue>,
}

/// Taylor's small-deformation drop result `D = Ca (19 lambda + 16)/(16 lambda + 16)` (Taylor 1932).
pub fn taylor_drop(ca: f64, lambda: f64) -> f64 {
    ca * (19.0 * lambda + 16.0) / (16.0 * lambda + 16.0)
}

/// Small-deformation capsule result `D = (25/4) Ca`, `Ca = mu gamma a/G_s` (Barthes-Biesel and Rallison
/// 1981).
pub fn capsule_small_deformation(ca: f64) -> f64 {
    6.25 * ca
}

/// Jeffery's orbit period in shear times, `gamma T = 2 pi (r + 1/r)` (Jeffery 1922).
pub fn jeffery_period(aspect_ratio: f64) -> f64 {
    2.0 * PI * (aspect_ratio + 1.0 / aspect_ratio)
}

impl ReferenceValue {
    fn parameter(&self, key: &str, path: &Path) -> Result<f64> {
        self.parameters
            .get(key)
            .and_then(|v| v.as_float().or_else(|| v.as_integer().map(|i| i as f64)))
            .ok_or_else(|| ValidateError::Parse {
                path: path.to_path_buf(),
                message: format!(
                    "value {:?}: parameters.{key} is missing or not a number",
                    self.name
                ),
            })
    }

    /// The value of the formula at the parameters.
    fn formula_value(&self, path: &Path) -> Result<f64> {
        match self.formula.as_str() {
            "taylor_drop" => Ok(taylor_drop(
                self.parameter("ca", path)?,
                self.parameter("lambda", path)?,
            )),
            "capsule_small_deformation" => {
                Ok(capsule_small_deformation(self.parameter("ca", path)?))
            }
            "jeffery_period" => Ok(jeffery_period(self.parameter("aspect_ratio", path)?)),
            other => Err(ValidateError::BadValue {
                field: format!("{}: value {:?}.formula", path.display(), self.name),
                value: other.into(),
                allowed: "\"taylor_drop\", \"capsule_small_deformation\" or \"jeffery_period\""
                    .into(),
            }),
        }
    }
}

/// All reference values of the `*.toml` files in `root/reference`, each checked against its formula.
pub fn load_references(root: &Path) -> Result<Vec<ReferenceValue>> {
    let dir = root.join("reference");
    let entries = std::fs::read_dir(&dir).map_err(|source| ValidateError::Read {
        path: dir.clone(),
        source,
    })?;
    let mut files: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    let mut out: Vec<ReferenceValue> = Vec::new();
    for path in files {
        let text = std::fs::read_to_string(&path).map_err(|source| ValidateError::Read {
            path: path.clone(),
            source,
        })?;
        let file: ReferenceFile = toml::from_str(&text).map_err(|e| ValidateError::Parse {
            path: path.clone(),
            message: e.to_string(),
        })?;
        for v in file.value {
            let f = v.formula_value(&path)?;
            if (f - v.value).abs() > 1e-9 * f.abs() {
                return Err(ValidateError::BadValue {
                    field: format!("{}: value {:?}.value", path.display(), v.name),
                    value: v.value.to_string(),
                    allowed: format!("the formula {} gives {f}", v.formula),
                });
            }
            if out.iter().any(|o| o.name == v.name) {
                return Err(ValidateError::BadValue {
                    field: format!("{}: value.name", path.display()),
                    value: v.name.clone(),
                    allowed: "unique across the reference files".into(),
                });
            }
            out.push(v);
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::{capsule_small_deformation, jeffery_period, taylor_drop};

    #[test]
    fn closed_forms() {
        // lambda = 1: (19 + 16)/(16 + 16) = 35/32; lambda -> infinity: 19/16 (rigid-like limit).
        assert!((taylor_drop(0.05, 1.0) - 0.05 * 35.0 / 32.0).abs() < 1e-15);
        assert!((taylor_drop(1.0, 1e12) - 19.0 / 16.0).abs() < 1e-9);
        assert!((capsule_small_deformation(0.0125) - 0.078125).abs() < 1e-15);
        // A sphere (r = 1) rotates at gamma/2: period 4 pi.
        assert!((jeffery_period(1.0) - 4.0 * std::f64::consts::PI).abs() < 1e-14);
    }
}
