//! Errors of the boundary integral solver.

use thiserror::Error;

/// What can go wrong when setting up or solving the boundary integral system of eq. (3.5).
#[derive(Debug, Error)]
pub enum BimError {
    /// A scalar parameter is outside its allowed range.
    #[error("invalid parameter `{name}` = {value}: {allowed}")]
    InvalidParameter {
        /// Name of the parameter as the user sees it.
        name: &'static str,
        /// The offending value, formatted.
        value: String,
        /// What is allowed.
        allowed: String,
    },
    /// A per-vertex input field has the wrong length or non-finite entries.
    #[error("object {object}: field `{field}` {problem}")]
    InvalidField {
        /// Index of the object in the scene.
        object: usize,
        /// Name of the field.
        field: &'static str,
        /// What is wrong with it.
        problem: String,
    },
    /// The mesh of an object is unusable (empty, degenerate triangles, bad indices, open where closed is needed).
    #[error("object {object}: invalid mesh: {problem}")]
    InvalidMesh {
        /// Index of the object in the scene.
        object: usize,
        /// What is wrong with it.
        problem: String,
    },
    /// Two surfaces overlap or touch: a vertex of one lies inside (or on) the other.
    #[error(
        "objects {a} and {b} overlap: vertex {vertex} of object {a} at {position:?} lies inside or on object {b}"
    )]
    Overlap {
        /// Object whose vertex is inside the other.
        a: usize,
        /// The object that contains the vertex.
        b: usize,
        /// Vertex index in object `a`.
        vertex: usize,
        /// Its position.
        position: [f64; 3],
    },
    /// A bubble with a prescribed volume flux but (numerically) no enclosed volume.
    #[error(
        "object {object}: bubble with flux Q = {flux} encloses volume {volume}; a bubble needs a positive volume"
    )]
    BubbleWithoutVolume {
        /// Index of the bubble.
        object: usize,
        /// Prescribed flux.
        flux: f64,
        /// Enclosed volume of its mesh.
        volume: f64,
    },
    /// The scene asks for something the solver does not implement.
    #[error("not supported: {0}")]
    Unsupported(String),
    /// GMRES stopped without reaching the requested relative residual.
    #[error(
        "GMRES did not converge: relative residual {residual:.3e} after {iterations} iterations (requested {tolerance:.3e}, at most {max_iterations} iterations)"
    )]
    NotConverged {
        /// Iterations performed.
        iterations: usize,
        /// Final relative residual |b - A x|/|b|.
        residual: f64,
        /// Requested relative residual.
        tolerance: f64,
        /// Iteration limit.
        max_iterations: usize,
    },
    /// A dense system is too large for the dense reference backend.
    #[error(
        "dense backend: {vertices} vertices need {gib:.1} GiB for the assembled matrices; the limit is {limit_gib:.1} GiB"
    )]
    TooLarge {
        /// Total vertices in the scene.
        vertices: usize,
        /// Memory needed.
        gib: f64,
        /// Allowed memory.
        limit_gib: f64,
    },
}

/// Result alias of the `bim` module.
pub type Result<T> = std::result::Result<T, BimError>;

impl BimError {
    /// Shorthand for [`BimError::InvalidParameter`].
    pub fn invalid(
        name: &'static str,
        value: impl std::fmt::Display,
        allowed: impl Into<String>,
    ) -> Self {
        Self::InvalidParameter {
            name,
            value: value.to_string(),
            allowed: allowed.into(),
        }
    }
}
