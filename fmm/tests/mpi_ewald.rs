//! Runs the example `mpi_ewald_check` under `mpirun` with 1, 2 and 4 ranks (oversubscribed on a small
//! machine) and checks that the distributed spectral Ewald sum matches the single-node plan to 1e-12
//! relative (Stokeslet and stresslet, cube and 1 x 2 x 3 box, N = 2e4 random points, separate targets,
//! and slabs thinner than their ghost layers), that its real-space and k-space parts add up to the whole
//! and the k-space part matches the single-node one, that it is bit-identical for the same rank and thread counts, and that a NaN or a bad length
//! on one rank stops every rank with one message and no hang.
//!
//! Needs Open MPI (`apt-get install -y libopenmpi-dev openmpi-bin libclang-dev`) and feature `mpi`:
//! `cargo test -p hemobim-fmm --release --features mpi --test mpi_ewald`. The test runs `cargo build` for
//! the example first (same profile), so it never runs a stale binary.

mod support;

use std::path::PathBuf;
use std::sync::OnceLock;
use std::time::Duration;

use support::mpirun::{Run, build_example, our_error_lines};

/// Generous bound on one mpirun: a run takes seconds on a quiet machine and has taken up to two minutes
/// here under a load average of 20 on 2 cores; a hang is what this guards against.
const TIMEOUT: Duration = Duration::from_secs(600);

/// The example binary, (re)built once per test run by cargo with the test's profile.
fn example() -> &'static PathBuf {
    static BIN: OnceLock<PathBuf> = OnceLock::new();
    BIN.get_or_init(|| build_example("hemobim-fmm", "mpi_ewald_check"))
}

/// Runs `mpirun -np <np> --bind-to none mpi_ewald_check <args>` (one thread per rank), failing on [`TIMEOUT`].
fn mpirun(np: usize, args: &[&str]) -> Run {
    support::mpirun::mpirun(example(), np, args, &[], TIMEOUT)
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
        // Real + Fourier == Total and the Fourier part against the single-node plan (2 cases)
        assert_eq!(r.stdout.matches(" parts: ").count(), 2, "{}", r.stdout);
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
