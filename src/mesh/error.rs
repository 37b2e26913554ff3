//! Errors of the mesh module: bad generator parameters, broken topology, bad orientation, degenerate
//! triangles and file problems. Each message names the vertex, face or parameter, the value found and what is
//! allowed.

use std::path::PathBuf;

/// Everything that can go wrong when building, checking, reading or writing a [`super::TriMesh`].
#[derive(Debug, thiserror::Error)]
pub enum MeshError {
    /// A generator or transform parameter is out of range.
    #[error("invalid mesh parameter `{name}` = {value}: {allowed}")]
    InvalidParameter {
        /// Parameter name as the caller spells it.
        name: &'static str,
        /// The value given, formatted.
        value: String,
        /// What is allowed.
        allowed: String,
    },
    /// A face refers to a vertex that does not exist.
    #[error("face {face} refers to vertex {index}, but the mesh has only {n_vertices} vertices")]
    VertexIndexOutOfRange {
        /// Face index.
        face: usize,
        /// The offending vertex index.
        index: usize,
        /// Number of vertices in the mesh.
        n_vertices: usize,
    },
    /// A face uses the same vertex twice.
    #[error(
        "face {face} = {vertices:?} repeats a vertex; a triangle needs three distinct vertices"
    )]
    RepeatedVertex {
        /// Face index.
        face: usize,
        /// Its vertex indices.
        vertices: [usize; 3],
    },
    /// A vertex coordinate is NaN or infinite.
    #[error("vertex {vertex} has non-finite coordinates {position:?}; coordinates must be finite")]
    NonFiniteVertex {
        /// Vertex index.
        vertex: usize,
        /// Its position.
        position: [f64; 3],
    },
    /// More than two faces share an edge.
    #[error(
        "edge ({v0}, {v1}) is shared by {count} faces {faces:?}; a manifold mesh allows at most 2 per edge"
    )]
    NonManifoldEdge {
        /// First vertex of the edge.
        v0: usize,
        /// Second vertex of the edge.
        v1: usize,
        /// Number of faces on the edge.
        count: usize,
        /// The faces on the edge.
        faces: Vec<usize>,
    },
    /// The faces around a vertex do not form one fan (a pinch point or several sheets meeting).
    #[error(
        "vertex {vertex} is non-manifold: its {n_faces} faces do not form a single fan (disc or half-disc)"
    )]
    NonManifoldVertex {
        /// Vertex index.
        vertex: usize,
        /// Number of faces incident to the vertex.
        n_faces: usize,
    },
    /// A vertex belongs to no face (it would get zero area and no normal).
    #[error(
        "vertex {vertex} belongs to no face; every vertex of a surface mesh must be a corner of a triangle"
    )]
    UnusedVertex {
        /// Vertex index.
        vertex: usize,
    },
    /// A closed surface was required but an edge has only one face.
    #[error(
        "edge ({v0}, {v1}) of face {face} is a boundary edge; a closed mesh needs exactly 2 faces on every edge ({n_boundary} boundary edges in all)"
    )]
    OpenBoundary {
        /// First vertex of the edge.
        v0: usize,
        /// Second vertex of the edge.
        v1: usize,
        /// The only face on the edge.
        face: usize,
        /// Total number of boundary edges found.
        n_boundary: usize,
    },
    /// Two neighbouring faces traverse their common edge in the same direction.
    #[error(
        "faces {f0} and {f1} both run edge {v0} -> {v1} in the same direction; neighbouring triangles must have opposite edge directions (consistent orientation)"
    )]
    InconsistentOrientation {
        /// The edge start.
        v0: usize,
        /// The edge end.
        v1: usize,
        /// One face.
        f0: usize,
        /// The other face.
        f1: usize,
    },
    /// A closed mesh is consistently oriented but its normals point inwards.
    #[error(
        "the mesh encloses a negative volume {volume:e}: its faces are ordered clockwise seen from outside (normals point inward); faces must be counter-clockwise seen from outside"
    )]
    InwardOrientation {
        /// The signed enclosed volume.
        volume: f64,
    },
    /// A triangle is (nearly) degenerate.
    #[error(
        "face {face} has area {area:e}, below the allowed minimum {min_area:e} ({ratio:e} times the mean face area {mean_area:e})"
    )]
    DegenerateFace {
        /// Face index.
        face: usize,
        /// Its area.
        area: f64,
        /// The smallest area allowed.
        min_area: f64,
        /// The ratio given by the caller.
        ratio: f64,
        /// The mean face area of the mesh.
        mean_area: f64,
    },
    /// The mesh is empty where a non-empty mesh is needed.
    #[error("the mesh has no {what}; {needed}")]
    Empty {
        /// What is missing ("faces", "vertices").
        what: &'static str,
        /// Why it is needed.
        needed: &'static str,
    },
    /// The mesh encloses zero volume where a positive one is needed (centroid, principal axes).
    #[error(
        "the mesh encloses volume {volume:e}; {needed} needs a closed mesh with nonzero volume"
    )]
    ZeroVolume {
        /// The enclosed volume found.
        volume: f64,
        /// What needed it.
        needed: &'static str,
    },
    /// An I/O failure while reading or writing a mesh file.
    #[error("cannot {action} mesh file {}: {source}", path.display())]
    Io {
        /// "read" or "write".
        action: &'static str,
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// A mesh file is malformed.
    #[error("{}:{line}: {message}", path.display())]
    Parse {
        /// The file.
        path: PathBuf,
        /// 1-based line number (0 when the file ends too early).
        line: usize,
        /// What is wrong and what was expected.
        message: String,
    },
}

/// Result alias of the mesh module.
pub type Result<T> = std::result::Result<T, MeshError>;

impl MeshError {
    /// Shorthand for [`MeshError::InvalidParameter`].
    pub fn invalid(
        name: &'static str,
        value: impl std::fmt::Display,
        allowed: impl Into<String>,
    ) -> Self {
        MeshError::InvalidParameter {
            name,
            value: value.to_string(),
            allowed: allowed.into(),
        }
    }
}

/// Checks that `value` is finite and strictly positive, naming the parameter otherwise.
pub(crate) fn require_positive(name: &'static str, value: f64) -> Result<()> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(MeshError::invalid(
            name,
            value,
            "must be a finite number > 0",
        ))
    }
}
