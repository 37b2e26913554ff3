//! Every file in `tests/bad_scenes/` is a broken scene. The built binary must refuse each one with exit
//! code 2 (bad input), without a panic, and with the message fragment that the file's first line gives
//! (`# expect: <fragment>`): the fragment names the field path, the value and what is allowed.

use std::path::{Path, PathBuf};
use std::process::Command;

fn bad_scenes() -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/bad_scenes");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .expect("tests/bad_scenes exists")
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    files
}

fn expected_fragment(path: &Path) -> String {
    let text = std::fs::read_to_string(path).unwrap();
    let first = text.lines().next().unwrap_or_default();
    first
        .strip_prefix("# expect: ")
        .unwrap_or_else(|| {
            panic!(
                "{}: first line must be `# expect: <fragment>`",
                path.display()
            )
        })
        .trim()
        .to_string()
}

#[test]
fn every_bad_scene_is_refused_with_its_message_and_exit_code_2() {
    let files = bad_scenes();
    assert!(files.len() >= 20, "only {} bad scenes found", files.len());
    let mut failures = Vec::new();
    for file in &files {
        let fragment = expected_fragment(file);
        for command in ["check", "mesh"] {
            let mut cmd = Command::new(env!("CARGO_BIN_EXE_hemobim"));
            cmd.arg(command).arg(file);
            if command == "mesh" {
                // Never written: the scene is refused before any output.
                cmd.arg("--out")
                    .arg(Path::new(env!("CARGO_TARGET_TMPDIR")).join("bad_scene_out"));
            }
            let out = cmd.output().expect("run hemobim");
            let stderr = String::from_utf8_lossy(&out.stderr);
            let code = out.status.code();
            if code != Some(2) || !stderr.contains(&fragment) || stderr.contains("panicked") {
                failures.push(format!(
                    "{} ({command}): exit {code:?}, expected 2 and the fragment\n    {fragment}\n  got stderr\n    {stderr}",
                    file.display()
                ));
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn bad_flags_are_bad_input() {
    let bin = env!("CARGO_BIN_EXE_hemobim");
    let quickstart = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/quickstart.toml");
    let cases: [(&[&str], &str); 4] = [
        (&["check"], "required arguments were not provided"),
        (&["frobnicate"], "unrecognized subcommand"),
        (&["--threads", "0", "check"], "--threads = 0"),
        (
            &["check", "/nonexistent/scene.toml"],
            "cannot read scene file",
        ),
    ];
    for (args, fragment) in cases {
        let mut cmd = Command::new(bin);
        cmd.args(args);
        if args.len() == 3 {
            cmd.arg(&quickstart);
        }
        let out = cmd.output().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(stderr.contains(fragment), "{args:?}: {stderr}");
    }
}
