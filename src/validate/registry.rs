//! The case registry `validation/cases.toml`: which scenes are validation cases, what each is compared
//! with, the convergence studies over mesh levels, the stable-step map, and the cases not yet run.
//!
//! ```toml
//! [[case]]
//! name = "drop_ca005_l3"                 # letters, digits, _; the run folder is runs/<name>
//! title = "Drop in shear, Ca = 0.05, lambda = 1, level 3"
//! scene = "cases/drop_ca005_l3.toml"     # relative to the validation folder
//! group = "drop"                         # cases of a group share a section and a plot
//! enabled = true                         # optional (default true); false: `--all` skips it, say `reason`
//! reason = "..."                         # why it is not run by --all (with enabled = false)
//! quick = { level = 1, t_end_s = 2e-3 }  # the coarse version that --quick runs
//! check = { kind = "steady", column = "drop_taylor_d", reference = "taylor_drop_ca005",
//!           tolerance = 0.05, window = 0.2, steady_tolerance = 0.005 }
//! # or check = { kind = "max_abs", column = "rbc_volume_drift", limit = 1e-3 }
//! # or check = { kind = "bubble_flux", column = "bubble_volume", object = "bubble", tolerance = 5e-3 }
//! # or check = { kind = "jeffery_quarter_turn", column = "capsule_inclination", aspect_ratio = 2.0,
//! #              tolerance = 0.05 }
//!
//! [[convergence]]
//! name = "capsule_ca02"                  # a study of one observable over mesh levels
//! title = "..."
//! cases = ["capsule_ca02_l2", "capsule_ca02_l3"]
//! levels = [2, 3]
//!
//! [stability_map]                        # the stable-step map (module `stability_map`)
//! levels = [1, 2]
//! quick_levels = [1]
//! steps = 30
//! bisections = 5
//!
//! [[pending]]                            # listed in the report as not yet run
//! name = "bubble_periodic_flux"
//! title = "..."
//! reason = "..."
//! ```

use std::path::{Path, PathBuf};

use serde::Deserialize;

use super::error::{Result, ValidateError};

/// The whole registry.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Registry {
    /// The cases.
    #[serde(default, rename = "case")]
    pub cases: Vec<Case>,
    /// The convergence studies.
    #[serde(default, rename = "convergence")]
    pub convergence: Vec<Convergence>,
    /// The stable-step map, if any.
    #[serde(default)]
    pub stability_map: Option<StabilityMapSpec>,
    /// Cases listed as not yet run.
    #[serde(default)]
    pub pending: Vec<Pending>,
}

/// One validation case: a scene and the comparison of one observable.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Case {
    /// The name (run folder `runs/<name>`).
    pub name: String,
    /// A one-line title.
    pub title: String,
    /// The scene file, relative to the validation folder.
    pub scene: PathBuf,
    /// The report section.
    pub group: String,
    /// Whether `--all` runs it.
    #[serde(default = "yes")]
    pub enabled: bool,
    /// Why it is not run by `--all`.
    #[serde(default)]
    pub reason: Option<String>,
    /// The case whose finished run this one starts from, on its own meshes (`hemobim run --start-from
    /// runs/<case>/checkpoint.hcp --start-scene <its scene>`, mesh continuation, [`crate::scene::remesh`]);
    /// `None` to start from rest. `--quick` runs every case from rest.
    #[serde(default)]
    pub start_from: Option<String>,
    /// The coarse version for `--quick`.
    pub quick: Quick,
    /// The comparison.
    pub check: Check,
}

fn yes() -> bool {
    true
}

/// The coarse version of a case: mesh level of every object and end time.
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Quick {
    /// Icosphere level of every object.
    pub level: u32,
    /// End time in s.
    pub t_end_s: f64,
}

