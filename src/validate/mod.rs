//! `hemobim validate`: the validation cases of `validation/` run through the library, their observables
//! compared with published values, and `validation/REPORT.md` written with SVG plots.
//!
//! The validation folder holds
//! - `cases.toml`, the registry ([`registry`]): each case's scene, the observable it checks, the reference
//!   value and the tolerance, the convergence studies over mesh levels, the stable-step map and the cases
//!   not yet run;
//! - `cases/*.toml`, plain scene files (`hemobim run` runs each as it is);
//! - `reference/*.toml`, the published values with their citations ([`reference`]);
//! - `runs/<case>/`, each case's outputs (`observables.csv`, `wall_time_s`), and `REPORT.md` with `plots/`.
//!
//! A case runs its scene with [`crate::scene::run::run_scene`] into `runs/<case>` and evaluates its check
//! on `observables.csv` ([`series`]): the steady value of a relaxing observable (the time-weighted mean
//! over the last window, steady when it differs from the window before by at most the case's
//! `steady_tolerance`) against a reference to a relative tolerance, or the largest magnitude against a
//! limit. The report covers every case of the registry: those run by this invocation, and the others from
//! their existing outputs if a finished run is there (the report says which). `--reuse` skips running a
//! case whose finished outputs exist. `--quick` runs the coarse version of each case (mesh level and end
//! time from the registry) into `runs-quick/`, in seconds, with its report there.

pub mod error;
pub mod flux;
pub mod jeffery;
pub mod reference;
pub mod registry;
pub mod report;
pub mod series;
pub mod stability_map;
pub mod svg;

use std::path::{Path, PathBuf};
use std::time::Instant;

pub use error::{Result, ValidateError};
pub use registry::{Case, Check, Registry};
pub use stability_map::{MapEntry, MapLaw, stable_step, stable_step_map};

use crate::config::physics::{BubbleDriveConfig, ObjectPhysics};
use crate::config::run::FlowConfig;
use crate::config::run::Stop;
use crate::config::{SceneConfig, parse_scene};
use crate::scene::drive::{DriveForm, PrescribedDrive};
use crate::scene::run::{RunOptions, run_scene};
use reference::{ReferenceValue, load_references};
use series::{Series, max_abs, read_column, steady_value};

/// The name that selects the stable-step map.
pub const STABILITY_MAP: &str = "stable_step_map";

/// What to validate.
#[derive(Clone, Debug, PartialEq)]
pub enum Selection {
    /// Every enabled case and the stable-step map.
    All,
    /// These cases, groups, convergence studies or [`STABILITY_MAP`] (disabled cases too).
    Names(Vec<String>),
}

/// Options of [`validate`].
#[derive(Clone, Debug)]
pub struct ValidateOptions {
    /// The validation folder (with `cases.toml`).
    pub root: PathBuf,
    /// What to run.
    pub selection: Selection,
    /// Run the coarse versions.
    pub quick: bool,
    /// Skip running cases whose finished outputs exist.
    pub reuse: bool,
    /// Folder of the run outputs; default `root/runs` (`root/runs-quick` with `quick`).
    pub runs: Option<PathBuf>,
    /// The report; default `root/REPORT.md` (`<runs>/REPORT.md` with `quick`).
    pub report: Option<PathBuf>,
    /// The command line, quoted in the report.
    pub command: String,
}

/// The verdict of a check.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Verdict {
    /// Within the tolerance (and steady).
    Pass,
    /// Outside the tolerance, or not steady.
    Fail,
    /// Reported without a reference.
    Reported,
    /// No finished run to evaluate.
    NoResult,
}

impl Verdict {
    /// The word in the report.
    pub fn word(self) -> &'static str {
        match self {
            Verdict::Pass => "pass",
            Verdict::Fail => "FAIL",
            Verdict::Reported => "reported",
            Verdict::NoResult => "not run",
        }
    }
}

/// How a case's result was obtained.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Provenance {
    /// Run by this invocation.
    RunNow,
    /// Read from the outputs of an earlier run of the same scene.
    Earlier,
    /// No finished outputs.
    Missing,
}

