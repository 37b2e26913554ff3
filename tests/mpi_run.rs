//! The distributed solver and `mpirun -np N hemobim run` against the serial code, on 1, 2 and 4 ranks
//! (oversubscribed on a small machine): one solve of eq. (3.5) for RBCs of viscosity ratio 5 in a periodic
//! cube (example `mpi_solve_check`), and time steps of scenes through the `hemobim` binary, compared with
//! the serial run's observables; the same rank count twice gives the same bits; a failure on one rank stops
//! every rank with one message, and nothing hangs.
//!
//! Tolerances: the distributed path differs from the serial one only in the order of floating-point
//! additions (the distributed Ewald sum's real-space neighbour order and ghost-plane folds, and the GMRES
//! inner products as per-object partial sums). Each is a relative perturbation of order `1e-16` to `1e-15`
//! of the operator; GMRES converged to 1e-7 with the same iteration count carries it into the solution
//! amplified by the conditioning of the second-kind system (of order 1 to 10 for lambda = 5), so `1e-12`
//! relative (the acceptance bound) holds with a margin of ~100.
//!
//! Needs Open MPI (`apt-get install -y libopenmpi-dev openmpi-bin libclang-dev`) and feature `mpi`:
//! `cargo test --release --features mpi --test mpi_run`. The test builds the example and the binary first
//! (same profile), so it never runs a stale one.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;
use std::time::Duration;

#[path = "../fmm/tests/support/mpirun.rs"]
#[allow(dead_code)] // `build_example` is not used here (see `built`).
mod support;

use support::Run;

/// Bound on one run: a run takes seconds to a minute on a quiet machine; this guards against a hang.
const TIMEOUT: Duration = Duration::from_secs(600);

/// Builds (once per test run) the example and the binary with feature `mpi` in this test's profile, so
/// the tests never run a stale one; returns `target/<profile>`. One cargo command for both: an example
/// activates the dev-dependencies, whose features unify with the library's dependencies, so building the
/// binary alone would build a second variant of the library (`support::build_example` builds one example).
fn built() -> &'static PathBuf {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let exe = std::env::current_exe().expect("test executable path");
        let dir = exe
            .parent()
            .and_then(|d| d.parent())
            .expect("target/<profile>/deps/<test>")
            .to_path_buf();
        let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
        let mut cmd = Command::new(cargo);
        cmd.args([
            "build",
            "-p",
            "hemobim",
            "--features",
            "mpi",
            "--example",
            "mpi_solve_check",
            "--bin",
            "hemobim",
        ]);
        if dir.file_name().is_some_and(|n| n == "release") {
            cmd.arg("--release");
        }
        let st = cmd
            .status()
            .expect("run cargo to build the example and the binary");
        assert!(st.success(), "building mpi_solve_check and hemobim failed");
        dir
    })
}

fn example() -> PathBuf {
    built().join("examples").join("mpi_solve_check")
}

fn binary() -> PathBuf {
    built().join("hemobim")
}

/// Runs `cmd` (a serial run, or an MPMD mpirun that [`support::mpirun`] does not express) to its end with
/// the environment that root and oversubscription need, failing the test if it does not finish within
/// [`TIMEOUT`].
fn run(cmd: Command, what: &str) -> Run {
    support::run_to_end(cmd, what, TIMEOUT)
}

/// `mpirun --bind-to none -np <np> <program> <args>` with `threads` rayon threads per rank
/// ([`support::mpirun`]).
fn mpirun(np: usize, threads: usize, program: &Path, args: &[&str]) -> Run {
    let threads = threads.to_string();
    support::mpirun(
        program,
        np,
        args,
        &[("RAYON_NUM_THREADS", threads.as_str())],
        TIMEOUT,
    )
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("hemobim_mpi_run_{}_{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("scratch dir");
    d
}

/// The velocities written by `mpi_solve_check` (hex bits of each f64).
fn read_bits(path: &Path) -> Vec<f64> {
    let text = std::fs::read_to_string(path).expect("solution file");
    text.split_whitespace()
        .map(|h| f64::from_bits(u64::from_str_radix(h, 16).expect("hex")))
        .collect()
}

/// `|a - b|/|b|` in the 2-norm.
fn rel_diff(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    let d: f64 = a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum();
    let n: f64 = b.iter().map(|y| y * y).sum();
    (d / n).sqrt()
}

/// Lines that our programs print for an agreed failure (mpirun's own banner is not counted).
fn error_lines<'a>(stderr: &'a str, prefix: &str) -> Vec<&'a str> {
    stderr.lines().filter(|l| l.starts_with(prefix)).collect()
}

