//! `hemobim run` with `[output] format = "hdf5"` (feature `hdf5`): a quickstart-like scene (two RBCs in
//! shear, icosphere level 1) run for two steps writes `frames.h5` and `frames.xmf` with one frame per step,
//! whose last positions are the run's final state (scaled to um, the same product the writer is given, so
//! bitwise); a run stopped at a checkpoint and resumed leaves the same frames and sidecar as one run straight
//! through. Without the feature, the same scene is refused with a clear config error.
//!
//! Run: `cargo test --release --features hdf5 --test hdf5_run` (and `cargo test --release --test hdf5_run`
//! for the refusal).

use std::path::Path;

use hemobim::config::parse_scene;
#[cfg(feature = "hdf5")]
use hemobim::scene::run::{RunOptions, RunSummary, run_scene};

/// Two RBCs in shear as in configs/quickstart.toml, coarser (42 vertices each) and with a fixed step.
fn scene_text(steps: u64) -> String {
    let cell = |name: &str, x: f64, y: f64| {
        format!(
            r#"
[[objects]]
name = "{name}"
type = "rbc"
shape = {{ kind = "discocyte", radius = 3.91 }}
mesh = {{ level = 1 }}
position = [{x}, {y}, 0.0]
orientation = {{ axis = [1.0, 0.0, 0.0], angle_deg = 90.0 }}
viscosity_ratio = 1.0
membrane = {{ shear_modulus_n_per_m = 5e-6, area_ratio = 10.0, bending_modulus_j = 2e-19 }}
"#
        )
    };
    format!(
        r#"
tolerance = 1e-3
[units]
length_um = 1.0
viscosity_mpa_s = 1.0
time_s = 1.0e-3
[domain]
kind = "free_space"
[flow]
kind = "shear"
shear_rate_per_s = 500.0
[time]
integrator = "rk2"
dt_s = 2e-6
steps = {steps}
[output]
folder = "unused"
frame_every = 1
observables_every = 1
checkpoint_every = 1
format = "hdf5"
{}{}"#,
        cell("rbc_a", -3.5, 2.2),
        cell("rbc_b", 3.5, -2.2)
    )
}

#[cfg(not(feature = "hdf5"))]
#[test]
fn hdf5_format_needs_the_feature() {
    let e = parse_scene(&scene_text(2), Path::new("<hdf5 run>"), Path::new(".")).unwrap_err();
    let msg = e.to_string();
    assert!(msg.contains("output.format"), "{msg}");
    assert!(
        msg.contains("format = \"hdf5\" needs a build with --features hdf5"),
        "{msg}"
    );
}

#[test]
fn unknown_format_is_refused() {
    let text = scene_text(2).replace("format = \"hdf5\"", "format = \"netcdf\"");
    let e = parse_scene(&text, Path::new("<hdf5 run>"), Path::new(".")).unwrap_err();
    assert!(e.to_string().contains("\"vtk\" or \"hdf5\""), "{e}");
}

#[cfg(feature = "hdf5")]
fn run(text: &str, out: &Path, resume: Option<std::path::PathBuf>) -> RunSummary {
    let scene = parse_scene(text, Path::new("<hdf5 run>"), Path::new(".")).unwrap();
    run_scene(
        &scene,
        &RunOptions {
            out: Some(out.to_path_buf()),
            resume,
            start_from: None,
            progress: false,
        },
    )
    .unwrap()
}

#[cfg(feature = "hdf5")]
#[test]
fn two_step_run_writes_a_readable_frame_file() {
    let tmp = Path::new(env!("CARGO_TARGET_TMPDIR")).join("hdf5_run");
    let _ = std::fs::remove_dir_all(&tmp);
    let summary = run(&scene_text(2), &tmp.join("straight"), None);
    assert_eq!(summary.steps, 2);
    assert_eq!(summary.frames, 3, "frames at steps 0, 1 and 2");
    let dir = tmp.join("straight");
    assert!(dir.join("frames.xmf").is_file());
    assert!(
        !dir.join("scene.pvd").exists(),
        "no VTK series in hdf5 format"
    );
    {
        let h5 = hdf5::File::open(dir.join("frames.h5")).unwrap();
        let times: Vec<f64> = h5.dataset("time").unwrap().read_raw().unwrap();
        assert_eq!(times.len(), 3);
        assert_eq!(times[0], 0.0);
        assert_eq!(times[2].to_bits(), summary.time_s.to_bits());
        // The scene's length unit is 1 um, so the written positions are the state times 1.0.
        for (k, name) in ["rbc_a", "rbc_b"].iter().enumerate() {
            let g = format!("objects/{name}/frames/000002");
            let x: Vec<f64> = h5
                .dataset(&format!("{g}/positions"))
                .unwrap()
                .read_raw()
                .unwrap();
            let expect: Vec<u64> = summary.positions[k]
                .iter()
                .flatten()
                .map(|c| (c * 1.0).to_bits())
                .collect();
            assert_eq!(x.iter().map(|c| c.to_bits()).collect::<Vec<_>>(), expect);
            for field in [
                "velocity_m_per_s",
                "traction_jump_pa",
                "mean_curvature_per_um",
            ] {
                let ds = h5.dataset(&format!("{g}/{field}")).unwrap();
                assert_eq!(ds.shape()[0], 42, "{field}");
                let v: Vec<f64> = ds.read_raw().unwrap();
                assert!(
                    v.iter().all(|c| c.is_finite()) && v.iter().any(|&c| c != 0.0),
                    "{field}"
                );
            }
        }
    }
    let xmf = std::fs::read_to_string(dir.join("frames.xmf")).unwrap();
    roxmltree::Document::parse(&xmf).expect("well-formed sidecar");
    assert_eq!(xmf.matches("<Time ").count(), 3);

    // Stopped after one step (a checkpoint at the end), then resumed to two: the same file contents.
    run(&scene_text(1), &tmp.join("resumed"), None);
    let resumed = run(
        &scene_text(2),
        &tmp.join("resumed"),
        Some(tmp.join("resumed/checkpoint.hcp")),
    );
    assert_eq!(resumed.frames, 3);
    assert_eq!(
        std::fs::read_to_string(tmp.join("resumed/frames.xmf")).unwrap(),
        xmf
    );
    let (s, r) = (
        hdf5::File::open(dir.join("frames.h5")).unwrap(),
        hdf5::File::open(tmp.join("resumed/frames.h5")).unwrap(),
    );
    for k in 0..3 {
        for name in ["rbc_a", "rbc_b"] {
            for field in [
                "positions",
                "velocity_m_per_s",
                "traction_jump_pa",
                "mean_curvature_per_um",
            ] {
                let path = format!("objects/{name}/frames/{k:06}/{field}");
                let a: Vec<f64> = s.dataset(&path).unwrap().read_raw().unwrap();
                let b: Vec<f64> = r.dataset(&path).unwrap().read_raw().unwrap();
                let bits = |v: &[f64]| v.iter().map(|c| c.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&a), bits(&b), "{path}");
            }
        }
    }
}