/// The evaluation of one case.
#[derive(Clone, Debug)]
pub struct CaseOutcome {
    /// The case name.
    pub name: String,
    /// Its title.
    pub title: String,
    /// Its group.
    pub group: String,
    /// The command that runs it alone.
    pub command: String,
    /// Wall time of its run in s (when known).
    pub wall_time_s: Option<f64>,
    /// How the result was obtained.
    pub provenance: Provenance,
    /// The verdict.
    pub verdict: Verdict,
    /// The measured value (steady value or largest magnitude).
    pub value: Option<f64>,
    /// The steady-state drift between the last two windows (steady checks).
    pub drift: Option<f64>,
    /// The reference value, if any.
    pub reference: Option<ReferenceValue>,
    /// The limit or relative tolerance.
    pub tolerance: Option<f64>,
    /// The checked column over time.
    pub series: Option<Series>,
    /// A sentence on the outcome.
    pub note: String,
}

impl CaseOutcome {
    /// The relative deviation from the reference.
    pub fn relative_error(&self) -> Option<f64> {
        match (&self.value, &self.reference) {
            (Some(v), Some(r)) => Some((v - r.value) / r.value),
            _ => None,
        }
    }
}

/// The stable-step map's result.
#[derive(Clone, Debug)]
pub struct MapOutcome {
    /// The entries.
    pub entries: Vec<MapEntry>,
    /// Wall time in s (when known).
    pub wall_time_s: Option<f64>,
    /// How it was obtained.
    pub provenance: Provenance,
    /// The command that computes it.
    pub command: String,
}

/// What [`validate`] found.
#[derive(Clone, Debug)]
pub struct Validation {
    /// The registry.
    pub registry: Registry,
    /// Every case of the registry.
    pub cases: Vec<CaseOutcome>,
    /// The stable-step map, if computed now or earlier.
    pub map: Option<MapOutcome>,
    /// Where the report went.
    pub report: PathBuf,
}

impl Validation {
    /// Cases (and map entries) that failed among those selected or evaluated.
    pub fn failures(&self) -> Vec<String> {
        let mut out: Vec<String> = self
            .cases
            .iter()
            .filter(|c| c.verdict == Verdict::Fail)
            .map(|c| c.name.clone())
            .collect();
        if let Some(m) = &self.map {
            for e in &m.entries {
                if e.dt_adaptive > e.dt_stable {
                    out.push(format!(
                        "{STABILITY_MAP}: {} {} level {}",
                        e.law.name(),
                        e.method.name(),
                        e.level
                    ));
                }
            }
        }
        out
    }
}

/// The names of the cases selected by `selection` and whether the map is.
fn select(registry: &Registry, selection: &Selection) -> Result<(Vec<String>, bool)> {
    match selection {
        Selection::All => Ok((
            registry
                .cases
                .iter()
                .filter(|c| c.enabled)
                .map(|c| c.name.clone())
                .collect(),
            registry.stability_map.is_some(),
        )),
        Selection::Names(names) => {
            let mut cases = Vec::new();
            let mut map = false;
            for n in names {
                if n == STABILITY_MAP && registry.stability_map.is_some() {
                    map = true;
                } else if registry.case(n).is_some() {
                    cases.push(n.clone());
                } else if let Some(s) = registry.convergence.iter().find(|s| &s.name == n) {
                    cases.extend(s.cases.iter().cloned());
                } else if registry.cases.iter().any(|c| &c.group == n) {
                    cases.extend(
                        registry
                            .cases
                            .iter()
                            .filter(|c| &c.group == n && c.enabled)
                            .map(|c| c.name.clone()),
                    );
                } else {
                    let mut known: Vec<&str> =
                        registry.cases.iter().map(|c| c.name.as_str()).collect();
                    known.push(STABILITY_MAP);
                    return Err(ValidateError::BadValue {
                        field: "CASE".into(),
                        value: n.clone(),
                        allowed: format!(
                            "a case, group or convergence study of cases.toml: {}",
                            known.join(", ")
                        ),
                    });
                }
            }
            cases.dedup();
            Ok((cases, map))
        }
    }
}

/// The scene text of a case, with the quick overrides applied if `quick`.
fn scene_text(root: &Path, case: &Case, quick: bool) -> Result<(PathBuf, String)> {
    let path = root.join(&case.scene);
    let text = std::fs::read_to_string(&path).map_err(|source| ValidateError::Read {
        path: path.clone(),
        source,
    })?;
    if !quick {
        return Ok((path, text));
    }
    let mut value: toml::Table = toml::from_str(&text).map_err(|e| ValidateError::Parse {
        path: path.clone(),
        message: e.to_string(),
    })?;
    if let Some(toml::Value::Array(objects)) = value.get_mut("objects") {
        for o in objects.iter_mut() {
            if let Some(toml::Value::Table(mesh)) = o.get_mut("mesh") {
                mesh.insert(
                    "level".into(),
                    toml::Value::Integer(case.quick.level as i64),
                );
            }
        }
    }
    if let Some(toml::Value::Table(time)) = value.get_mut("time") {
        time.remove("steps");
        time.insert("t_end_s".into(), toml::Value::Float(case.quick.t_end_s));
    }
    let text = toml::to_string(&value).map_err(|e| ValidateError::Parse {
        path: path.clone(),
        message: format!("cannot apply the quick overrides: {e}"),
    })?;
    Ok((path, text))
}

