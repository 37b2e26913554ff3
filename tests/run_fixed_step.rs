//! A fixed time step above the stability limit of the force laws is refused before any computation or
//! output, with exit code 2 and a message that names `time.dt_s`, its value and the limit (issue 6: "bad
//! input gets a clear error ... parameters that would make a run unstable").
//!
//! The scene: a neo-Hookean capsule of radius 2 um, `G_s` = 4e-6 N/m, at mesh level 2 (shortest edge
//! about 0.5 um) in water-like fluid (`mu` = 1 mPa s, the default). The mode-analysis shear limit of
//! `scene::stability` at safety 1 for Heun (beta = 2, lambda = 1) is `dt = (4/pi) mu h / kappa_S` with
//! `kappa_S = max(G_s, (K_s + G_s)/2) = 2 G_s` for neo-Hookean (`K_s = 3 G_s`): about
//! `1.27 * 1e-3 * 0.5e-6 / 8e-6 = 8e-5 s`. A step of 1e-3 s is ten times above it; 1e-6 s is far below.

use std::path::Path;
use std::process::Command;

fn scene(dt_s: f64, folder: &Path) -> String {
    format!(
        r#"
[domain]
kind = "free_space"

[flow]
kind = "shear"
shear_rate_per_s = 100.0

[time]
integrator = "rk2"
dt_s = {dt_s:e}
steps = 1

[output]
folder = "{}"

[[objects]]
name = "capsule"
type = "capsule"
shape = {{ kind = "sphere", radius = 2.0 }}
mesh = {{ level = 2 }}
position = [0.0, 0.0, 0.0]
membrane = {{ law = "neo_hookean", shear_modulus_n_per_m = 4e-6 }}
"#,
        folder.display()
    )
}

fn run(dt_s: f64, name: &str) -> (Option<i32>, String, std::path::PathBuf) {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("out");
    let file = dir.join("scene.toml");
    std::fs::write(&file, scene(dt_s, &out)).unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_hemobim"))
        .args(["-q", "run"])
        .arg(&file)
        .output()
        .expect("run hemobim");
    (
        o.status.code(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
        out,
    )
}

#[test]
fn a_fixed_step_above_the_stability_limit_is_refused_before_any_output() {
    let (code, stderr, out) = run(1e-3, "fixed_step_too_large");
    assert_eq!(code, Some(2), "stderr: {stderr}");
    assert!(
        stderr.contains("time.dt_s: 1e-3 s is above the stability limit"),
        "stderr: {stderr}"
    );
    assert!(stderr.contains("object 0 (capsule)"), "stderr: {stderr}");
    assert!(!stderr.contains("panicked"), "stderr: {stderr}");
    assert!(
        !out.exists(),
        "no output may be written for a refused scene"
    );
}

#[test]
fn a_fixed_step_below_the_stability_limit_runs() {
    let (code, stderr, out) = run(1e-6, "fixed_step_stable");
    assert_eq!(code, Some(0), "stderr: {stderr}");
    assert!(out.join("observables.csv").exists());
}