#[test]
fn one_solve_matches_the_serial_solver_on_1_2_4_ranks() {
    let dir = scratch("solve");
    let serial = dir.join("serial.txt");
    let mut cmd = Command::new(example());
    cmd.arg(&serial)
        .arg("--serial")
        .env("RAYON_NUM_THREADS", "2");
    let r = run(cmd, "mpi_solve_check --serial");
    assert_eq!(r.code, Some(0), "stderr:\n{}", r.stderr);
    let reference = read_bits(&serial);
    // Three cells of 162 vertices.
    assert_eq!(reference.len(), 3 * 3 * 162, "{} values", reference.len());
    let mut bits = Vec::new();
    for np in [1, 2, 4] {
        let out = dir.join(format!("np{np}.txt"));
        let r = mpirun(np, 1, &example(), &[out.to_str().unwrap()]);
        assert_eq!(
            r.code,
            Some(0),
            "np {np}\nstdout:\n{}\nstderr:\n{}",
            r.stdout,
            r.stderr
        );
        let v = read_bits(&out);
        let e = rel_diff(&v, &reference);
        println!("np {np}: relative difference to the serial solve {e:e}");
        assert!(e < 1e-12, "np {np}: {e:e}");
        bits.push(std::fs::read_to_string(&out).unwrap());
    }
    // The same rank and thread counts again: the same bits.
    let out = dir.join("np2_again.txt");
    let r = mpirun(2, 1, &example(), &[out.to_str().unwrap()]);
    assert_eq!(r.code, Some(0), "stderr:\n{}", r.stderr);
    assert_eq!(std::fs::read_to_string(&out).unwrap(), bits[1]);
}

#[test]
fn a_nan_in_one_ranks_forces_stops_all_ranks_with_one_message() {
    let dir = scratch("nan");
    let out = dir.join("x.txt");
    let r = mpirun(
        2,
        1,
        &example(),
        &[out.to_str().unwrap(), "--nan-on-rank", "1"],
    );
    assert_eq!(r.code, Some(1), "stderr:\n{}", r.stderr);
    let lines = error_lines(&r.stderr, "mpi_solve_check: ");
    assert_eq!(lines.len(), 1, "stderr:\n{}", r.stderr);
    assert!(
        lines[0].starts_with("mpi_solve_check: rank 1 of 2 failed: ")
            && lines[0].contains("traction_jump")
            && lines[0].contains("not finite"),
        "{}",
        lines[0]
    );
    assert!(!out.exists());
}

#[test]
fn a_bad_scene_on_one_rank_stops_all_ranks_with_one_message() {
    let dir = scratch("bad");
    let out = dir.join("x.txt");
    let r = mpirun(
        4,
        1,
        &example(),
        &[out.to_str().unwrap(), "--bad-viscosity-on-rank", "2"],
    );
    assert_eq!(r.code, Some(1), "stderr:\n{}", r.stderr);
    let lines = error_lines(&r.stderr, "mpi_solve_check: ");
    assert_eq!(lines.len(), 1, "stderr:\n{}", r.stderr);
    assert!(
        lines[0].starts_with("mpi_solve_check: rank 2 of 4 failed: ")
            && lines[0].contains("viscosity"),
        "{}",
        lines[0]
    );
}

/// The observables table of a run folder: header names and rows of numbers.
fn observables(dir: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(dir.join("observables.csv")).expect("observables.csv");
    let mut lines = text.lines().filter(|l| !l.starts_with('#'));
    let header: Vec<String> = lines
        .next()
        .expect("header")
        .split(',')
        .map(|s| s.trim().to_string())
        .collect();
    let rows = lines
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            l.split(',')
                .map(|v| v.trim().parse::<f64>().expect("number"))
                .collect()
        })
        .collect();
    (header, rows)
}