/// The file in a run folder that holds the diagnostic of a run that stopped on a failure.
pub const FAILED_FILE: &str = "failed.txt";

/// Whether `folder` holds a finished run of the scene ending at `t_end_s` (or one stopped by a failure).
fn finished(folder: &Path, t_end_s: Option<f64>) -> bool {
    if folder.join(FAILED_FILE).exists() {
        return true;
    }
    let obs = folder.join("observables.csv");
    let Ok(s) = read_column(&obs, "time") else {
        return false;
    };
    match t_end_s {
        Some(te) => s.time.last().is_some_and(|t| *t >= te * (1.0 - 1e-9)),
        None => true,
    }
}

fn read_wall_time(folder: &Path) -> Option<f64> {
    std::fs::read_to_string(folder.join("wall_time_s"))
        .ok()
        .and_then(|s| s.trim().parse().ok())
}

fn write_file(path: &Path, text: &str) -> Result<()> {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).map_err(|source| ValidateError::Write {
            path: dir.to_path_buf(),
            source,
        })?;
    }
    std::fs::write(path, text).map_err(|source| ValidateError::Write {
        path: path.to_path_buf(),
        source,
    })
}

/// Evaluates a case's check on its run folder.
fn evaluate(
    case: &Case,
    folder: &Path,
    references: &[ReferenceValue],
    scene: &SceneConfig,
) -> Result<CaseOutcome> {
    let mut out = CaseOutcome {
        name: case.name.clone(),
        title: case.title.clone(),
        group: case.group.clone(),
        command: format!("hemobim validate {}", case.name),
        wall_time_s: read_wall_time(folder),
        provenance: Provenance::Earlier,
        verdict: Verdict::NoResult,
        value: None,
        drift: None,
        reference: None,
        tolerance: None,
        series: None,
        note: String::new(),
    };
    let s = read_column(&folder.join("observables.csv"), case.check.column())?;
    let failure = std::fs::read_to_string(folder.join(FAILED_FILE)).ok();
    match &case.check {
        Check::Steady {
            reference,
            tolerance,
            window,
            steady_tolerance,
            ..
        } => {
            let st = steady_value(&s, *window);
            out.value = Some(st.value);
            out.drift = Some(st.drift);
            out.tolerance = *tolerance;
            let steady = st.drift <= *steady_tolerance;
            if let Some(name) = reference {
                let r = references.iter().find(|r| &r.name == name).ok_or_else(|| {
                    ValidateError::BadValue {
                        field: format!("case {}: check.reference", case.name),
                        value: name.clone(),
                        allowed: format!(
                            "a value of validation/reference/*.toml: {}",
                            references
                                .iter()
                                .map(|r| r.name.as_str())
                                .collect::<Vec<_>>()
                                .join(", ")
                        ),
                    }
                })?;
                let err = (st.value - r.value) / r.value;
                let tol = tolerance.unwrap_or(0.0);
                out.verdict = if steady && err.abs() <= tol {
                    Verdict::Pass
                } else {
                    Verdict::Fail
                };
                out.note = format!(
                    "steady value {:.5} ({:+.2} % from {:.5}, allowed {:.1} %); change over the last window {:.2} % \
                     (steady if <= {:.2} %)",
                    st.value,
                    100.0 * err,
                    r.value,
                    100.0 * tol,
                    100.0 * st.drift,
                    100.0 * steady_tolerance
                );
                if !steady {
                    out.note.push_str("; NOT STEADY");
                }
                out.reference = Some(r.clone());
            } else {
                out.verdict = Verdict::Reported;
                out.note = format!(
                    "value {:.5} at the end (mean over the last window); change over the last window {:.2} %{}",
                    st.value,
                    100.0 * st.drift,
                    if steady { "" } else { "; not yet steady" }
                );
            }
        }
        Check::MaxAbs { limit, .. } => {
            let m = max_abs(&s);
            out.value = Some(m);
            out.tolerance = *limit;
            match limit {
                Some(l) => {
                    out.verdict = if m <= *l {
                        Verdict::Pass
                    } else {
                        Verdict::Fail
                    };
                    out.note = format!(
                        "largest |{}| = {m:.3e} (limit {l:.1e})",
                        case.check.column()
                    );
                }
                None => {
                    out.verdict = Verdict::Reported;
                    out.note = format!("largest |{}| = {m:.3e}", case.check.column());
                }
            }
        }
        Check::BubbleFlux {
            object, tolerance, ..
        } => {
            let c = bubble_flux(case, scene, object, &s)?;
            out.value = Some(c.ratio);
            out.tolerance = *tolerance;
            out.reference = Some(exact_reference(
                "exact_periodic_bubble_flux",
                "ratio of the bubble's volume change to the exact one",
                "dV/dt = Phi = Q (1 - V/V_box): V_box - V = (V_box - V0) exp(-(V_p - V0)/V_box)",
                1.0,
                "exact: the flux balance of eq. (3.5) with the compensating sink of a net flux \
                 (module hemobim::bim::periodic; issue 5: surface average of u.n = Q (1 - phi_b)/(4 pi R^2))",
            ));
            out.verdict = match tolerance {
                Some(t) if (c.ratio - 1.0).abs() <= *t => Verdict::Pass,
                Some(_) => Verdict::Fail,
                None => Verdict::Reported,
            };
            let allowed = match tolerance {
                Some(t) => format!("allowed {:.2} %", 100.0 * t),
                None => "reported".into(),
            };
            out.note = format!(
                "volume change / exact = {:.5} ({:+.3} %, {allowed}); largest pointwise deviation \
                 {:.3} % of the amplitude; volume change / prescribed = {:.5} against 1 - phi_b = {:.5} \
                 (phi_b = {:.4}; Phi = Q without the sink would give 1)",
                c.ratio,
                100.0 * (c.ratio - 1.0),
                100.0 * c.max_deviation,
                c.ratio_to_prescribed,
                1.0 - c.phi_b,
                c.phi_b
            );
        }
        Check::JefferyQuarterTurn {
            aspect_ratio,
            tolerance,
            ..
        } => {
            let rate = match scene.run.flow {
                Some(FlowConfig::Shear { rate }) => rate / scene.units.time_s,
                _ => {
                    return Err(ValidateError::BadValue {
                        field: format!("case {}: [flow]", case.name),
                        value: "not a shear flow".into(),
                        allowed: "kind = \"shear\" for a jeffery_quarter_turn check".into(),
                    });
                }
            };
            let q = match jeffery::quarter_turn(&s.time, &s.value, *aspect_ratio, rate) {
                Ok(q) => q,
                // A run too short to reach the quarter turn (a coarse --quick run, or one that stopped)
                // is a result without a value, not an error of the registry.
                Err(e) => {
                    out.verdict = Verdict::Fail;
                    out.tolerance = Some(*tolerance);
                    out.note = match &failure {
                        Some(f) => {
                            format!("RUN STOPPED: {}; no quarter turn in the run: {e}", f.trim())
                        }
                        None => format!("no quarter turn in the run: {e}"),
                    };
                    out.series = Some(s);
                    return Ok(out);
                }
            };
            let err = (q.time - q.jeffery_time) / q.jeffery_time;
            out.value = Some(q.time);
            out.tolerance = Some(*tolerance);
            out.reference = Some(exact_reference(
                "jeffery_quarter_period",
                "time for the spheroid's axis to turn from the flow direction to across it, s",
                "T/4 = (pi/(2 gamma)) (r + 1/r)",
                q.jeffery_time,
                "G. B. Jeffery, The motion of ellipsoidal particles immersed in a viscous fluid, \
                 Proc. R. Soc. Lond. A 102 (1922) 161-179",
            ));
            out.verdict = if err.abs() <= *tolerance {
                Verdict::Pass
            } else {
                Verdict::Fail
            };
            out.note = format!(
                "quarter turn at t = {:.4e} s ({:+.2} % from Jeffery's T/4 = {:.4e} s, r = {aspect_ratio}, \
                 allowed {:.1} %); largest deviation of the turned angle from Jeffery's orbit before it \
                 {:.3} rad",
                q.time,
                100.0 * err,
                q.jeffery_time,
                100.0 * tolerance,
                q.max_orbit_deviation
            );
        }
    }
    if let Some(f) = failure {
        let t = s.time.last().copied().unwrap_or(0.0);
        out.note = format!(
            "RUN STOPPED at t = {t:.3e} s: {}; over the part that ran: {}",
            f.trim(),
            out.note
        );
        out.verdict = Verdict::Fail;
    }
    out.series = Some(s);
    Ok(out)
}

