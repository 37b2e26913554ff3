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
