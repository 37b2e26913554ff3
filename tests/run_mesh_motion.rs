//! Mesh motion of `hemobim run` (module `hemobim::scene::mesh_motion`): a drop in shear whose vertices move
//! with the normal velocity plus a tangential relaxation keeps a regular mesh and settles at Taylor's
//! deformation, and its shape follows the material-vertex run while that one's mesh is still regular. The
//! scene option is refused where it would be wrong (rigid particles).
//!
//! The drop: radius a = 2 um, Ca = mu gamma a/sigma = 0.05, lambda = 1, level 2 (162 vertices), RK2 at half
//! the tension stability limit. Small-deformation theory (Taylor 1932; Cox 1969 for the transient):
//! D(t) = D_inf (1 - exp(-t/tau)), D_inf = Ca (19 lambda + 16)/(16 lambda + 16) = 0.05469,
//! tau = (mu a/sigma) (2 lambda + 3)(19 lambda + 16)/(40 (lambda + 1)) = 2.1875 mu a/sigma = 1.094 ms.

use std::collections::HashMap;
use std::path::Path;

use hemobim::config::{SceneConfig, parse_scene};
use hemobim::scene::run::{RunOptions, RunSummary, run_scene};

mod run_common;
use run_common::run_and_read;

const DROP: &str = r#"
tolerance = 1e-4
[domain]
kind = "free_space"
[flow]
kind = "shear"
shear_rate_per_s = 100.0
[time]
integrator = "rk2"
safety = 0.5
t_end_s = T_END
volume_correction = CORRECTION
[output]
folder = "unused"
frame_every = 100000
[[objects]]
name = "drop"
type = "drop"
MOTION
shape = { kind = "sphere", radius = 2.0 }
mesh = { level = 2 }
position = [0.0, 0.0, 0.0]
viscosity_ratio = 1.0
membrane = { surface_tension_n_per_m = 4e-6 }
"#;

const D_INF: f64 = 0.05 * 35.0 / 32.0;
const TAU_S: f64 = 2.1875 * 1e-3 * 2e-6 / 4e-6;

fn scene(t_end: f64, correction: bool, motion: &str) -> SceneConfig {
    let text = DROP
        .replace("T_END", &format!("{t_end:e}"))
        .replace("CORRECTION", &correction.to_string())
        .replace("MOTION", motion);
    parse_scene(&text, Path::new("<run_mesh_motion test>"), Path::new(".")).unwrap()
}

fn run(name: &str, scene: &SceneConfig) -> (RunSummary, Vec<HashMap<String, f64>>) {
    run_and_read(&format!("run_mesh_motion_{name}"), scene)
}

/// Longest over shortest edge.
fn edge_ratio(x: &[[f64; 3]], faces: &[[usize; 3]]) -> f64 {
    let (mut lo, mut hi) = (f64::INFINITY, 0.0_f64);
    for f in faces {
        for k in 0..3 {
            let (a, b) = (x[f[k]], x[f[(k + 1) % 3]]);
            let l = ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt();
            lo = lo.min(l);
            hi = hi.max(l);
        }
    }
    hi / lo
}

/// The row closest to time `t` (s).
fn at(rows: &[HashMap<String, f64>], t: f64) -> &HashMap<String, f64> {
    rows.iter()
        .min_by(|a, b| (a["time"] - t).abs().total_cmp(&(b["time"] - t).abs()))
        .unwrap()
}

#[test]
fn relaxed_drop_settles_at_taylor_with_a_regular_mesh() {
    let s = scene(8e-3, true, "");
    let (summary, rows) = run("settles", &s);
    let faces = &s.objects[0].mesh.faces;
    let d_end = rows.last().unwrap()["drop_taylor_d"];
    // Taylor's D_inf carries an O(Ca) relative correction (5 % at Ca = 0.05) and the level-2 mesh an
    // O((h/a)^2) one ((0.27)^2 = 7 %, partly cancelling): the acceptance tolerance of 5 % (issue 6).
    assert!(
        (d_end / D_INF - 1.0).abs() < 0.05,
        "D = {d_end} against Taylor {D_INF}"
    );
    // Settled: the linear transient has decayed to exp(-8/1.094) = 7e-4 of D_inf, so D may change by at most
    // that plus the integrator's drift; the material-vertex run still rose by 5 % per 2.4 ms here
    // (validation/NOTES.md finding 1). Allowed: 0.5 % over the last 2 ms.
    let d_before = at(&rows, 6e-3)["drop_taylor_d"];
    assert!(
        ((d_end - d_before) / d_end).abs() < 5e-3,
        "D went from {d_before} at 6 ms to {d_end} at 8 ms"
    );
    // The transient follows Taylor's relaxation at t = 2 ms within the same 5 %.
    let r = at(&rows, 2e-3);
    let d_lin = D_INF * (1.0 - (-r["time"] / TAU_S).exp());
    assert!(
        (r["drop_taylor_d"] / d_lin - 1.0).abs() < 0.05,
        "D(2 ms) = {} against the linear transient {d_lin}",
        r["drop_taylor_d"]
    );
    // The mesh stays regular: edge ratio 1.18 at the start; the material-vertex run reaches 3.5 by 12 ms.
    let ratio = edge_ratio(&summary.positions[0], faces);
    assert!(ratio < 1.6, "edge ratio {ratio} after 8 ms");
}

