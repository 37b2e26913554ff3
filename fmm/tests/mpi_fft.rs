//! Runs the example `mpi_fft_check` under `mpirun` with 1, 2 and 4 ranks (oversubscribed on a small
//! machine) and checks that the distributed FFT and the collectives match the single-node code, and that
//! a failing or panicking rank stops every rank with one message and no hang.
//!
//! Needs Open MPI (`apt-get install -y libopenmpi-dev openmpi-bin libclang-dev`) and feature `mpi`:
//! `cargo test -p hemobim-fmm --release --features mpi --test mpi_fft`. The test runs `cargo build` for
//! the example first (same profile), so it never runs a stale binary.

mod support;

use std::path::PathBuf;
use std::sync::OnceLock;
use std::time::Duration;

use support::mpirun::{Run, build_example, our_error_lines};

/// Generous bound on one mpirun: a run takes about a second here; a hang is what this guards against.
const TIMEOUT: Duration = Duration::from_secs(120);

/// The example binary, (re)built once per test run by cargo with the test's profile.
fn example() -> &'static PathBuf {
    static BIN: OnceLock<PathBuf> = OnceLock::new();
    BIN.get_or_init(|| build_example("hemobim-fmm", "mpi_fft_check"))
}

/// Runs `mpirun -np <np> --bind-to none mpi_fft_check <args>` (one thread per rank), failing on [`TIMEOUT`].
fn mpirun(np: usize, args: &[&str]) -> Run {
    support::mpirun::mpirun(example(), np, args, &[], TIMEOUT)
}

#[test]
fn distributed_fft_matches_single_node_on_1_2_4_ranks() {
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
        assert!(r.stdout.contains("collectives: ok"), "{}", r.stdout);
        assert!(r.stdout.contains("all checks passed"), "{}", r.stdout);
    }
}

#[test]
fn an_error_on_one_rank_stops_all_ranks_with_one_message() {
    let r = mpirun(4, &["--inject-error", "2"]);
    assert_eq!(r.code, Some(2), "stderr:\n{}", r.stderr);
    assert_eq!(
        our_error_lines(&r.stderr),
        [
            "error: rank 2 of 4 failed: length mismatch: `real` has 89 entries, this rank's part needs 90"
        ],
        "stderr:\n{}",
        r.stderr
    );
    assert!(!r.stdout.contains("all checks passed"), "{}", r.stdout);
}

#[test]
fn a_nan_on_one_rank_stops_all_ranks_with_one_message() {
    let r = mpirun(2, &["--inject-nan", "1"]);
    assert_eq!(r.code, Some(2), "stderr:\n{}", r.stderr);
    let lines = our_error_lines(&r.stderr);
    assert_eq!(lines.len(), 1, "stderr:\n{}", r.stderr);
    assert!(
        lines[0]
            .starts_with("error: rank 1 of 2 failed: `real` is not finite at global grid index"),
        "{}",
        lines[0]
    );
}

#[test]
fn a_panic_on_one_rank_aborts_all_ranks() {
    let r = mpirun(4, &["--inject-panic", "3"]);
    assert_ne!(r.code, Some(0), "stderr:\n{}", r.stderr);
    assert_eq!(
        r.stderr.matches("panicked; aborting all ranks").count(),
        1,
        "stderr:\n{}",
        r.stderr
    );
    assert!(
        r.stderr.contains("rank 3 of 4 panicked"),
        "stderr:\n{}",
        r.stderr
    );
    assert!(
        r.stderr.contains("injected panic on rank 3"),
        "stderr:\n{}",
        r.stderr
    );
}
