//! Errors of `hemobim validate`.

use std::path::PathBuf;

/// What validation can fail with.
#[derive(Debug, thiserror::Error)]
pub enum ValidateError {
    /// A validation input file (case registry, reference data, case scene) cannot be read.
    #[error("cannot read {}: {source}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// A validation input file is not valid TOML or does not fit its schema.
    #[error("{}: {message}", path.display())]
    Parse {
        /// The file.
        path: PathBuf,
        /// What is wrong, with the field.
        message: String,
    },
    /// A value in the registry, the reference data or the command line is not allowed.
    #[error("{field} = {value}: {allowed}")]
    BadValue {
        /// The field or parameter.
        field: String,
        /// The value given.
        value: String,
        /// What is allowed.
        allowed: String,
    },
    /// The case scene is invalid.
    #[error("case {case}: {source}")]
    Scene {
        /// The case.
        case: String,
        /// The scene error.
        source: Box<crate::config::ConfigError>,
    },
    /// A case's simulation failed.
    #[error("case {case}: {source}")]
    Run {
        /// The case.
        case: String,
        /// The run error.
        source: Box<crate::scene::run::RunError>,
    },
    /// The stable-step map failed (a force law, the solver or a step outside the search).
    #[error("stable-step map, {what}: {message}")]
    StabilityMap {
        /// The law, integrator and level.
        what: String,
        /// The diagnostic.
        message: String,
    },
    /// A run's observables file is missing a column or is unreadable.
    #[error("{}: {message}", path.display())]
    Observables {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// An output (report, plot, run folder) cannot be written.
    #[error("cannot write {}: {source}", path.display())]
    Write {
        /// The file or folder.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
}

impl ValidateError {
    /// Whether the error is bad input (exit code 2) rather than a failure (exit code 1).
    pub fn is_bad_input(&self) -> bool {
        matches!(
            self,
            ValidateError::Parse { .. }
                | ValidateError::BadValue { .. }
                | ValidateError::Scene { .. }
        ) || matches!(self, ValidateError::Run { source, .. } if source.is_bad_input())
    }
}

/// Result alias of the validation module.
pub type Result<T> = std::result::Result<T, ValidateError>;
