//! Shared harness for the tests that run a program under `mpirun` (fmm/tests/mpi_*.rs and the hemobim
//! crate's tests/mpi_*.rs, which include this file with `#[path]`).
//!
//! [`build_example`] builds an example with feature `mpi` in the test's own profile, so a test never runs a
//! stale binary; [`mpirun`] runs it with the environment that root and oversubscription need and fails the
//! test if it does not finish in time (a hang is what the timeout guards against).

use std::io::Read;
use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// The outcome of one `mpirun`.
pub struct Run {
    /// mpirun's exit code (`None` if it was killed by a signal).
    pub code: Option<i32>,
    /// Everything the ranks printed on stdout.
    pub stdout: String,
    /// Everything the ranks and mpirun printed on stderr.
    pub stderr: String,
}

/// The profile directory (`target/<profile>`) of the running test executable.
fn profile_dir() -> PathBuf {
    let exe = std::env::current_exe().expect("test executable path");
    exe.parent()
        .and_then(|d| d.parent())
        .expect("target/<profile>/deps/<test>")
        .to_path_buf()
}

/// Builds example `name` of package `package` with feature `mpi` in the test's profile (a no-op when it is
/// up to date) and returns the path of its binary.
pub fn build_example(package: &str, name: &str) -> PathBuf {
    let dir = profile_dir();
    let release = dir.file_name().is_some_and(|n| n == "release");
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let mut cmd = Command::new(cargo);
    cmd.args([
        "build",
        "-p",
        package,
        "--features",
        "mpi",
        "--example",
        name,
    ]);
    if release {
        cmd.arg("--release");
    }
    let st = cmd.status().expect("run cargo to build the example");
    assert!(st.success(), "building example {name} failed");
    dir.join("examples").join(name)
}

/// Runs `mpirun --bind-to none -np <np> <program> <args>` with one rayon thread per rank and the
/// environment that root and oversubscription need (Open MPI), and extra environment `env`. Fails the test
/// if it does not finish within `timeout`: mpirun gets SIGTERM (so it takes its ranks down), then SIGKILL.
pub fn mpirun(
    program: &std::path::Path,
    np: usize,
    args: &[&str],
    env: &[(&str, &str)],
    timeout: Duration,
) -> Run {
    let mut cmd = Command::new("mpirun");
    cmd.args(["--bind-to", "none", "-np", &np.to_string()])
        .arg(program)
        .args(args)
        .env("RAYON_NUM_THREADS", "1");
    for (k, v) in env {
        cmd.env(k, v);
    }
    run_to_end(cmd, &format!("mpirun -np {np} {args:?}"), timeout)
}

/// Runs `cmd` to its end with the environment that root and oversubscription need (Open MPI) and
/// collects its output. Fails the test if it does not finish within `timeout` (`what` names it in the
/// message): the process gets SIGTERM (mpirun takes its ranks down with it), then SIGKILL.
pub fn run_to_end(mut cmd: Command, what: &str, timeout: Duration) -> Run {
    let mut child = cmd
        .env("OMPI_ALLOW_RUN_AS_ROOT", "1")
        .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
        .env("OMPI_MCA_rmaps_base_oversubscribe", "1")
        .env("RUST_BACKTRACE", "0")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn (mpirun is installed: openmpi-bin)");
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
        if let Some(st) = child.try_wait().expect("wait") {
            break st;
        }
        if start.elapsed() > timeout {
            let _ = Command::new("kill")
                .args(["-TERM", &child.id().to_string()])
                .status();
            std::thread::sleep(Duration::from_secs(5));
            let _ = child.kill();
            let _ = child.wait();
            panic!("{what} did not finish within {timeout:?}: a rank hangs");
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    Run {
        code: status.code(),
        stdout: t_out.join().expect("stdout reader"),
        stderr: t_err.join().expect("stderr reader"),
    }
}

/// The lines our programs print for an agreed failure (`error: ...`); mpirun's own banner follows them.
#[allow(dead_code)]
pub fn our_error_lines(stderr: &str) -> Vec<&str> {
    stderr
        .lines()
        .filter(|l| l.starts_with("error: "))
        .collect()
}
