//! `hemobim run SCENE [--out DIR] [--resume CHECKPOINT | --start-from CHECKPOINT --start-scene OLD_SCENE]`:
//! simulates a scene (see [`crate::scene::run`]; mesh continuation in [`crate::scene::remesh`]).

use std::io::IsTerminal;
use std::path::PathBuf;

use clap::Args;

use super::{CliError, Result};
use crate::config::load_scene;
use crate::scene::run::{RunOptions, StartFrom, run_scene};

/// Arguments of `run`.
#[derive(Debug, Args)]
pub struct RunArgs {
    /// The scene file (TOML) with [time], [output] (or --out) and the physics of every object.
    pub scene: PathBuf,
    /// Output folder, overriding the scene's [output] folder (created if missing).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Continue from this checkpoint (a `checkpoint.hcp` written by an earlier run of the same scene).
    #[arg(long, value_name = "CHECKPOINT", conflicts_with = "start_from")]
    pub resume: Option<PathBuf>,
    /// Start a new run of this scene (fresh outputs, at the checkpoint's time) from a checkpoint of a run
    /// of --start-scene, whose objects are this scene's on other meshes: mesh continuation, for instance
    /// level 5 from a converged level-4 state. Material meshes of deformable objects only.
    #[arg(long, value_name = "CHECKPOINT", requires = "start_scene")]
    pub start_from: Option<PathBuf>,
    /// The scene of the run that wrote --start-from (its initial meshes are the reference meshes of that
    /// checkpoint).
    #[arg(long, value_name = "SCENE", requires = "start_from")]
    pub start_scene: Option<PathBuf>,
}

/// The [`StartFrom`] of `args`: the start scene loaded, `None` without --start-from.
fn start_from(args: &RunArgs) -> Result<Option<StartFrom>> {
    match (&args.start_from, &args.start_scene) {
        (Some(checkpoint), Some(scene)) => Ok(Some(StartFrom {
            checkpoint: checkpoint.clone(),
            scene: load_scene(scene)?,
        })),
        _ => Ok(None),
    }
}

/// Runs the scene of `args`; prints where the outputs are. Exit code 2 for a bad scene or checkpoint, 1 for
/// a failed run (after writing its last good state).
///
/// Started by an MPI launcher as several ranks (`mpirun -np N hemobim run scene.toml`): with feature `mpi`
/// the run is distributed ([`crate::scene::run::run_scene_on`], [`crate::parallel`]); rank 0 logs, draws
/// the progress bar, writes the outputs and prints the one error message if any rank fails. Without the
/// feature a multi-rank launch is refused.
pub fn run(args: &RunArgs) -> Result<()> {
    let ranks = launcher_ranks(|k| std::env::var(k).ok());
    #[cfg(feature = "mpi")]
    if ranks.is_some_and(|r| r > 1) {
        return distributed::run(args);
    }
    #[cfg(not(feature = "mpi"))]
    if let Some(ranks) = ranks
        && ranks > 1
    {
        return Err(CliError::BadArgument(format!(
            "hemobim run was started as {ranks} MPI ranks (mpirun -np {ranks}), but this hemobim was built \
             without MPI: every rank would run the whole scene and write the same output folder. Build with \
             `cargo build --release --features mpi` (needs libopenmpi-dev openmpi-bin libclang-dev) for the \
             distributed run, or run with one rank (threads: --threads N)"
        )));
    }
    #[cfg(feature = "mpi")]
    let _ = ranks;
    let scene = load_scene(&args.scene)?;
    let options = RunOptions {
        out: args.out.clone(),
        resume: args.resume.clone(),
        start_from: start_from(args)?,
        progress: std::io::stderr().is_terminal(),
    };
    report(run_scene(&scene, &options))
}

/// Prints the summary of a finished run, or turns its error into the command's error.
fn report(result: crate::scene::run::Result<crate::scene::run::RunSummary>) -> Result<()> {
    match result {
        Ok(s) => {
            println!(
                "hemobim run: {} steps to t = {:e} s, {} frames; outputs in {} (scene.pvd, observables.csv, \
                 checkpoint.hcp)",
                s.steps,
                s.time_s,
                s.frames,
                s.folder.display()
            );
            Ok(())
        }
        Err(e) if e.is_bad_input() => Err(CliError::BadArgument(e.to_string())),
        Err(e) => Err(CliError::RunFailed(e.to_string())),
    }
}

/// The distributed run (feature `mpi`).
#[cfg(feature = "mpi")]
mod distributed {
    use std::io::IsTerminal;

    use hemobim_fmm::comm::{Comm, MpiComm};

