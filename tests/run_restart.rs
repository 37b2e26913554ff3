//! Restart: a run interrupted at a checkpoint and resumed with `--resume` ends bit for bit where the same run
//! taken straight through ends (DESIGN.md section 7). The state of a step depends only on the positions, the
//! time and the step number, which the checkpoint stores exactly (hexadecimal bit patterns), so the
//! comparison is exact equality of every coordinate's bits, no tolerance.

use std::path::{Path, PathBuf};

use hemobim::config::parse_scene;
use hemobim::io::checkpoint::read_checkpoint;
use hemobim::scene::run::{RunOptions, RunSummary, run_scene};

/// A tiny RBC (icosphere level 1, 42 vertices) in shear with a Skalak membrane, bending and lambda = 1.
fn scene_text(steps: u64, step: &str, integrator: &str, motion: &str) -> String {
    format!(
        r#"
tolerance = 1e-3
[domain]
kind = "free_space"
[flow]
kind = "shear"
shear_rate_per_s = 500.0
[time]
integrator = "{integrator}"
{step}
steps = {steps}
[output]
folder = "unused"
frame_every = 2
observables_every = 1
checkpoint_every = 3
[[objects]]
name = "cell"
type = "rbc"
shape = {{ kind = "discocyte", radius = 3.91 }}
mesh = {{ level = 1 }}
position = [0.0, 0.0, 0.0]
orientation = {{ axis = [1.0, 0.0, 0.0], angle_deg = 60.0 }}
viscosity_ratio = 1.0
mesh_motion = "{motion}"
membrane = {{ area_ratio = 10.0 }}
"#
    )
}

fn run(text: &str, out: &Path, resume: Option<PathBuf>) -> RunSummary {
    let scene = parse_scene(text, Path::new("<restart test>"), Path::new(".")).unwrap();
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

fn bits(p: &[Vec<[f64; 3]>]) -> Vec<u64> {
    p.iter().flatten().flatten().map(|x| x.to_bits()).collect()
}

fn straight_and_resumed(step: &str, integrator: &str, tag: &str) {
    straight_and_resumed_with(step, integrator, "material", tag);
}

fn straight_and_resumed_with(step: &str, integrator: &str, motion: &str, tag: &str) {
    let tmp = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("run_restart_{tag}"));
    let _ = std::fs::remove_dir_all(&tmp);
    let straight = run(
        &scene_text(6, step, integrator, motion),
        &tmp.join("straight"),
        None,
    );
    assert_eq!(straight.steps, 6);
    // The interrupted run: the same scene stopped after 3 steps (it ends with a checkpoint) ...
    let first = run(
        &scene_text(3, step, integrator, motion),
        &tmp.join("resumed"),
        None,
    );
    assert_eq!(first.steps, 3);
    // ... then resumed to 6 steps in the same folder.
    let resumed = run(
        &scene_text(6, step, integrator, motion),
        &tmp.join("resumed"),
        Some(tmp.join("resumed/checkpoint.hcp")),
    );
    assert_eq!(resumed.steps, 6);
    assert_eq!(resumed.time_s.to_bits(), straight.time_s.to_bits());
    assert_eq!(bits(&resumed.positions), bits(&straight.positions));
    // The cell moved: the comparison is not between two copies of the initial mesh.
    let moved = straight.positions[0]
        .iter()
        .zip(&first.positions[0])
        .any(|(a, b)| a != b);
    assert!(moved);
    // The resumed observables file holds each step once, in order, like the straight one.
    let times = |dir: &str| -> Vec<String> {
        std::fs::read_to_string(tmp.join(dir).join("observables.csv"))
            .unwrap()
            .lines()
            .filter(|l| !l.starts_with('#') && !l.starts_with("time"))
            .map(|l| l.split(',').take(2).collect::<Vec<_>>().join(","))
            .collect()
    };
    assert_eq!(times("resumed"), times("straight"));
    // The final checkpoints agree bit for bit, the ALE reference points included.
    let ck = |dir: &str| read_checkpoint(tmp.join(dir).join("checkpoint.hcp")).unwrap();
    let (a, b) = (ck("resumed"), ck("straight"));
    assert_eq!(bits(&a.references), bits(&b.references));
    assert_eq!(bits(&a.objects), bits(&b.objects));
    if motion == "normal_relaxed" {
        assert_eq!(a.references[0].len(), a.objects[0].len());
    }
}

#[test]
fn resumed_fixed_step_rk2_run_is_bit_identical() {
    straight_and_resumed("dt_s = 2e-6", "rk2", "fixed_rk2");
}

#[test]
fn resumed_adaptive_euler_run_is_bit_identical() {
    straight_and_resumed("safety = 0.5", "euler", "adaptive_euler");
}

/// The embedded Bogacki-Shampine 3(2) pair: its controller (next proposed step, counts, last error norm)
/// is in the checkpoint, so the resumed run takes the same steps.
#[test]
fn resumed_embedded_pair_run_is_bit_identical() {
    straight_and_resumed(
        "safety = 0.5\nerror_tolerance_um = 1e-4",
        "bogacki_shampine",
        "embedded_bs32",
    );
}

/// An ALE mesh (`mesh_motion = "normal_relaxed"` on an RBC): the reference points `X_v` are integrated with
/// the positions and stored in the checkpoint (format version 2), so the resumed run is bit-identical too.
#[test]
fn resumed_ale_run_is_bit_identical() {
    straight_and_resumed_with("safety = 0.5", "rk2", "normal_relaxed", "ale_rk2");
}