/// Per column (all but the wall time), `max_rows |a - b| / scale`, each observable
/// against its natural scale over the serial run `b`. The distributed run differs from the serial one by
/// round-off in the order of additions, so the state (vertex positions) differs by a relative `eps ~ 1e-13`;
/// each scale below is the size an observable's change has for such a perturbation of the state, so that
/// `1e-12` is the same requirement (the state to 1e-12) for every column:
/// - a component of a centroid or a velocity: the largest of the three components (a vector is compared
///   to its size: a cross-stream velocity 1e-5 of the stream is not resolved to 1e-12 of itself);
/// - a drift (`_drift`, already relative to the initial area or volume) and the dimensionless shape
///   ratios (`_taylor_d`, `_taylor_d_3d`, `_inclination_anisotropy`): 1. `D = (L - B)/(L + B)` moves by
///   `|dD| <= |dL|/L + |dB|/B ~ 2 eps` whatever its size; relative to itself it would be amplified by
///   `1/D`, large for a cell that starts near `D = 0` in the shear plane;
/// - the elastic energy (`_elastic_energy`): `G_s A` (the energy of an O(1) strain; `G_s` the default RBC
///   shear modulus of the test scenes' cells, `A` the area column). `E = int W(strain) dA` with
///   `W ~ G_s strain^2` moves by `|dE| <= 2 sqrt(E K A) eps` (Cauchy-Schwarz; `K` the stiffest modulus,
///   `G_s C` for the area term), so relative to itself it is amplified by `sqrt(K A/E)`, ~1e3 for a cell
///   strained by 1e-3 from its stress-free start (measured: 2.6e-11 relative after ten steps of
///   tests/mpi_scenes/two_rbc.toml, and the same spread between two serial runs whose initial positions
///   differ by 2e-13 relative);
/// - the particle stresslet `S_xy`: the larger of `|S_xy|` and the object's stored energy (elastic +
///   bending + surface), the size of the first moment of its membrane traction `int (x - c) Delta f dA`
///   of which `S_xy` is a small remainder;
/// - the inclination (`_inclination`): per row, `|d theta| alpha` with `alpha` the in-plane anisotropy of
///   the same row (`_inclination_anisotropy`, module docs of `hemobim::scene::observables`): a relative
///   perturbation `eps` of the second moments turns the section's axis by `~ eps/alpha` rad, so the angle
///   is held to round-off only where the section is anisotropic; angles are compared modulo pi;
/// - anything else: its own largest value.
///
/// Returns `(column, max_rows |a - b| / scale)` per column.
fn observables_diff_by_column(a: &Path, b: &Path) -> Vec<(String, f64)> {
    let (ha, ra) = observables(a);
    let (hb, rb) = observables(b);
    assert_eq!(ha, hb, "columns differ");
    assert_eq!(ra.len(), rb.len(), "row counts differ");
    let column = |name: &str| ha.iter().position(|n| n.split(' ').next() == Some(name));
    let col_max = |name: &str| -> Option<f64> {
        let c = column(name)?;
        Some(rb.iter().map(|r| r[c].abs()).fold(0.0, f64::max))
    };
    let mut out = Vec::new();
    for (c, full) in ha.iter().enumerate() {
        let name = full.split(' ').next().unwrap_or("");
        if name.starts_with("step_wall_time") {
            continue;
        }
        if let Some(obj) = name.strip_suffix("_inclination") {
            let alpha = column(&format!("{obj}_inclination_anisotropy"))
                .expect("an anisotropy column beside each inclination");
            let worst = ra
                .iter()
                .zip(&rb)
                .map(|(x, y)| {
                    let d = (x[c] - y[c]).abs() % std::f64::consts::PI;
                    d.min(std::f64::consts::PI - d) * y[alpha]
                })
                .fold(0.0, f64::max);
            out.push((name.to_string(), worst));
            continue;
        }
        let own = rb.iter().map(|r| r[c].abs()).fold(0.0, f64::max);
        let vector = ["_centroid_", "_velocity_"]
            .iter()
            .find_map(|tag| name.rfind(tag).map(|i| (&name[..i + tag.len()], name)));
        let scale = if let Some((stem, _)) = vector {
            ["x", "y", "z"]
                .iter()
                .filter_map(|d| col_max(&format!("{stem}{d}")))
                .fold(own, f64::max)
        } else if name.ends_with("_drift")
            || name.ends_with("_taylor_d")
            || name.ends_with("_taylor_d_3d")
            || name.ends_with("_inclination_anisotropy")
        {
            1.0
        } else if let Some(obj) = name.strip_suffix("_elastic_energy") {
            // Area in um^2, G_s in N/m: G_s A in J.
            let area_um2 = col_max(&format!("{obj}_area")).expect("an area column per object");
            own.max(hemobim::config::physics::RBC_SHEAR_MODULUS_N_PER_M * area_um2 * 1e-12)
        } else if let Some(obj) = name.strip_suffix("_stresslet_xy") {
            let energy: f64 = ["elastic_energy", "bending_energy", "surface_energy"]
                .iter()
                .filter_map(|e| col_max(&format!("{obj}_{e}")))
                .sum();
            own.max(energy)
        } else {
            own
        };
        let diff = ra
            .iter()
            .zip(&rb)
            .map(|(x, y)| (x[c] - y[c]).abs())
            .fold(0.0, f64::max);
        if scale > 0.0 {
            out.push((name.to_string(), diff / scale));
        } else {
            assert_eq!(diff, 0.0, "column {full}");
            out.push((name.to_string(), 0.0));
        }
    }
    out
}