    use super::{CliError, Result, RunArgs, report};
    use crate::config::load_scene;
    use crate::parallel::agreed;
    use crate::scene::run::{RunOptions, run_scene_on};

    /// Initialises MPI, checks that every rank has the same scene file (rank 0's bytes broadcast and
    /// compared), runs the scene over the ranks, and lets rank 0 print the outcome. The other ranks exit
    /// with the same code without printing (every failure of the run is agreed by all ranks).
    pub(super) fn run(args: &RunArgs) -> Result<()> {
        let comm = MpiComm::init().map_err(|e| CliError::RunFailed(e.to_string()))?;
        let rank = comm.rank();
        let result = run_on(&comm, args);
        if rank == 0 {
            return result;
        }
        let code = match &result {
            Ok(()) => 0,
            Err(e) => e.exit_code(),
        };
        drop(comm);
        std::process::exit(i32::from(code));
    }

    fn run_on(comm: &MpiComm, args: &RunArgs) -> Result<()> {
        let bad = |e: crate::parallel::ParallelError| CliError::BadArgument(e.to_string());
        let text = std::fs::read(&args.scene)
            .map_err(|e| format!("cannot read the scene file {}: {e}", args.scene.display()));
        let mut mine = agreed(comm, text).map_err(bad)?;
        let mut root = mine.clone();
        comm.broadcast_bytes(0, &mut root)
            .map_err(|e| CliError::RunFailed(e.to_string()))?;
        let same = if root == mine {
            Ok(())
        } else {
            Err(format!(
                "the scene file {} differs from rank 0's: every rank must run the same scene",
                args.scene.display()
            ))
        };
        agreed(comm, same).map_err(bad)?;
        mine.clear();
        let scene = agreed(comm, load_scene(&args.scene)).map_err(bad)?;
        let options = RunOptions {
            out: args.out.clone(),
            resume: args.resume.clone(),
            start_from: agreed(comm, super::start_from(args).map_err(|e| e.to_string()))
                .map_err(bad)?,
            progress: comm.rank() == 0 && std::io::stderr().is_terminal(),
        };
        if comm.rank() == 0 {
            return report(run_scene_on(comm, &scene, &options));
        }
        // Logs, the summary and the error message on rank 0 only.
        let result =
            tracing::subscriber::with_default(tracing::subscriber::NoSubscriber::default(), || {
                run_scene_on(comm, &scene, &options)
            });
        match result {
            Ok(_) => Ok(()),
            Err(e) if e.is_bad_input() => Err(CliError::BadArgument(e.to_string())),
            Err(e) => Err(CliError::RunFailed(e.to_string())),
        }
    }
}

/// The number of processes an MPI launcher started, from the environment variables that Open MPI
/// (`OMPI_COMM_WORLD_SIZE`), MPICH/Hydra and Intel MPI (`PMI_SIZE`) and Slurm's `srun` (`SLURM_NTASKS`
/// together with `PMI_RANK`, only when a PMI rank is set, so that a plain batch job is not mistaken for a
/// launch) export to every rank; `None` when none is set or it is not a number.
pub fn launcher_ranks(var: impl Fn(&str) -> Option<String>) -> Option<usize> {
    let parse = |k: &str| var(k).and_then(|v| v.trim().parse::<usize>().ok());
    parse("OMPI_COMM_WORLD_SIZE")
        .or_else(|| parse("PMI_SIZE"))
        .or_else(|| {
            if var("PMI_RANK").is_some() {
                parse("SLURM_NTASKS")
            } else {
                None
            }
        })
}

#[cfg(test)]
mod tests {
    use super::launcher_ranks;

    #[test]
    fn detects_launchers_and_ignores_plain_environments() {
        let env = |pairs: &'static [(&'static str, &'static str)]| {
            move |k: &str| {
                pairs
                    .iter()
                    .find(|(n, _)| *n == k)
                    .map(|(_, v)| (*v).to_string())
            }
        };
        assert_eq!(
            launcher_ranks(env(&[("OMPI_COMM_WORLD_SIZE", "2")])),
            Some(2)
        );
        assert_eq!(launcher_ranks(env(&[("PMI_SIZE", "4")])), Some(4));
        assert_eq!(launcher_ranks(env(&[("SLURM_NTASKS", "8")])), None);
        assert_eq!(
            launcher_ranks(env(&[("SLURM_NTASKS", "8"), ("PMI_RANK", "0")])),
            Some(8)
        );
        assert_eq!(launcher_ranks(env(&[("OMPI_COMM_WORLD_SIZE", "x")])), None);
        assert_eq!(launcher_ranks(env(&[])), None);
    }
}