#[test]
fn relaxed_and_material_drops_agree_while_the_mesh_is_regular() {
    // 0.5 ms (0.05 shear strains, three steps): the two runs discretise the same surface with different
    // vertices, so their shapes may differ by the discretisation error, O((h/a)^2) with h the longest
    // edge of the level-2 mesh ((0.30)^2 = 0.09 relative), and no more. The volume is left uncorrected so
    // that its drift (the discrete single layer is not exactly divergence-free) is compared too.
    let material = run(
        "material",
        &scene(5e-4, false, "mesh_motion = \"material\""),
    );
    let relaxed = run("relaxed", &scene(5e-4, false, ""));
    let (m, r) = (material.1.last().unwrap(), relaxed.1.last().unwrap());
    let h2 = 0.09;
    let d = (m["drop_taylor_d"], r["drop_taylor_d"]);
    assert!(
        (d.0 - d.1).abs() < h2 * d.0,
        "D material {} relaxed {}",
        d.0,
        d.1
    );
    let v = (m["drop_volume_drift"], r["drop_volume_drift"]);
    assert!(
        (v.0 - v.1).abs() < h2 * v.0.abs(),
        "volume drift material {} relaxed {}",
        v.0,
        v.1
    );
    // Inclination: both start at 45 degrees and rotate towards the flow by O(gamma t); they agree within
    // h^2 of that rotation (plus 1e-3 rad for the measurement of a nearly round shape).
    let i = (m["drop_inclination"], r["drop_inclination"]);
    let rotation = std::f64::consts::FRAC_PI_4 - i.0;
    assert!(
        (i.0 - i.1).abs() < h2 * rotation.abs() + 1e-3,
        "inclination material {} relaxed {}",
        i.0,
        i.1
    );
}

/// A rigid particle moves rigidly: `"normal_relaxed"` is refused (elastic membranes take it as an ALE mesh,
/// tests/run_ale.rs).
#[test]
fn normal_relaxed_is_refused_for_rigid_particles() {
    let text = r#"
[domain]
kind = "free_space"
[[objects]]
type = "rigid"
mesh_motion = "normal_relaxed"
shape = { kind = "sphere", radius = 2.0 }
mesh = { level = 2 }
position = [0.0, 0.0, 0.0]
"#;
    let e = parse_scene(text, Path::new("<t>"), Path::new("."))
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("objects[0].mesh_motion"), "{e}");
    assert!(e.contains("material"), "{e}");
    let bad = text.replace("\"normal_relaxed\"", "\"lagrangian\"");
    let e = parse_scene(&bad, Path::new("<t>"), Path::new("."))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("objects[0].mesh_motion") && e.contains("lagrangian"),
        "{e}"
    );
}

#[test]
fn level_zero_is_refused_for_deformable_objects() {
    let s = parse_scene(
        &DROP
            .replace("T_END", "1e-4")
            .replace("CORRECTION", "true")
            .replace("MOTION", "")
            .replace("level = 2", "level = 0"),
        Path::new("<t>"),
        Path::new("."),
    )
    .unwrap();
    let e = run_scene(
        &s,
        &RunOptions {
            out: Some(Path::new(env!("CARGO_TARGET_TMPDIR")).join("run_mesh_motion_level0")),
            resume: None,
            start_from: None,
            progress: false,
        },
    )
    .unwrap_err();
    assert!(e.is_bad_input());
    let e = e.to_string();
    assert!(e.starts_with("objects[0].mesh.level = 0"), "{e}");
    assert!(e.contains(">= 1"), "{e}");
}