/// A reference value that is a closed form evaluated for the case (not a table of `validation/reference/`).
fn exact_reference(
    name: &str,
    quantity: &str,
    formula: &str,
    value: f64,
    citation: &str,
) -> ReferenceValue {
    ReferenceValue {
        name: name.into(),
        quantity: quantity.into(),
        formula: formula.into(),
        parameters: toml::Table::new(),
        value,
        citation: citation.into(),
    }
}

/// The `bubble_flux` comparison of a case (module [`flux`]): the drive of bubble `object` rebuilt from the
/// scene as the run builds it (rest volume the initial mesh volume), times and volumes in internal units.
fn bubble_flux(
    case: &Case,
    scene: &SceneConfig,
    object: &str,
    volume: &Series,
) -> Result<flux::FluxComparison> {
    let bad = |value: String, allowed: &str| ValidateError::BadValue {
        field: format!("case {}: check.object", case.name),
        value,
        allowed: allowed.into(),
    };
    let Some(lengths) = scene.domain.lengths() else {
        return Err(bad(
            object.into(),
            "a bubble in a periodic box ([domain] kind = \"periodic\")",
        ));
    };
    let o = scene
        .objects
        .iter()
        .find(|o| o.name == object)
        .ok_or_else(|| bad(object.into(), "the name of an object of the scene"))?;
    let Some(ObjectPhysics::Bubble {
        drive:
            BubbleDriveConfig::Prescribed {
                amplitude,
                radius_form,
                window,
            },
        ..
    }) = &o.physics
    else {
        return Err(bad(
            object.into(),
            "a bubble with drive kind = \"prescribed\"",
        ));
    };
    let phase = window
        .phase()
        .map_err(|e| bad(object.into(), &e.to_string()))?;
    // Internal units: lengths in units.length_m, times in units.time_s; the CSV is in um and s.
    let um3 = (1e-6 / scene.units.length_m).powi(3);
    let v: Vec<f64> = volume.value.iter().map(|x| x * um3).collect();
    let t: Vec<f64> = volume.time.iter().map(|x| x / scene.units.time_s).collect();
    let form = if *radius_form {
        DriveForm::Radius
    } else {
        DriveForm::Volume
    };
    let drive = PrescribedDrive::new(v.first().copied().unwrap_or(0.0), *amplitude, phase, form)
        .map_err(|e| bad(object.into(), &e.to_string()))?;
    flux::compare_bubble_volume(&t, &v, lengths[0] * lengths[1] * lengths[2], |s| {
        drive.volume(s)
    })
}