/// What a case's observable is compared with.
#[derive(Clone, Debug, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Check {
    /// The steady value of `column` (time-weighted mean over the last `window` fraction of the run),
    /// steady when it differs from the mean over the window before by at most `steady_tolerance`
    /// (relative), compared with the reference value `reference` to the relative `tolerance`.
    Steady {
        /// The observables column (without unit).
        column: String,
        /// The reference value's name in `validation/reference/`, or none (reported only).
        #[serde(default)]
        reference: Option<String>,
        /// Allowed relative deviation from the reference.
        #[serde(default)]
        tolerance: Option<f64>,
        /// Fraction of the run's duration averaged, in (0, 0.5].
        window: f64,
        /// Allowed relative change between the last two windows.
        steady_tolerance: f64,
    },
    /// The largest `|column|` over the run, at most `limit` (or reported only).
    MaxAbs {
        /// The observables column (without unit).
        column: String,
        /// The limit.
        #[serde(default)]
        limit: Option<f64>,
    },
    /// A bubble with a prescribed volume drive in a periodic box: its volume `column` against the exact
    /// solution of `dV/dt = Q (1 - V/V_box)` (module [`super::flux`]); passes when the least-squares ratio
    /// of the volume changes is 1 to the relative `tolerance` (reported only without one: the coarse levels
    /// of a convergence study).
    BubbleFlux {
        /// The bubble's volume column (`<name>_volume`).
        column: String,
        /// The bubble object's name in the scene.
        object: String,
        /// Allowed relative deviation of the ratio from 1, or none (reported only).
        #[serde(default)]
        tolerance: Option<f64>,
    },
    /// A stiff spheroid tumbling in shear: the time its inclination `column` takes to turn by pi/2 from
    /// the flow direction against Jeffery's `T/4` (module [`super::jeffery`]), to the relative `tolerance`.
    JefferyQuarterTurn {
        /// The inclination column (`<name>_inclination`).
        column: String,
        /// The spheroid's aspect ratio `r` (axis over diameter).
        aspect_ratio: f64,
        /// Allowed relative deviation from `T/4`.
        tolerance: f64,
    },
}

impl Check {
    /// The observables column the check reads.
    pub fn column(&self) -> &str {
        match self {
            Check::Steady { column, .. }
            | Check::MaxAbs { column, .. }
            | Check::BubbleFlux { column, .. }
            | Check::JefferyQuarterTurn { column, .. } => column,
        }
    }
}

/// A study of one case's value (steady value, or bubble volume change over the exact one) over mesh levels.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Convergence {
    /// The name.
    pub name: String,
    /// A one-line title.
    pub title: String,
    /// The cases, coarse to fine (each with a `steady` or a `bubble_flux` check).
    pub cases: Vec<String>,
    /// Their mesh levels.
    pub levels: Vec<u32>,
}

/// Parameters of the stable-step map.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StabilityMapSpec {
    /// Mesh levels of the full map.
    pub levels: Vec<u32>,
    /// Mesh levels of `--quick`.
    pub quick_levels: Vec<u32>,
    /// Steps per trial.
    pub steps: usize,
    /// Geometric bisections after bracketing.
    pub bisections: usize,
}

/// A case not yet run, with the reason.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Pending {
    /// The name.
    pub name: String,
    /// A one-line title.
    pub title: String,
    /// Why it has not been run.
    pub reason: String,
}

impl Registry {
    /// Reads and checks `cases.toml` in the validation folder `root`.
    pub fn load(root: &Path) -> Result<Self> {
        let path = root.join("cases.toml");
        let text = std::fs::read_to_string(&path).map_err(|source| ValidateError::Read {
            path: path.clone(),
            source,
        })?;
        let registry: Registry = toml::from_str(&text).map_err(|e| ValidateError::Parse {
            path: path.clone(),
            message: e.to_string(),
        })?;
        registry.check()?;
        Ok(registry)
    }

