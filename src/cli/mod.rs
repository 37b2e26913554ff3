//! The command-line interface: `hemobim check`, `hemobim mesh`, `hemobim ewald`, `hemobim bench ewald`
//! and the global flags.
//!
//! Exit codes: 0 success, 2 bad input (an invalid scene, input file or flag; also clap's usage errors),
//! 1 an internal failure (including an output that cannot be written). Results go to standard output,
//! logs (`tracing`, level set by `-v`/`-q` or `RUST_LOG`) to standard error.

pub mod bench;
pub mod check;
pub mod error;
pub mod ewald;
pub mod mesh_cmd;
pub mod render;
pub mod run;
pub mod validate;

use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;

use clap::{ArgAction, Args, Parser, Subcommand};

pub use error::{CliError, EXIT_BAD_INPUT, EXIT_FAILURE, EXIT_OK, Result};

/// Boundary integral simulation of blood cells, capsules, vesicles, drops and microbubbles in Stokes flow.
#[derive(Debug, Parser)]
#[command(name = "hemobim", version, about, long_about = None)]
#[command(after_help = "Exit codes: 0 success, 2 bad input, 1 internal failure.")]
pub struct Cli {
    /// Number of worker threads (rayon's global pool); default: one per core, or RAYON_NUM_THREADS.
    #[arg(long, global = true, value_name = "N")]
    pub threads: Option<usize>,
    /// More log output on standard error (-v debug, -vv trace).
    #[arg(short, long, global = true, action = ArgAction::Count, conflicts_with = "quiet")]
    pub verbose: u8,
    /// Less log output (-q warnings only, -qq errors only).
    #[arg(short, long, global = true, action = ArgAction::Count)]
    pub quiet: u8,
    /// The command.
    #[command(subcommand)]
    pub command: Command,
}

/// The commands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Validate a scene file and print what it contains and what would be computed.
    Check(SceneArgs),
    /// Write a scene's initial meshes as VTK PolyData (.vtp) with a ParaView collection (.pvd), and print
    /// mesh quality figures.
    Mesh(MeshArgs),
    /// Evaluate a periodic Stokeslet or stresslet sum for points from a CSV file by spectral Ewald, to a
    /// tolerance (CSV out: x,y,z,ux,uy,uz; no 1/(8 pi mu) prefactor; r = x_target - x_source).
    Ewald(ewald::EwaldArgs),
    /// Benchmarks: `hemobim bench ewald` times the fast layer and prints a table (and CSV with --csv).
    Bench {
        /// What to benchmark.
        #[command(subcommand)]
        what: bench::BenchCommand,
    },
    /// Simulate a scene: frames (.vtp + scene.pvd), observables.csv and checkpoints in the output folder.
    Run(run::RunArgs),
    /// Draw one frame of a run's output (.pvd and its .vtp files) as an SVG picture, coloured by a field.
    Render(render::RenderArgs),
    /// Run validation cases against published values and write validation/REPORT.md with plots.
    Validate(validate::ValidateArgs),
}

/// Arguments of `check`.
#[derive(Debug, Args)]
pub struct SceneArgs {
    /// The scene file (TOML).
    pub scene: PathBuf,
}

/// Arguments of `mesh`.
#[derive(Debug, Args)]
pub struct MeshArgs {
    /// The scene file (TOML).
    pub scene: PathBuf,
    /// Output folder (created if missing); receives one .vtp per object and wall and scene.pvd.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Write the .vtp data arrays as inline base64 binary (exact, about half the size) instead of ASCII.
    #[arg(long)]
    pub binary: bool,
}

/// The `tracing` level for the `-v`/`-q` counts: info by default.
fn log_level(verbose: u8, quiet: u8) -> tracing::Level {
    match (verbose, quiet) {
        (0, 0) => tracing::Level::INFO,
        (1, _) => tracing::Level::DEBUG,
        (v, _) if v >= 2 => tracing::Level::TRACE,
        (_, 1) => tracing::Level::WARN,
        _ => tracing::Level::ERROR,
    }
}

fn init_logging(verbose: u8, quiet: u8) {
    let level = log_level(verbose, quiet);
    let filter = if verbose == 0 && quiet == 0 {
        tracing_subscriber::EnvFilter::try_from_default_env()
            .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new(level.as_str()))
    } else {
        tracing_subscriber::EnvFilter::new(level.as_str())
    };
    // A second initialisation (only possible when `run` is called twice in one process) keeps the first.
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_ansi(std::io::stderr().is_terminal())
        .with_target(false)
        .try_init();
}

fn init_threads(threads: Option<usize>) -> Result<()> {
    let Some(n) = threads else {
        return Ok(());
    };
    if n == 0 {
        return Err(CliError::BadArgument(
            "--threads = 0: the number of threads must be at least 1".into(),
        ));
    }
    rayon::ThreadPoolBuilder::new()
        .num_threads(n)
        .build_global()
        .map_err(|e| CliError::Internal(format!("cannot start {n} threads: {e}")))?;
    tracing::debug!(threads = n, "rayon global pool");
    Ok(())
}

/// Runs a parsed command line.
pub fn run(cli: Cli) -> Result<()> {
    init_logging(cli.verbose, cli.quiet);
    init_threads(cli.threads)?;
    match cli.command {
        Command::Check(args) => check::run(&args),
        Command::Mesh(args) => mesh_cmd::run(&args),
        Command::Ewald(args) => ewald::run(&args),
        Command::Bench { what } => bench::run_bench(&what),
        Command::Run(args) => run::run(&args),
        Command::Render(args) => render::run(&args),
        Command::Validate(args) => validate::run(&args),
    }
}

/// The program: parses the command line, runs it, prints an error and returns the exit code (0 ok,
/// 2 bad input, 1 internal failure; a panic is caught and reported as an internal failure).
pub fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            // --help and --version print to stdout and succeed; usage errors exit with 2.
            let _ = e.print();
            return ExitCode::from(if e.use_stderr() {
                EXIT_BAD_INPUT
            } else {
                EXIT_OK
            });
        }
    };
    match std::panic::catch_unwind(|| run(cli)) {
        Ok(Ok(())) => ExitCode::from(EXIT_OK),
        Ok(Err(e)) => {
            eprintln!("error: {e}");
            ExitCode::from(e.exit_code())
        }
        Err(_) => {
            eprintln!(
                "error: internal failure (a panic, reported above); please report it as a bug"
            );
            ExitCode::from(EXIT_FAILURE)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::{Cli, log_level};
    use clap::CommandFactory;

    #[test]
    fn clap_definition_is_consistent() {
        Cli::command().debug_assert();
    }

    #[test]
    fn verbosity_maps_to_levels() {
        use tracing::Level;
        assert_eq!(log_level(0, 0), Level::INFO);
        assert_eq!(log_level(1, 0), Level::DEBUG);
        assert_eq!(log_level(3, 0), Level::TRACE);
        assert_eq!(log_level(0, 1), Level::WARN);
        assert_eq!(log_level(0, 2), Level::ERROR);
    }
}
