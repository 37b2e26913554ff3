//! Runs the example `mpi_ewald_check` under `mpirun` with 1, 2 and 4 ranks (oversubscribed on a small
//! machine) and checks that the distributed spectral Ewald sum matches the single-node plan to 1e-12
//! relative (Stokeslet and stresslet, cube and 1 x 2 x 3 box, N = 2e4 random points, separate targets,
//! and slabs thinner than their ghost layers), that it is bit-identical for the same rank and thread counts, and that a NaN or a bad length
//! on one rank stops every rank with one message and no hang.
//!
//! Needs Open MPI (`apt-get install -y libopenmpi-dev openmpi-bin libclang-dev`) and feature `mpi`:
//! `cargo test -p hemobim-fmm --release --features mpi --test mpi_ewald`. The test runs `cargo build` for
//! the example first (same profile), so it never runs a stale binary.

use std::io::Read;
use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

/// Generous bound on one mpirun: a run takes seconds on a quiet machine and has taken up to two minutes
/// here under a load average of 20 on 2 cores; a hang is what this guards against.
const TIMEOUT: Duration = Duration::from_secs(600);

/// The example binary, next to this test's `deps/` directory, (re)built once per test run by cargo with
/// the same profile (a no-op when it is up to date, and never a stale binary).
fn example() -> &'static PathBuf {
    static BIN: OnceLock<PathBuf> = OnceLock::new();
    BIN.get_or_init(|| {
        let exe = std::env::current_exe().expect("test executable path");
        let profile_dir = exe
            .parent()
            .and_then(|d| d.parent())
            .expect("target/<profile>/deps/<test>");
        let bin = profile_dir.join("examples").join("mpi_ewald_check");
        {
            let release = profile_dir.file_name().is_some_and(|n| n == "release");
            let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
            let mut cmd = Command::new(cargo);
            cmd.args([
                "build",
                "-p",
                "hemobim-fmm",
                "--features",
                "mpi",
                "--example",
                "mpi_ewald_check",
            ]);
            if release {
                cmd.arg("--release");
            }
            let st = cmd.status().expect("run cargo to build the example");
            assert!(st.success(), "building example mpi_ewald_check failed");
        }
        bin
    })
}

struct Run {
    code: Option<i32>,
    stdout: String,
    stderr: String,
}

/// Runs `mpirun -np <np> --bind-to none mpi_ewald_check <args>` with the environment that root and
/// oversubscription need, and fails the test if it does not finish within [`TIMEOUT`].
fn mpirun(np: usize, args: &[&str]) -> Run {
    let mut child = Command::new("mpirun")
        .args(["--bind-to", "none", "-np", &np.to_string()])
        .arg(example())
        .args(args)
        .env("OMPI_ALLOW_RUN_AS_ROOT", "1")
        .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
        .env("OMPI_MCA_rmaps_base_oversubscribe", "1")
        .env("RAYON_NUM_THREADS", "1")
        .env("RUST_BACKTRACE", "0")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("mpirun is installed (openmpi-bin)");
    let mut out = child.stdout.take().expect("piped stdout");
    let mut err = child.stderr.take().expect("piped stderr");
    let t_out = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = out.read_to_string(&mut s);
        s
    });
    let t_err = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = err.read_to_string(&mut s);
        s
    });
    let start = Instant::now();
    let status = loop {
        if let Some(st) = child.try_wait().expect("wait for mpirun") {
            break st;
        }
        if start.elapsed() > TIMEOUT {
            // SIGTERM lets mpirun take its ranks down; SIGKILL if it does not.
            let _ = Command::new("kill")
                .args(["-TERM", &child.id().to_string()])
                .status();
            std::thread::sleep(Duration::from_secs(5));
            let _ = child.kill();
            let _ = child.wait();
            panic!("mpirun -np {np} {args:?} did not finish within {TIMEOUT:?}: a rank hangs");
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    Run {
        code: status.code(),
        stdout: t_out.join().expect("stdout reader"),
        stderr: t_err.join().expect("stderr reader"),
    }
}

#[test]
fn distributed_ewald_matches_single_node_on_1_2_4_ranks() {
    let mut hashes = Vec::new();
    for np in [1, 2, 4] {
        let r = mpirun(np, &[]);
        assert_eq!(
            r.code,
            Some(0),
            "np {np}\nstdout:\n{}\nstderr:\n{}",
            r.stdout,
            r.stderr
        );
        assert!(r.stdout.contains(&format!("{np} ranks")), "{}", r.stdout);
        assert!(r.stdout.contains("all checks passed"), "{}", r.stdout);
        assert_eq!(r.stdout.matches("rel diff").count(), 6, "{}", r.stdout);
        hashes.push(hash_lines(&r.stdout));
    }
    // The same rank count again gives the same bits (a separate process, same thread count).
    let r = mpirun(2, &[]);
    assert_eq!(r.code, Some(0), "stderr:\n{}", r.stderr);
    assert_eq!(hash_lines(&r.stdout), hashes[1], "{}", r.stdout);
}

/// The hash printed for each case, in case order.
fn hash_lines(stdout: &str) -> Vec<String> {
    stdout
        .lines()
        .filter_map(|l| l.split("hash ").nth(1))
        .map(|h| h.split_whitespace().next().unwrap_or("").to_string())
        .collect()
}

/// The one line our program prints for an agreed failure; mpirun's own banner follows it.
fn our_error_lines(stderr: &str) -> Vec<&str> {
    stderr
        .lines()
        .filter(|l| l.starts_with("error: "))
        .collect()
}

#[test]
fn a_nan_in_one_ranks_forces_stops_all_ranks_with_one_message() {
    let r = mpirun(4, &["--n", "2000", "--inject-nan", "2"]);
    assert_eq!(r.code, Some(2), "stderr:\n{}", r.stderr);
    let lines = our_error_lines(&r.stderr);
    assert_eq!(lines.len(), 1, "stderr:\n{}", r.stderr);
    assert!(
        lines[0].starts_with("error: rank 2 of 4 failed: `forces` is not finite at point "),
        "{}",
        lines[0]
    );
    assert!(!r.stdout.contains("all checks passed"), "{}", r.stdout);
}

#[test]
fn a_bad_length_on_one_rank_stops_all_ranks_with_one_message() {
    let r = mpirun(2, &["--n", "2000", "--inject-error", "1"]);
    assert_eq!(r.code, Some(2), "stderr:\n{}", r.stderr);
    let lines = our_error_lines(&r.stderr);
    assert_eq!(lines.len(), 1, "stderr:\n{}", r.stderr);
    assert!(
        lines[0].starts_with("error: rank 1 of 2 failed: length mismatch: `forces` has "),
        "{}",
        lines[0]
    );
}
