//! Triangle meshes: the [`TriMesh`] type, generators, geometry, adjacency, checks and file formats.
//!
//! A mesh is a list of vertex positions and a list of triangles given as three vertex indices in
//! counter-clockwise order seen from outside, so that `(x1 - x0) x (x2 - x0)` points along the outward normal
//! (DESIGN.md section 3). Lengths are dimensionless inside hemobim; the config converts from micrometres.

pub mod adjacency;
pub mod check;
pub mod discocyte;
pub mod error;
pub mod generators;
pub mod geometry;
pub mod off;
pub mod transform;
pub mod vec3;
pub mod walls;

pub use adjacency::{Adjacency, Edge};
pub use check::Quality;
pub use error::{MeshError, Result};
pub use generators::{channel, discocyte, ellipsoid, icosphere, plane_patch, spheroid};
pub use off::{read_off, write_off};
pub use transform::rotation_from_axis_angle;

/// A triangulated surface: vertex positions and counter-clockwise (outward) triangles.
#[derive(Clone, Debug, PartialEq)]
pub struct TriMesh {
    /// Vertex positions.
    pub vertices: Vec<[f64; 3]>,
    /// Triangles as vertex indices, counter-clockwise seen from outside.
    pub faces: Vec<[usize; 3]>,
}

impl TriMesh {
    /// A mesh from vertices and faces. No checks are made here; see the `check` module.
    pub fn new(vertices: Vec<[f64; 3]>, faces: Vec<[usize; 3]>) -> Self {
        Self { vertices, faces }
    }

    /// Number of vertices.
    pub fn n_vertices(&self) -> usize {
        self.vertices.len()
    }

    /// Number of triangles.
    pub fn n_faces(&self) -> usize {
        self.faces.len()
    }
}
