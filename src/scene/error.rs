//! Errors of the scene runtime (stability limits, failure checks, observables, volume drives). Each message
//! names the parameter, object, vertex or face, the value found, the time where it applies and what is
//! allowed. Time integration has its own generic error, [`crate::scene::integrate::IntegrateError`].

use crate::scene::state::Component;

/// Everything the scene runtime can refuse or detect.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    /// A parameter is out of range.
    #[error("invalid parameter `{name}` = {value}: {allowed}")]
    InvalidParameter {
        /// Parameter name, as the scene schema spells it where there is one.
        name: &'static str,
        /// The value given.
        value: f64,
        /// What is allowed.
        allowed: String,
    },
    /// Two inputs that must agree in size do not.
    #[error("`{name}` has {got} entries, but {expected} are needed ({what})")]
    LengthMismatch {
        /// The input's name.
        name: &'static str,
        /// Its length.
        got: usize,
        /// The length needed.
        expected: usize,
        /// What sets the needed length.
        what: &'static str,
    },
    /// A bubble drive oscillates faster than the time step can follow.
    #[error(
        "bubble drive: the period 1/frequency = {period:e} (frequency = {frequency:e}) is shorter than the time \
         step dt = {dt:e}; lower `dt`/`dt_max` below the period or lower `frequency`"
    )]
    PeriodShorterThanStep {
        /// The drive frequency.
        frequency: f64,
        /// Its period.
        period: f64,
        /// The time step.
        dt: f64,
    },
    /// A state component is NaN or infinite.
    #[error("at t = {time} the {what} is not finite at {component}")]
    NonFinite {
        /// Time.
        time: f64,
        /// `"position"` or `"velocity"`.
        what: &'static str,
        /// Where.
        component: Component,
    },
    /// A triangle's normal turned against its previous or reference direction.
    #[error(
        "at t = {time}, object {object}, face {face} {vertices:?} is inverted: its normal makes cos = {cos:.3} with \
         the {against} normal (needs > {min_cos})"
    )]
    InvertedFace {
        /// Time.
        time: f64,
        /// Object index.
        object: usize,
        /// Face index within the object.
        face: usize,
        /// Its vertices.
        vertices: [usize; 3],
        /// Cosine between the new and the compared unit normal.
        cos: f64,
        /// `"previous step's"` or `"reference"`.
        against: &'static str,
        /// The smallest cosine allowed.
        min_cos: f64,
    },
    /// A triangle collapsed to zero area (its normal is undefined).
    #[error("at t = {time}, object {object}, face {face} {vertices:?} has collapsed to zero area")]
    CollapsedFace {
        /// Time.
        time: f64,
        /// Object index.
        object: usize,
        /// Face index within the object.
        face: usize,
        /// Its vertices.
        vertices: [usize; 3],
    },
    /// The intersection check (supplied by the mechanics module) found touching surfaces.
    #[error("at t = {time} surfaces intersect: {message}")]
    Intersection {
        /// Time.
        time: f64,
        /// The check's description of the intersection.
        message: String,
    },
    /// A mesh operation failed.
    #[error(transparent)]
    Mesh(#[from] crate::mesh::MeshError),
}

/// Result alias of the scene runtime.
pub type Result<T> = std::result::Result<T, SceneError>;

/// `Ok(value)` when finite and `> 0`, else an [`SceneError::InvalidParameter`] naming it.
pub(crate) fn positive(name: &'static str, value: f64) -> Result<f64> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(SceneError::InvalidParameter {
            name,
            value,
            allowed: "must be finite and > 0".into(),
        })
    }
}

/// `Ok(value)` when finite and `>= 0`, else an [`SceneError::InvalidParameter`] naming it.
pub(crate) fn non_negative(name: &'static str, value: f64) -> Result<f64> {
    if value.is_finite() && value >= 0.0 {
        Ok(value)
    } else {
        Err(SceneError::InvalidParameter {
            name,
            value,
            allowed: "must be finite and >= 0".into(),
        })
    }
}

/// `Ok(value)` when finite, else an [`SceneError::InvalidParameter`] naming it.
pub(crate) fn finite(name: &'static str, value: f64) -> Result<f64> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(SceneError::InvalidParameter {
            name,
            value,
            allowed: "must be finite".into(),
        })
    }
}