/// The observables without the wall-time column, as text (for bit-identical comparisons).
fn observables_bits(dir: &Path) -> Vec<Vec<u64>> {
    let (h, rows) = observables(dir);
    let wall = h.iter().position(|n| n.starts_with("step_wall_time"));
    rows.iter()
        .map(|r| {
            r.iter()
                .enumerate()
                .filter(|(c, _)| Some(*c) != wall)
                .map(|(_, v)| v.to_bits())
                .collect()
        })
        .collect()
}

fn frame_files(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir.join("frames"))
        .expect("frames/")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

fn scene_path(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(name)
}

/// `hemobim run scene --out dir` in this process's environment (one process: the serial path).
fn serial_run(scene: &Path, out: &Path) {
    let mut cmd = Command::new(binary());
    cmd.args(["run"])
        .arg(scene)
        .arg("--out")
        .arg(out)
        .env("RAYON_NUM_THREADS", "2");
    let r = run(cmd, "hemobim run (serial)");
    assert_eq!(
        r.code,
        Some(0),
        "stdout:\n{}\nstderr:\n{}",
        r.stdout,
        r.stderr
    );
}

/// Runs `scene` serially and on each rank count, and checks the observables (1e-12 relative per column),
/// the frame files and the checkpoint against the serial run.
fn compare_runs(scene: &Path, name: &str, ranks: &[usize]) -> Vec<PathBuf> {
    let dir = scratch(name);
    let serial = dir.join("serial");
    serial_run(scene, &serial);
    let mut outs = Vec::new();
    for &np in ranks {
        let out = dir.join(format!("np{np}"));
        let args = [
            "run",
            scene.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ];
        let r = mpirun(np, 1, &binary(), &args);
        assert_eq!(
            r.code,
            Some(0),
            "np {np}\nstdout:\n{}\nstderr:\n{}",
            r.stdout,
            r.stderr
        );
        assert_eq!(
            r.stdout.matches("hemobim run: ").count(),
            1,
            "one summary: {}",
            r.stdout
        );
        let by_column = observables_diff_by_column(&out, &serial);
        let (worst, e) = by_column
            .iter()
            .fold(("", 0.0), |w, (c, e)| if *e > w.1 { (c, *e) } else { w });
        println!(
            "{name}, np {np}: observables differ from the serial run by {e:e} (per column on its \
             natural scale; worst: {worst})"
        );
        assert!(e < 1e-12, "{name}, np {np}: {e:e}");
        assert_eq!(
            frame_files(&out),
            frame_files(&serial),
            "{name}, np {np}: frames"
        );
        assert!(out.join("checkpoint.hcp").exists() && out.join("scene.pvd").exists());
        outs.push(out);
    }
    outs
}

