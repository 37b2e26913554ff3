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
