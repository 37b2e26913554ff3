//! Errors of the membrane-mechanics module.

use thiserror::Error;

/// Everything that can go wrong when a surface force law is built or evaluated.
///
/// Every message names the offending parameter, face or vertex, the value found and what is allowed, so that
/// bad input stops a run with a clear diagnostic instead of producing a NaN force.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum MechanicsError {
    /// A scalar parameter (modulus, penalty constant, radius, ...) is out of its allowed range or not finite.
    #[error("invalid parameter `{name}` = {value}: {allowed}")]
    InvalidParameter {
        /// Name of the parameter as the user spells it.
        name: &'static str,
        /// The rejected value.
        value: f64,
        /// What is allowed, in words (e.g. "must be finite and > 0").
        allowed: &'static str,
    },
    /// Two arrays that must have one entry per vertex (or per face) have different lengths.
    #[error("length mismatch for `{name}`: got {got}, expected {expected}")]
    LengthMismatch {
        /// Name of the array.
        name: &'static str,
        /// Its length.
        got: usize,
        /// The required length.
        expected: usize,
    },
    /// The reference (stress-free) mesh does not have the connectivity of the deformed mesh.
    #[error("reference mesh connectivity differs from the deformed mesh: {detail}")]
    ConnectivityMismatch {
        /// What differs (vertex count, face count or the first differing face).
        detail: String,
    },
    /// A face references a vertex index that does not exist.
    #[error("face {face} references vertex {vertex}, but the mesh has only {n_vertices} vertices")]
    VertexIndexOutOfRange {
        /// Face index.
        face: usize,
        /// The out-of-range vertex index.
        vertex: usize,
        /// Number of vertices in the mesh.
        n_vertices: usize,
    },
    /// A vertex position is not finite (NaN or infinite).
    #[error("vertex {vertex} has a non-finite coordinate {position:?}")]
    NonFiniteVertex {
        /// Vertex index.
        vertex: usize,
        /// Its position.
        position: [f64; 3],
    },
    /// A triangle of the given mesh (reference or deformed) has (near) zero area.
    #[error("{which} triangle {face} is degenerate: area {area:e} (allowed: > {min_area:e})")]
    DegenerateTriangle {
        /// "reference" or "deformed".
        which: &'static str,
        /// Face index.
        face: usize,
        /// Its area.
        area: f64,
        /// The smallest accepted area.
        min_area: f64,
    },
    /// A triangle is inverted relative to its reference state (its in-plane deformation has
    /// negative Jacobian) or relative to its neighbours' orientation.
    #[error("triangle {face} is inverted: {detail}")]
    InvertedTriangle {
        /// Face index.
        face: usize,
        /// What was measured.
        detail: String,
    },
    /// A vertex has zero or negative weight (e.g. Meyer mixed area), so no force density can be formed.
    #[error("vertex {vertex} has non-positive area weight {area:e}; a traction jump needs > 0")]
    NonPositiveVertexArea {
        /// Vertex index.
        vertex: usize,
        /// Its area weight.
        area: f64,
    },
    /// An iterative correction (e.g. the volume-drift Newton iteration) did not converge.
    #[error("{what} did not converge after {iterations} iterations (residual {residual:e})")]
    NotConverged {
        /// What was iterated.
        what: &'static str,
        /// Iterations taken.
        iterations: usize,
        /// Last residual.
        residual: f64,
    },
    /// The mesh fails a structural requirement of the law (closed, manifold, ...).
    #[error("mesh is not usable here: {0}")]
    Mesh(String),
    /// Two surfaces (or one surface with itself) intersect.
    #[error(
        "surfaces intersect: face {face_a} of {surface_a} and face {face_b} of {surface_b} meet at {point:?}"
    )]
    SurfaceIntersection {
        /// First surface.
        surface_a: crate::mechanics::spatial::SurfaceId,
        /// Its face.
        face_a: usize,
        /// Second surface.
        surface_b: crate::mechanics::spatial::SurfaceId,
        /// Its face.
        face_b: usize,
        /// A common point.
        point: [f64; 3],
    },
    /// A mesh operation (geometry, adjacency, checks) failed.
    #[error(transparent)]
    MeshOperation(#[from] crate::mesh::MeshError),
}

/// Result alias of the mechanics module.
pub type Result<T> = std::result::Result<T, MechanicsError>;
