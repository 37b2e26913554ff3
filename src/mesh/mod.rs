//! Triangle meshes: the [`TriMesh`] type, generators, geometry, adjacency, checks and file formats.
//!
//! A mesh is a list of vertex positions and a list of triangles given as three vertex indices in
//! counter-clockwise order seen from outside, so that `(x1 - x0) x (x2 - x0)` points along the outward normal
//! (DESIGN.md section 3). Lengths are dimensionless inside hemobim; the config converts from micrometres.
//!
//! Walls (open meshes from [`plane_patch`] and [`channel`]) follow the same rule with "outside" meaning the
//! fluid side: every surface's normal points into the suspending fluid (see [`walls`]).
//!
//! The geometry methods ([`geometry`]) assume face indices in range; [`TriMesh::check_indices`],
//! [`TriMesh::check_closed_manifold`] and [`Adjacency::new`] report bad ones with an error.
//!
//! ```
//! use hemobim::mesh::{discocyte, Adjacency};
//! # fn main() -> hemobim::mesh::Result<()> {
//! let cell = discocyte(3, 3.91)?; // Evans-Fung red blood cell, radius 3.91 (micrometres)
//! cell.check_closed_manifold()?;
//! let adjacency = Adjacency::new(&cell)?;
//! assert_eq!(cell.euler_characteristic(), 2);
//! assert_eq!(adjacency.edges.len(), cell.edge_lengths().len());
//! let area: f64 = cell.mixed_areas().iter().sum();
//! assert!((area - cell.area()).abs() < 1e-12 * area);
//! # Ok(())
//! # }
//! ```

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
