//! Errors of the scene configuration. Every message names the path of the field in the scene file (for
//! example `objects[2].mesh.level`), the value given and what is allowed.

use std::fmt::Display;
use std::path::PathBuf;

use crate::mesh::MeshError;

/// Everything that can be wrong with a scene file.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The scene file cannot be read.
    #[error("cannot read scene file {}: {source}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The file is not valid TOML.
    #[error("{origin}:{line}:{column}: not valid TOML: {message}")]
    Syntax {
        /// The file name (or `<string>`).
        origin: String,
        /// 1-based line of the error.
        line: usize,
        /// 1-based column of the error.
        column: usize,
        /// What the TOML parser found wrong.
        message: String,
    },
    /// A field has the wrong type, is unknown, or is missing (found while reading the TOML into the schema).
    #[error("{field}: {message}{}", location_suffix(.origin, .location))]
    Schema {
        /// Path of the field, `objects[0].shape.radius`.
        field: String,
        /// What is wrong and what is allowed.
        message: String,
        /// File name the location refers to.
        origin: String,
        /// 1-based line and column, when known.
        location: Option<(usize, usize)>,
    },
    /// A field has a value outside what is allowed.
    #[error("{field} = {value}: {allowed}")]
    Invalid {
        /// Path of the field.
        field: String,
        /// The value given, formatted.
        value: String,
        /// What is allowed.
        allowed: String,
    },
    /// A field is missing where the given combination needs it, or two fields conflict.
    #[error("{field}: {message}")]
    Conflict {
        /// Path of the field (or the item, `objects[1]`).
        field: String,
        /// What is wrong and what is allowed.
        message: String,
    },
    /// The field asks for something that hemobim does not implement yet.
    #[error("{field}: {what}: not yet implemented; {hint}")]
    NotImplemented {
        /// Path of the field.
        field: String,
        /// What was asked for.
        what: String,
        /// What to do instead.
        hint: String,
    },
    /// The mesh of an object or wall cannot be built or fails its checks.
    #[error("{field}: {source}")]
    Mesh {
        /// Path of the item whose mesh failed (`objects[1].shape.file`).
        field: String,
        /// The mesh error.
        source: MeshError,
    },
}

/// Result alias of the config module.
pub type Result<T> = std::result::Result<T, ConfigError>;

fn location_suffix(origin: &str, location: &Option<(usize, usize)>) -> String {
    match location {
        Some((line, column)) => format!(" (at {origin}:{line}:{column})"),
        None => String::new(),
    }
}

/// A number as written in messages: Rust's shortest form (`-3`, `3.91`), or scientific notation when
/// that is long (`1e200`, `1.5e-9`).
pub fn num(x: f64) -> String {
    let plain = x.to_string();
    if plain.len() > 12 {
        format!("{x:e}")
    } else {
        plain
    }
}

impl ConfigError {
    /// Shorthand for [`ConfigError::Invalid`].
    pub fn invalid(
        field: impl Into<String>,
        value: impl Display,
        allowed: impl Into<String>,
    ) -> Self {
        ConfigError::Invalid {
            field: field.into(),
            value: value.to_string(),
            allowed: allowed.into(),
        }
    }

    /// Shorthand for [`ConfigError::Conflict`].
    pub fn conflict(field: impl Into<String>, message: impl Into<String>) -> Self {
        ConfigError::Conflict {
            field: field.into(),
            message: message.into(),
        }
    }

    /// Shorthand for [`ConfigError::NotImplemented`].
    pub fn not_implemented(
        field: impl Into<String>,
        what: impl Into<String>,
        hint: impl Into<String>,
    ) -> Self {
        ConfigError::NotImplemented {
            field: field.into(),
            what: what.into(),
            hint: hint.into(),
        }
    }
}