/// Ten steps of two RBCs of viscosity ratio 5 (GMRES at every evaluation) on 2 ranks against the serial
/// run, each observable on its natural scale (`observables_diff_by_column`), and again on 2 ranks for the
/// same bits. One rank is the serial path itself (`run_scene_on` with one rank does not distribute) and 1,
/// 2 and 4 ranks are covered by the bubble scene, so only 2 ranks run here, to keep the CI time down
/// (4 ranks passed as well when measured, session 4). Measured: 9.5e-12 relative to its own size for the elastic
/// energy at 2 ranks (the worst column on its own scale), under 1e-15 on the natural scales; an
/// ulp (8.9e-16 um) shift of one cell's initial position in a serial run gives the same spread (elastic
/// energy 2.1e-11, in-plane Taylor D of the tilted cell 1.2e-10 relative to their own sizes), so it is the
/// conditioning of these observables, not a rank-dependent difference.
#[test]
fn ten_steps_of_two_rbcs_match_the_serial_run_on_2_ranks() {
    let outs = compare_runs(
        &scene_path("tests/mpi_scenes/two_rbc.toml"),
        "two_rbc",
        &[2],
    );
    // The same rank and thread counts again: the same bits (observables and checkpoint).
    let again = outs[0].with_file_name("np2_again");
    let scene = scene_path("tests/mpi_scenes/two_rbc.toml");
    let args = [
        "run",
        scene.to_str().unwrap(),
        "--out",
        again.to_str().unwrap(),
    ];
    let r = mpirun(2, 1, &binary(), &args);
    assert_eq!(r.code, Some(0), "stderr:\n{}", r.stderr);
    assert_eq!(observables_bits(&again), observables_bits(&outs[0]));
    assert_eq!(
        std::fs::read(again.join("checkpoint.hcp")).unwrap(),
        std::fs::read(outs[0].join("checkpoint.hcp")).unwrap()
    );
}

#[test]
fn ten_steps_of_bubbles_and_a_wall_match_the_serial_run_on_1_2_4_ranks() {
    compare_runs(
        &scene_path("tests/mpi_scenes/bubble_wall.toml"),
        "bubble_wall",
        &[1, 2, 4],
    );
}

#[test]
fn margination_matches_the_serial_run_on_2_ranks() {
    // configs/margination.toml with its end time replaced by two steps (the full run is minutes; two keep
    // the CI time down, session 4, to pay for the two-RBC test).
    let text = std::fs::read_to_string(scene_path("configs/margination.toml")).unwrap();
    let short = text.replace(
        "t_end_s = 2.0e-4            # one drive period",
        "steps = 2",
    );
    assert_ne!(
        short, text,
        "the end time line of configs/margination.toml changed"
    );
    let dir = scratch("margination_scene");
    let scene = dir.join("margination_short.toml");
    std::fs::write(&scene, short).unwrap();
    compare_runs(&scene, "margination", &[2]);
}

/// The whole of `configs/margination.toml` (the acceptance item of issue 7: `mpirun -np 2 hemobim run
/// configs/margination.toml` writes the same observables as the serial run, to 1e-12 relative on the
/// natural scales of `observables_diff_by_column`). Minutes on 2 cores, so not in CI (which runs the
/// two-step version above): `cargo test --release --features mpi --test mpi_run -- --ignored
/// full_margination` with the environment of the MPI block of `.ci/run`. The figure it measured is in the
/// issue-7 notes and fmm/SCALING.md.
#[test]
#[ignore = "minutes: the full margination scene serially and on 2 ranks"]
fn full_margination_matches_the_serial_run_on_2_ranks() {
    compare_runs(
        &scene_path("configs/margination.toml"),
        "margination_full",
        &[2],
    );
}

#[test]
fn a_missing_scene_file_on_one_rank_stops_all_ranks_with_one_message() {
    let dir = scratch("missing");
    let good = scene_path("tests/mpi_scenes/two_rbc.toml");
    let out = dir.join("out");
    // MPMD: rank 0 gets the scene, rank 1 a file that does not exist.
    let mut cmd = Command::new("mpirun");
    cmd.args(["--bind-to", "none", "-np", "1"])
        .arg(binary())
        .args([
            "run",
            good.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .args([":", "-np", "1"])
        .arg(binary())
        .args([
            "run",
            "/nonexistent/scene.toml",
            "--out",
            out.to_str().unwrap(),
        ])
        .env("RAYON_NUM_THREADS", "1");
    let r = run(cmd, "mpirun (MPMD, missing scene on rank 1)");
    assert_eq!(r.code, Some(2), "stderr:\n{}", r.stderr);
    let lines = error_lines(&r.stderr, "error: ");
    assert_eq!(lines.len(), 1, "stderr:\n{}", r.stderr);
    assert!(
        lines[0].starts_with(
            "error: rank 1 of 2 failed: cannot read the scene file /nonexistent/scene.toml"
        ),
        "{}",
        lines[0]
    );
    assert!(!out.join("observables.csv").exists());
}
