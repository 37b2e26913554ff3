//! `hemobim run SCENE [--out DIR] [--resume CHECKPOINT]`: simulates a scene (see [`crate::scene::run`]).

use std::io::IsTerminal;
use std::path::PathBuf;

use clap::Args;

use super::{CliError, Result};
use crate::config::load_scene;
use crate::scene::run::{RunOptions, run_scene};

/// Arguments of `run`.
#[derive(Debug, Args)]
pub struct RunArgs {
    /// The scene file (TOML) with [time], [output] (or --out) and the physics of every object.
    pub scene: PathBuf,
    /// Output folder, overriding the scene's [output] folder (created if missing).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Continue from this checkpoint (a `checkpoint.hcp` written by an earlier run of the same scene).
    #[arg(long, value_name = "CHECKPOINT")]
    pub resume: Option<PathBuf>,
}

/// Runs the scene of `args`; prints where the outputs are. Exit code 2 for a bad scene or checkpoint, 1 for
/// a failed run (after writing its last good state).
pub fn run(args: &RunArgs) -> Result<()> {
    if let Some(ranks) = launcher_ranks(|k| std::env::var(k).ok())
        && ranks > 1
    {
        return Err(CliError::BadArgument(format!(
            "hemobim run was started as {ranks} MPI ranks (mpirun -np {ranks}), but the distributed solver \
             is not implemented yet: every rank would run the whole scene and write the same output folder. \
             Run with one rank (threads: --threads N); the distributed spectral Ewald sum exists in \
             hemobim-fmm (feature mpi), the distributed run does not"
        )));
    }
    let scene = load_scene(&args.scene)?;
    let options = RunOptions {
        out: args.out.clone(),
        resume: args.resume.clone(),
        progress: std::io::stderr().is_terminal(),
    };
    match run_scene(&scene, &options) {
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
