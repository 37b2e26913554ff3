//! Errors of the fast layer: bad input is refused with the parameter, its value and what is allowed.

use thiserror::Error;

/// An error of `hemobim-fmm`.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum FmmError {
    /// A scalar parameter is out of its allowed range.
    #[error("invalid parameter `{name}` = {value}: {allowed}")]
    InvalidParameter {
        /// The parameter's name.
        name: &'static str,
        /// Its value as given.
        value: String,
        /// What is allowed.
        allowed: String,
    },
    /// Two arrays that must have the same length do not.
    #[error("length mismatch: `{name}` has {got} entries, expected {expected}")]
    LengthMismatch {
        /// The array's name.
        name: &'static str,
        /// Its length.
        got: usize,
        /// The required length.
        expected: usize,
    },
    /// An input array holds a NaN or infinite value.
    #[error("`{name}`[{index}] is not finite: {value:?}")]
    NonFinite {
        /// The array's name.
        name: &'static str,
        /// The entry.
        index: usize,
        /// Its value.
        value: [f64; 3],
    },
    /// A feature that this build or this kernel does not provide.
    #[error("not supported: {0}")]
    Unsupported(String),
}

/// Result alias of `hemobim-fmm`.
pub type Result<T> = std::result::Result<T, FmmError>;

/// Checks that every point of `a` is finite.
pub(crate) fn check_finite(name: &'static str, a: &[[f64; 3]]) -> Result<()> {
    match a.iter().position(|p| !p.iter().all(|v| v.is_finite())) {
        Some(index) => Err(FmmError::NonFinite {
            name,
            index,
            value: a[index],
        }),
        None => Ok(()),
    }
}

/// Checks that `a` has `expected` entries.
pub(crate) fn check_len<T>(name: &'static str, a: &[T], expected: usize) -> Result<()> {
    if a.len() == expected {
        Ok(())
    } else {
        Err(FmmError::LengthMismatch {
            name,
            got: a.len(),
            expected,
        })
    }
}
