//! `configs/quickstart.toml`, shortened to a few steps, runs through the `hemobim run` binary and writes a
//! `.pvd` that parses and lists `.vtp` files that exist, and an observables CSV with a header and one row
//! per step.

use std::path::Path;
use std::process::Command;

#[test]
fn short_quickstart_writes_pvd_frames_and_observables() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(root.join("configs/quickstart.toml")).unwrap();
    assert!(text.contains("t_end_s = 3.0e-3"), "quickstart.toml changed");
    let short = text
        .replace("t_end_s = 3.0e-3", "steps = 2")
        .replace("frame_every = 20", "frame_every = 1")
        .replace("observables_every = 5", "observables_every = 1");
    let tmp = Path::new(env!("CARGO_TARGET_TMPDIR")).join("run_quickstart");
    let _ = std::fs::remove_dir_all(&tmp);
    std::fs::create_dir_all(&tmp).unwrap();
    let scene = tmp.join("quickstart_short.toml");
    std::fs::write(&scene, short).unwrap();
    let out_dir = tmp.join("out");
    let out = Command::new(env!("CARGO_BIN_EXE_hemobim"))
        .arg("run")
        .arg(&scene)
        .arg("--out")
        .arg(&out_dir)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "hemobim run failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );

    // The .pvd: an XML collection whose every DataSet names an existing file; 2 cells x 3 frames.
    let pvd = std::fs::read_to_string(out_dir.join("scene.pvd")).unwrap();
    assert!(pvd.starts_with("<?xml") && pvd.contains("<VTKFile type=\"Collection\""));
    assert!(pvd.trim_end().ends_with("</VTKFile>"));
    let files: Vec<&str> = pvd
        .lines()
        .filter(|l| l.contains("<DataSet"))
        .map(|l| {
            let start = l.find("file=\"").unwrap() + 6;
            &l[start..start + l[start..].find('"').unwrap()]
        })
        .collect();
    assert_eq!(files.len(), 6, "{pvd}");
    for f in &files {
        let vtp = std::fs::read_to_string(out_dir.join(f)).unwrap();
        assert!(vtp.contains("<VTKFile type=\"PolyData\""), "{f}");
        for field in [
            "velocity_m_per_s",
            "traction_jump_pa",
            "mean_curvature_per_um",
        ] {
            assert!(vtp.contains(field), "{f} lacks {field}");
        }
    }

    // The observables: a header with units and a row per step (0, 1, 2), all finite.
    let csv = std::fs::read_to_string(out_dir.join("observables.csv")).unwrap();
    let mut lines = csv.lines().filter(|l| !l.starts_with('#'));
    let header = lines.next().unwrap();
    assert!(
        header.starts_with("time [s],step [1],dt [s],rbc_a_centroid_x [um]"),
        "{header}"
    );
    assert!(header.contains("rbc_b_taylor_d [1]") && header.contains("gmres_iterations [1]"));
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse::<f64>().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 3);
    let n = header.split(',').count();
    for r in &rows {
        assert_eq!(r.len(), n);
        assert!(r.iter().all(|v| v.is_finite()));
    }
    assert!(out_dir.join("checkpoint.hcp").exists());
}

/// Runs `hemobim run SCENE --out DIR` on scene text; returns the exit code and standard error.
fn run_text(tag: &str, text: &str) -> (Option<i32>, String, std::path::PathBuf) {
    let tmp = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("run_cli_{tag}"));
    let _ = std::fs::remove_dir_all(&tmp);
    std::fs::create_dir_all(&tmp).unwrap();
    let scene = tmp.join("scene.toml");
    std::fs::write(&scene, text).unwrap();
    let out_dir = tmp.join("out");
    let out = Command::new(env!("CARGO_BIN_EXE_hemobim"))
        .arg("run")
        .arg(&scene)
        .arg("--out")
        .arg(&out_dir)
        .output()
        .unwrap();
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
        out_dir,
    )
}

#[test]
fn incomplete_scenes_are_bad_input_before_any_computation() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let quickstart = std::fs::read_to_string(root.join("configs/quickstart.toml")).unwrap();
    // No [time] table.
    let no_time = std::fs::read_to_string(root.join("configs/sphere_free_space.toml")).unwrap();
    let (code, stderr, out_dir) = run_text("no_time", &no_time);
    assert_eq!(code, Some(2), "{stderr}");
    assert!(
        stderr.contains("time: `hemobim run` needs a [time] table"),
        "{stderr}"
    );
    assert!(!out_dir.exists(), "nothing is written for a bad scene");
    // An object with membrane parameters but no `type`.
    let no_type = quickstart.replacen("type = \"rbc\"", "", 1);
    let (code, stderr, _) = run_text("no_type", &no_type);
    assert_eq!(code, Some(2), "{stderr}");
    assert!(
        stderr.contains(
            "objects[0].type: `membrane`, `viscosity_ratio`, `motion` and `drive` need a `type`"
        ),
        "{stderr}"
    );
}

#[test]
fn a_step_far_above_the_stability_limit_fails_with_a_diagnostic_and_a_last_checkpoint() {
    // dt = 1e-4 s is about 12 times the stability limit of the quickstart cells (about 8e-6 s): the
    // explicit step amplifies the area-dilatation mode until a face turns over, which the step check
    // catches before a garbage frame is written. Such a step is refused before the run starts
    // (tests/run_fixed_step.rs) unless the expert override `allow_unstable_dt` is set, as here.
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(root.join("configs/quickstart.toml"))
        .unwrap()
        .replace("safety = 0.5 ", "allow_unstable_dt = true\ndt_s = 1e-4 #")
        .replace("t_end_s = 3.0e-3", "steps = 50");
    let (code, stderr, out_dir) = run_text("blowup", &text);
    assert_eq!(code, Some(1), "{stderr}");
    assert!(stderr.contains("run failed: step "), "{stderr}");
    assert!(out_dir.join("failure.hcp").exists(), "{stderr}");
    let last = hemobim::io::checkpoint::read_checkpoint(out_dir.join("failure.hcp")).unwrap();
    assert!(
        last.objects
            .iter()
            .flatten()
            .flatten()
            .all(|x| x.is_finite())
    );
}