    fn check(&self) -> Result<()> {
        let bad = |field: String, value: String, allowed: &str| ValidateError::BadValue {
            field,
            value,
            allowed: allowed.into(),
        };
        for (i, c) in self.cases.iter().enumerate() {
            if c.name.is_empty()
                || !c
                    .name
                    .chars()
                    .all(|ch| ch.is_ascii_alphanumeric() || ch == '_')
            {
                return Err(bad(
                    format!("case[{i}].name"),
                    format!("{:?}", c.name),
                    "letters, digits and _ only",
                ));
            }
            if self.cases[..i].iter().any(|d| d.name == c.name) {
                return Err(bad(
                    format!("case[{i}].name"),
                    format!("{:?}", c.name),
                    "must be unique",
                ));
            }
            if let Some(from) = &c.start_from
                && !self.cases[..i].iter().any(|d| &d.name == from)
            {
                return Err(bad(
                    format!("case[{i}].start_from"),
                    format!("{from:?}"),
                    "the name of a case listed before this one",
                ));
            }
            if !(c.quick.t_end_s.is_finite() && c.quick.t_end_s > 0.0) {
                return Err(bad(
                    format!("case[{i}].quick.t_end_s"),
                    c.quick.t_end_s.to_string(),
                    "a time > 0 in s",
                ));
            }
            if let Check::Steady {
                window,
                steady_tolerance,
                tolerance,
                reference,
                ..
            } = &c.check
            {
                if !(*window > 0.0 && *window <= 0.5) {
                    return Err(bad(
                        format!("case[{i}].check.window"),
                        window.to_string(),
                        "a fraction of the run in (0, 0.5]",
                    ));
                }
                if steady_tolerance.is_nan() || *steady_tolerance <= 0.0 {
                    return Err(bad(
                        format!("case[{i}].check.steady_tolerance"),
                        steady_tolerance.to_string(),
                        "a relative tolerance > 0",
                    ));
                }
                if reference.is_some() != tolerance.is_some() {
                    return Err(bad(
                        format!("case[{i}].check"),
                        "reference/tolerance".into(),
                        "give both `reference` and `tolerance`, or neither",
                    ));
                }
                if let Some(t) = tolerance
                    && (t.is_nan() || *t <= 0.0)
                {
                    return Err(bad(
                        format!("case[{i}].check.tolerance"),
                        t.to_string(),
                        "a relative tolerance > 0",
                    ));
                }
            }
            let fixed_tolerance = match &c.check {
                Check::BubbleFlux {
                    tolerance: Some(t), ..
                }
                | Check::JefferyQuarterTurn { tolerance: t, .. } => Some(*t),
                _ => None,
            };
            if let Some(tolerance) = fixed_tolerance
                && (tolerance.is_nan() || tolerance <= 0.0)
            {
                return Err(bad(
                    format!("case[{i}].check.tolerance"),
                    tolerance.to_string(),
                    "a relative tolerance > 0",
                ));
            }
            if let Check::JefferyQuarterTurn { aspect_ratio, .. } = &c.check
                && !(aspect_ratio.is_finite() && *aspect_ratio > 0.0)
            {
                return Err(bad(
                    format!("case[{i}].check.aspect_ratio"),
                    aspect_ratio.to_string(),
                    "the spheroid's axis over its diameter, > 0",
                ));
            }
            if !c.enabled && c.reason.is_none() {
                return Err(bad(
                    format!("case[{i}].reason"),
                    "(missing)".into(),
                    "a disabled case says why (reason = \"...\")",
                ));
            }
        }
        for (i, s) in self.convergence.iter().enumerate() {
            if s.cases.len() != s.levels.len() || s.cases.len() < 2 {
                return Err(bad(
                    format!("convergence[{i}].levels"),
                    format!("{:?}", s.levels),
                    "one level per case, at least two cases",
                ));
            }
            for c in &s.cases {
                match self.case(c) {
                    Some(Case {
                        check: Check::Steady { .. } | Check::BubbleFlux { .. },
                        ..
                    }) => {}
                    _ => {
                        return Err(bad(
                            format!("convergence[{i}].cases"),
                            c.clone(),
                            "names of cases with a `steady` or a `bubble_flux` check",
                        ));
                    }
                }
            }
        }
        if let Some(m) = &self.stability_map
            && (m.levels.is_empty() || m.quick_levels.is_empty() || m.steps < 2)
        {
            return Err(bad(
                "stability_map".into(),
                format!("levels {:?}, steps {}", m.levels, m.steps),
                "non-empty levels and quick_levels, steps >= 2",
            ));
        }
        Ok(())
    }

    /// The case named `name`.
    pub fn case(&self, name: &str) -> Option<&Case> {
        self.cases.iter().find(|c| c.name == name)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn registry(start_from: &str) -> String {
        format!(
            r#"
[[case]]
name = "coarse"
title = "t"
scene = "cases/a.toml"
group = "g"
quick = {{ level = 1, t_end_s = 1e-3 }}
check = {{ kind = "steady", column = "d", window = 0.2, steady_tolerance = 0.01 }}

[[case]]
name = "fine"
title = "t"
scene = "cases/b.toml"
group = "g"
start_from = "{start_from}"
quick = {{ level = 1, t_end_s = 1e-3 }}
check = {{ kind = "steady", column = "d", window = 0.2, steady_tolerance = 0.01 }}
"#
        )
    }

    #[test]
    fn start_from_must_name_an_earlier_case() {
        let ok: Registry = toml::from_str(&registry("coarse")).unwrap();
        ok.check().unwrap();
        assert_eq!(ok.cases[1].start_from.as_deref(), Some("coarse"));
        for wrong in ["fine", "missing"] {
            let r: Registry = toml::from_str(&registry(wrong)).unwrap();
            let e = r.check().unwrap_err().to_string();
            assert!(e.contains("case[1].start_from") && e.contains(wrong), "{e}");
        }
    }
}
