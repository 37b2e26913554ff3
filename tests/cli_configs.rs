//! The example scenes in `configs/` pass `hemobim check`, and `hemobim mesh` writes one .vtp per object
//! and wall plus a .pvd collection that lists them.

use std::path::{Path, PathBuf};
use std::process::Command;

fn configs() -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs");
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    files
}

#[test]
fn every_example_config_passes_check() {
    let files = configs();
    assert!(files.iter().any(|f| f.ends_with("quickstart.toml")));
    for file in files {
        let out = Command::new(env!("CARGO_BIN_EXE_hemobim"))
            .arg("check")
            .arg(&file)
            .output()
            .unwrap();
        let stdout = String::from_utf8_lossy(&out.stdout);
        assert_eq!(
            out.status.code(),
            Some(0),
            "{}: {}",
            file.display(),
            String::from_utf8_lossy(&out.stderr)
        );
        assert!(
            stdout.contains(": valid") && stdout.contains("would compute"),
            "{stdout}"
        );
    }
}

#[test]
fn quickstart_mesh_writes_vtp_and_pvd() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let out_dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("quickstart_mesh");
    let _ = std::fs::remove_dir_all(&out_dir);
    let out = Command::new(env!("CARGO_BIN_EXE_hemobim"))
        .arg("-q")
        .arg("mesh")
        .arg(root.join("configs/quickstart.toml"))
        .arg("--out")
        .arg(&out_dir)
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    // Two discocytes at level 2: 10 * 4^2 + 2 = 162 vertices and 20 * 4^2 = 320 faces each.
    assert!(
        stdout.contains("rbc_a") && stdout.contains("162") && stdout.contains("320"),
        "{stdout}"
    );
    let pvd = std::fs::read_to_string(out_dir.join("scene.pvd")).unwrap();
    for name in ["rbc_a", "rbc_b"] {
        assert!(pvd.contains(&format!("file=\"{name}.vtp\"")), "{pvd}");
        let vtp = std::fs::read_to_string(out_dir.join(format!("{name}.vtp"))).unwrap();
        assert!(vtp.contains("NumberOfPoints=\"162\"") && vtp.contains("NumberOfPolys=\"320\""));
    }
}

#[test]
fn binary_vtp_is_written_on_request() {
    let out_dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("channel_binary");
    let out = Command::new(env!("CARGO_BIN_EXE_hemobim"))
        .args(["-q", "mesh", "--binary"])
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/channel_rbc.toml"))
        .arg("--out")
        .arg(&out_dir)
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let vtp = std::fs::read_to_string(out_dir.join("duct.vtp")).unwrap();
    assert!(vtp.contains("format=\"binary\"") && !vtp.contains("format=\"ascii\""));
}

#[test]
fn mesh_to_an_unwritable_folder_is_an_internal_failure() {
    // A regular file where the output folder should be: exit code 1, not 2 (the scene is fine).
    let blocker = Path::new(env!("CARGO_TARGET_TMPDIR")).join("not_a_folder");
    std::fs::write(&blocker, "x").unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_hemobim"))
        .arg("mesh")
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/quickstart.toml"))
        .arg("--out")
        .arg(&blocker)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("cannot write"), "{stderr}");
}
