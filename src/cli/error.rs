//! Errors of the command-line program and their exit codes: 2 for bad input (a scene, a CSV file, a
//! flag value), 1 for a failure of hemobim itself or of the system (an output that cannot be written).

use std::path::PathBuf;

use crate::config::ConfigError;
use crate::io::csv::CsvError;

/// Exit code for success.
pub const EXIT_OK: u8 = 0;
/// Exit code for an internal failure (a bug, or an output that cannot be written).
pub const EXIT_FAILURE: u8 = 1;
/// Exit code for bad input: a scene, an input file or a flag value.
pub const EXIT_BAD_INPUT: u8 = 2;

/// What a command can fail with.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    /// The scene file is invalid.
    #[error("{0}")]
    Scene(#[from] ConfigError),
    /// An input CSV file is invalid.
    #[error("{0}")]
    InputFile(CsvError),
    /// A command-line value is invalid (named in the message).
    #[error("{0}")]
    BadArgument(String),
    /// An output file or folder cannot be written.
    #[error("cannot write {}: {source}", path.display())]
    Output {
        /// The file or folder.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// A failure inside hemobim.
    #[error("internal error: {0}")]
    Internal(String),
    /// A simulation stopped on a failure (NaN, inversion, intersection, solver); the diagnostic.
    #[error("run failed: {0}")]
    RunFailed(String),
}

impl CliError {
    /// The process exit code for this error.
    pub fn exit_code(&self) -> u8 {
        match self {
            CliError::Scene(_) | CliError::InputFile(_) | CliError::BadArgument(_) => {
                EXIT_BAD_INPUT
            }
            CliError::Output { .. } | CliError::Internal(_) | CliError::RunFailed(_) => {
                EXIT_FAILURE
            }
        }
    }
}

impl From<CsvError> for CliError {
    fn from(e: CsvError) -> Self {
        match e {
            CsvError::Write { path, source } => CliError::Output { path, source },
            other => CliError::InputFile(other),
        }
    }
}

/// Result alias of the CLI.
pub type Result<T> = std::result::Result<T, CliError>;