/// The state case `case` starts from: the final checkpoint of case `from` in `runs` with `from`'s scene.
/// Errors when `from` has not been run.
fn start_state(
    root: &Path,
    registry: &Registry,
    runs: &Path,
    case: &str,
    from: &str,
) -> Result<crate::scene::run::StartFrom> {
    let start = registry
        .cases
        .iter()
        .find(|c| c.name == from)
        .expect("Registry::check: start_from names a listed case");
    let checkpoint = runs.join(from).join("checkpoint.hcp");
    if !checkpoint.is_file() {
        return Err(ValidateError::BadValue {
            field: format!("case {case}: start_from"),
            value: format!("{from:?}"),
            allowed: format!(
                "needs {} from a finished run of that case: run `hemobim validate {from}` first",
                checkpoint.display()
            ),
        });
    }
    let (path, text) = scene_text(root, start, false)?;
    let base = path.parent().unwrap_or(Path::new(".")).to_path_buf();
    let scene = parse_scene(&text, &path, &base).map_err(|source| ValidateError::Scene {
        case: from.to_string(),
        source: Box::new(source),
    })?;
    Ok(crate::scene::run::StartFrom { checkpoint, scene })
}

/// Runs the selected cases (module docs), evaluates every case of the registry and writes the report.
pub fn validate(options: &ValidateOptions) -> Result<Validation> {
    let root = &options.root;
    let registry = Registry::load(root)?;
    let references = load_references(root)?;
    let (selected, run_map) = select(&registry, &options.selection)?;
    let runs = options
        .runs
        .clone()
        .unwrap_or_else(|| root.join(if options.quick { "runs-quick" } else { "runs" }));
    let report_path = options.report.clone().unwrap_or_else(|| {
        if options.quick {
            runs.join("REPORT.md")
        } else {
            root.join("REPORT.md")
        }
    });
    let quick_flag = if options.quick { " --quick" } else { "" };
    let mut cases = Vec::new();
    for case in &registry.cases {
        let folder = runs.join(&case.name);
        let (path, text) = scene_text(root, case, options.quick)?;
        let base = path.parent().unwrap_or(Path::new(".")).to_path_buf();
        let scene = parse_scene(&text, &path, &base).map_err(|source| ValidateError::Scene {
            case: case.name.clone(),
            source: Box::new(source),
        })?;
        let t_end_s = scene.run.time.and_then(|t| match t.stop {
            Stop::Time(te) => Some(te * scene.units.time_s),
            Stop::Steps(_) => None,
        });
        let wanted = selected.contains(&case.name);
        let have = finished(&folder, t_end_s);
        let mut provenance = if have {
            Provenance::Earlier
        } else {
            Provenance::Missing
        };
        if wanted && !(options.reuse && have) {
            tracing::info!(
                case = case.name.as_str(),
                "validate: running {}",
                path.display()
            );
            let start_from = match (&case.start_from, options.quick) {
                (Some(from), false) => Some(start_state(root, &registry, &runs, &case.name, from)?),
                _ => None,
            };
            let started = Instant::now();
            let _ = std::fs::remove_file(folder.join(FAILED_FILE));
            let ran = run_scene(
                &scene,
                &RunOptions {
                    out: Some(folder.clone()),
                    resume: None,
                    start_from,
                    progress: false,
                },
            );
            match ran {
                Ok(_) => {}
                Err(source) if source.is_bad_input() => {
                    return Err(ValidateError::Run {
                        case: case.name.clone(),
                        source: Box::new(source),
                    });
                }
                // A run that stops on a failure (inversion, NaN, solver) is a result: the report shows
                // it with the part that ran.
                Err(e) => {
                    tracing::error!(case = case.name.as_str(), "validate: the run stopped: {e}");
                    write_file(&folder.join(FAILED_FILE), &format!("{e}\n"))?;
                }
            }
            let wall = started.elapsed().as_secs_f64();
            write_file(&folder.join("wall_time_s"), &format!("{wall}\n"))?;
            provenance = Provenance::RunNow;
        }
        let mut outcome = if provenance == Provenance::Missing {
            CaseOutcome {
                name: case.name.clone(),
                title: case.title.clone(),
                group: case.group.clone(),
                command: String::new(),
                wall_time_s: None,
                provenance,
                verdict: Verdict::NoResult,
                value: None,
                drift: None,
                reference: None,
                tolerance: None,
                series: None,
                note: match &case.reason {
                    Some(r) if !case.enabled => format!("not run by --all: {r}"),
                    _ => "no finished run".into(),
                },
            }
        } else {
            let mut o = evaluate(case, &folder, &references, &scene)?;
            o.provenance = provenance;
            if options.quick && o.verdict != Verdict::NoResult {
                // A coarse, short run is a test of the machinery, not of the physics.
                o.verdict = Verdict::Reported;
            }
            o
        };
        outcome.command = format!("hemobim validate {}{quick_flag}", case.name);
        cases.push(outcome);
    }
    let map = match &registry.stability_map {
        None => None,
        Some(spec) => {
            let folder = runs.join(STABILITY_MAP);
            let csv_path = folder.join("map.csv");
            let levels = if options.quick {
                &spec.quick_levels
            } else {
                &spec.levels
            };
            let command = format!("hemobim validate {STABILITY_MAP}{quick_flag}");
            let existing = report::read_map_csv(&csv_path).ok();
            if run_map && !(options.reuse && existing.is_some()) {
                let started = Instant::now();
                let entries = stable_step_map(levels, spec.steps, spec.bisections)?;
                let wall = started.elapsed().as_secs_f64();
                write_file(&csv_path, &report::map_csv(&entries))?;
                write_file(&folder.join("wall_time_s"), &format!("{wall}\n"))?;
                Some(MapOutcome {
                    entries,
                    wall_time_s: Some(wall),
                    provenance: Provenance::RunNow,
                    command,
                })
            } else {
                existing.map(|entries| MapOutcome {
                    entries,
                    wall_time_s: read_wall_time(&folder),
                    provenance: Provenance::Earlier,
                    command,
                })
            }
        }
    };
    let validation = Validation {
        registry,
        cases,
        map,
        report: report_path.clone(),
    };
    report::write_report(&validation, options)?;
    Ok(validation)
}
