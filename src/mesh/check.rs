//! Mesh checks, each with an error that names the offending vertex, edge or face: closed 2-manifold,
//! consistent outward orientation, no degenerate triangles; and quality figures (angles, edge lengths) and
//! the Euler characteristic.

use super::TriMesh;
use super::adjacency::unique_edges;
use super::error::{MeshError, Result};
use super::vec3::dist;

/// Quality figures of a triangle mesh.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Quality {
    /// Smallest interior angle of any triangle, degrees (60 for equilateral triangles).
    pub min_angle_deg: f64,
    /// Largest interior angle of any triangle, degrees.
    pub max_angle_deg: f64,
    /// Longest edge over shortest edge of the whole mesh (`max_edge / min_edge`).
    pub edge_length_ratio: f64,
    /// Shortest edge length (length units).
    pub min_edge: f64,
    /// Longest edge length (length units).
    pub max_edge: f64,
    /// Largest ratio of longest to shortest edge within one triangle (1 for equilateral triangles).
    pub max_face_aspect: f64,
}

impl std::fmt::Display for Quality {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "angles {:.1}..{:.1} deg, edges {:.4e}..{:.4e} (ratio {:.3}), worst triangle edge ratio {:.3}",
            self.min_angle_deg,
            self.max_angle_deg,
            self.min_edge,
            self.max_edge,
            self.edge_length_ratio,
            self.max_face_aspect
        )
    }
}

impl TriMesh {
    /// Checks the vertex data and indices: finite coordinates, face indices in range, three distinct
    /// vertices per face.
    pub fn check_indices(&self) -> Result<()> {
        for (v, p) in self.vertices.iter().enumerate() {
            if !p.iter().all(|x| x.is_finite()) {
                return Err(MeshError::NonFiniteVertex {
                    vertex: v,
                    position: *p,
                });
            }
        }
        let nv = self.vertices.len();
        for (f, face) in self.faces.iter().enumerate() {
            if let Some(&i) = face.iter().find(|&&i| i >= nv) {
                return Err(MeshError::VertexIndexOutOfRange {
                    face: f,
                    index: i,
                    n_vertices: nv,
                });
            }
            if face[0] == face[1] || face[1] == face[2] || face[2] == face[0] {
                return Err(MeshError::RepeatedVertex {
                    face: f,
                    vertices: *face,
                });
            }
        }
        Ok(())
    }

    /// Checks that the mesh is a closed, consistently oriented 2-manifold: every edge has exactly two
    /// faces running it in opposite directions, the faces at each vertex form one closed fan, and every vertex
    /// belongs to a face. Errors name the first offending edge or vertex.
    pub fn check_closed_manifold(&self) -> Result<()> {
        if self.faces.is_empty() {
            return Err(MeshError::Empty {
                what: "faces",
                needed: "a closed surface needs at least 4 triangles",
            });
        }
        self.check_indices()?;
        let adj = self.adjacency()?;
        if let Some(v) = adj.vertex_faces.iter().position(Vec::is_empty) {
            return Err(MeshError::UnusedVertex { vertex: v });
        }
        let boundary = adj.boundary_edges();
        if let Some(&e) = boundary.first() {
            let edge = &adj.edges[e];
            return Err(MeshError::OpenBoundary {
                v0: edge.vertices[0],
                v1: edge.vertices[1],
                face: edge.faces[0].or(edge.faces[1]).unwrap_or(usize::MAX),
                n_boundary: boundary.len(),
            });
        }
        Ok(())
    }

    /// Checks the orientation: neighbouring faces must run their shared edge in opposite directions, and a
    /// closed mesh must enclose a positive volume (faces counter-clockwise seen from outside). Open meshes
    /// (walls) are only checked for consistency, since "outside" is their chosen side.
    pub fn check_orientation(&self) -> Result<()> {
        self.check_indices()?;
        let adj = self.adjacency()?;
        if adj.boundary_edges().is_empty() && !self.faces.is_empty() {
            let volume = self.volume();
            if volume.is_nan() || volume <= 0.0 {
                return Err(MeshError::InwardOrientation { volume });
            }
        }
        Ok(())
    }

    /// Checks that no face has an area below `min_area_ratio` times the mean face area (for example 1e-6).
    /// `min_area_ratio` must lie in `[0, 1)`.
    pub fn check_nondegenerate(&self, min_area_ratio: f64) -> Result<()> {
        if !(min_area_ratio.is_finite() && (0.0..1.0).contains(&min_area_ratio)) {
            return Err(MeshError::invalid(
                "min_area_ratio",
                min_area_ratio,
                "must be a number in [0, 1)",
            ));
        }
        self.check_indices()?;
        let areas = self.face_areas();
        if areas.is_empty() {
            return Ok(());
        }
        let mean = areas.iter().sum::<f64>() / areas.len() as f64;
        let min_area = min_area_ratio * mean;
        for (f, &a) in areas.iter().enumerate() {
            if a.is_nan() || a <= min_area {
                return Err(MeshError::DegenerateFace {
                    face: f,
                    area: a,
                    min_area,
                    ratio: min_area_ratio,
                    mean_area: mean,
                });
            }
        }
        Ok(())
    }

    /// Quality figures: the smallest and largest interior angle, edge lengths and their ratios. An empty mesh
    /// gives NaN figures.
    pub fn quality(&self) -> Quality {
        let mut min_angle = f64::INFINITY;
        let mut max_angle = f64::NEG_INFINITY;
        for a in self.face_angles() {
            for x in a {
                min_angle = min_angle.min(x);
                max_angle = max_angle.max(x);
            }
        }
        let lengths = self.edge_lengths();
        let min_edge = lengths.iter().copied().fold(f64::INFINITY, f64::min);
        let max_edge = lengths.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let mut aspect: f64 = 1.0;
        for f in 0..self.faces.len() {
            let p = self.face_points(f);
            let e = [dist(p[0], p[1]), dist(p[1], p[2]), dist(p[2], p[0])];
            let lo = e.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = e.iter().copied().fold(0.0, f64::max);
            aspect = aspect.max(hi / lo);
        }
        if self.faces.is_empty() {
            return Quality {
                min_angle_deg: f64::NAN,
                max_angle_deg: f64::NAN,
                edge_length_ratio: f64::NAN,
                min_edge: f64::NAN,
                max_edge: f64::NAN,
                max_face_aspect: f64::NAN,
            };
        }
        Quality {
            min_angle_deg: min_angle.to_degrees(),
            max_angle_deg: max_angle.to_degrees(),
            edge_length_ratio: max_edge / min_edge,
            min_edge,
            max_edge,
            max_face_aspect: aspect,
        }
    }

    /// The Euler characteristic `V - E + F` (2 for a closed surface of genus 0, 0 for an open tube such as
    /// the channel, 1 for a disc such as a plane patch). Vertices used by no face are not counted.
    pub fn euler_characteristic(&self) -> i64 {
        let mut used = vec![false; self.vertices.len()];
        for f in &self.faces {
            for &i in f {
                if i < used.len() {
                    used[i] = true;
                }
            }
        }
        let v = used.iter().filter(|&&u| u).count() as i64;
        let e = unique_edges(&self.faces).len() as i64;
        v - e + self.faces.len() as i64
    }
}
