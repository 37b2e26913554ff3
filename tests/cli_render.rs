//! `hemobim render` draws a frame written by `hemobim mesh`: the channel scene's wall and RBC come back
//! from the .pvd and .vtp files, and the SVG holds the RBC's camera-facing faces and the wall's faces.

use std::path::Path;
use std::process::Command;

fn hemobim(args: &[&std::ffi::OsStr]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_hemobim"))
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn renders_the_channel_scene_and_names_a_missing_field() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("render_channel");
    let _ = std::fs::remove_dir_all(&dir);
    let scene = root.join("configs/channel_rbc.toml");
    let out = hemobim(&[
        "-q".as_ref(),
        "mesh".as_ref(),
        scene.as_os_str(),
        "--out".as_ref(),
        dir.as_os_str(),
        "--binary".as_ref(),
    ]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let pvd = dir.join("scene.pvd");
    let svg = dir.join("picture.svg");
    let out = hemobim(&[
        "render".as_ref(),
        pvd.as_os_str(),
        "--out".as_ref(),
        svg.as_os_str(),
        "--field".as_ref(),
        "mixed_area_um2".as_ref(),
    ]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(&svg).unwrap();
    // Walls are translucent polygons; the RBC's faces are opaque. Both must be there, and the colour bar
    // names the field.
    assert!(text.contains("fill-opacity"), "no wall faces drawn");
    assert!(text.matches("<polygon").count() > text.matches("fill-opacity").count());
    assert!(text.contains(">mixed_area_um2</text>"));

    let out = hemobim(&[
        "render".as_ref(),
        pvd.as_os_str(),
        "--field".as_ref(),
        "pressure".as_ref(),
    ]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("--field pressure") && err.contains("mixed_area_um2"),
        "{err}"
    );
    let missing = dir.join("missing.pvd");
    let out = hemobim(&["render".as_ref(), missing.as_os_str()]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("missing.pvd"));
}
