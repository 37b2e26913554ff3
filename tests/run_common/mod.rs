//! Helpers shared by the `hemobim run` integration tests: run a parsed scene into a fresh folder under
//! `CARGO_TARGET_TMPDIR` and read its `observables.csv` back as rows keyed by column name (units stripped).
#![allow(dead_code)]

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use hemobim::config::SceneConfig;
use hemobim::scene::run::{RunOptions, RunSummary, run_scene};

/// The output folder `CARGO_TARGET_TMPDIR/<name>`, emptied.
pub fn fresh_out(name: &str) -> PathBuf {
    let out = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&out);
    out
}

/// The rows of an `observables.csv`: comment lines skipped, each header's unit (after a space) dropped.
pub fn observables_rows(path: &Path) -> Vec<HashMap<String, f64>> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines().filter(|l| !l.starts_with('#'));
    let header: Vec<String> = lines
        .next()
        .unwrap()
        .split(',')
        .map(|h| h.split(' ').next().unwrap().to_string())
        .collect();
    lines
        .map(|l| {
            header
                .iter()
                .cloned()
                .zip(l.split(',').map(|v| v.parse::<f64>().unwrap()))
                .collect()
        })
        .collect()
}

/// Runs `scene` (no progress bar, no resume) into `CARGO_TARGET_TMPDIR/<name>` and returns the summary
/// and the observables' rows.
pub fn run_and_read(name: &str, scene: &SceneConfig) -> (RunSummary, Vec<HashMap<String, f64>>) {
    let out = fresh_out(name);
    let summary = run_scene(
        scene,
        &RunOptions {
            out: Some(out.clone()),
            resume: None,
            start_from: None,
            progress: false,
        },
    )
    .unwrap();
    (summary, observables_rows(&out.join("observables.csv")))
}

/// Enclosed volume of a closed triangulated surface (divergence theorem, outward orientation).
pub fn mesh_volume(x: &[[f64; 3]], faces: &[[usize; 3]]) -> f64 {
    faces
        .iter()
        .map(|f| {
            let (a, b, c) = (x[f[0]], x[f[1]], x[f[2]]);
            (a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0])
                + a[2] * (b[0] * c[1] - b[1] * c[0]))
                / 6.0
        })
        .sum()
}
