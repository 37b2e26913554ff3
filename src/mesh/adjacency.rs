//! Mesh connectivity: the faces around each vertex, ordered one-rings, and the unique edges with their two
//! faces.
//!
//! Building an [`Adjacency`] also validates the topology: indices in range, no repeated vertex in a face, at
//! most two faces per edge with opposite directions (consistent orientation), and a single fan of faces at
//! every vertex. Open meshes (walls) are allowed: their boundary edges have one face.

use super::TriMesh;
use super::error::{MeshError, Result};

/// An undirected edge and the faces on its two sides.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Edge {
    /// The two vertex indices, smaller first.
    pub vertices: [usize; 2],
    /// `faces[0]` is the face that runs the edge `vertices[0] -> vertices[1]` counter-clockwise,
    /// `faces[1]` the face that runs it `vertices[1] -> vertices[0]`. On an open boundary one is `None`.
    pub faces: [Option<usize>; 2],
}

impl Edge {
    /// True when the edge has only one face (it lies on the boundary of an open mesh).
    pub fn is_boundary(&self) -> bool {
        self.faces[0].is_none() || self.faces[1].is_none()
    }
}

/// Vertex-face, vertex-vertex and edge connectivity of a [`TriMesh`].
#[derive(Clone, Debug, PartialEq)]
pub struct Adjacency {
    /// For each vertex, its incident faces, ordered counter-clockwise about the outward normal:
    /// `vertex_faces[v][k]` is the face with corners `v`, `one_rings[v][k]`, `one_rings[v][k + 1]` (indices
    /// taken cyclically for an interior vertex).
    pub vertex_faces: Vec<Vec<usize>>,
    /// For each vertex, its neighbour vertices ordered counter-clockwise about the outward normal. For an
    /// interior vertex the ring is closed (as many neighbours as faces, the last connects to the first); for
    /// a boundary vertex it runs from one boundary neighbour to the other (one more neighbour than faces).
    pub one_rings: Vec<Vec<usize>>,
    /// The unique edges, sorted by (smaller vertex, larger vertex); [`TriMesh::edge_lengths`] uses the same
    /// order.
    pub edges: Vec<Edge>,
}

/// The unique undirected edges of `faces` as `[smaller, larger]` pairs, sorted lexicographically.
pub(crate) fn unique_edges(faces: &[[usize; 3]]) -> Vec<[usize; 2]> {
    let mut e: Vec<[usize; 2]> = faces
        .iter()
        .flat_map(|f| {
            (0..3).map(move |k| {
                let (a, b) = (f[k], f[(k + 1) % 3]);
                [a.min(b), a.max(b)]
            })
        })
        .collect();
    e.sort_unstable();
    e.dedup();
    e
}

impl Adjacency {
    /// Builds the connectivity of `mesh`, checking that it is an oriented 2-manifold (with or without
    /// boundary). Errors: [`MeshError::VertexIndexOutOfRange`], [`MeshError::RepeatedVertex`],
    /// [`MeshError::NonManifoldEdge`], [`MeshError::InconsistentOrientation`],
    /// [`MeshError::NonManifoldVertex`].
    pub fn new(mesh: &TriMesh) -> Result<Adjacency> {
        let nv = mesh.vertices.len();
        for (f, face) in mesh.faces.iter().enumerate() {
            for &i in face {
                if i >= nv {
                    return Err(MeshError::VertexIndexOutOfRange {
                        face: f,
                        index: i,
                        n_vertices: nv,
                    });
                }
            }
            if face[0] == face[1] || face[1] == face[2] || face[2] == face[0] {
                return Err(MeshError::RepeatedVertex {
                    face: f,
                    vertices: *face,
                });
            }
        }

        // Half-edges (min, max, forward, face), forward meaning the face runs min -> max.
        let mut half: Vec<(usize, usize, bool, usize)> = Vec::with_capacity(3 * mesh.faces.len());
        for (f, face) in mesh.faces.iter().enumerate() {
            for k in 0..3 {
                let (a, b) = (face[k], face[(k + 1) % 3]);
                half.push((a.min(b), a.max(b), a < b, f));
            }
        }
        half.sort_unstable();
        let mut edges = Vec::with_capacity(half.len() / 2 + 1);
        let mut i = 0;
        while i < half.len() {
            let (a, b, _, _) = half[i];
            let mut j = i + 1;
            while j < half.len() && half[j].0 == a && half[j].1 == b {
                j += 1;
            }
            let group = &half[i..j];
            if group.len() > 2 {
                return Err(MeshError::NonManifoldEdge {
                    v0: a,
                    v1: b,
                    count: group.len(),
                    faces: group.iter().map(|h| h.3).collect(),
                });
            }
            let mut faces = [None, None];
            for h in group {
                let slot = if h.2 { 0 } else { 1 };
                if let Some(other) = faces[slot] {
                    let (v0, v1) = if h.2 { (a, b) } else { (b, a) };
                    return Err(MeshError::InconsistentOrientation {
                        v0,
                        v1,
                        f0: other,
                        f1: h.3,
                    });
                }
                faces[slot] = Some(h.3);
            }
            edges.push(Edge {
                vertices: [a, b],
                faces,
            });
            i = j;
        }

        // Corner lists (face, next, previous) per vertex: face (v, a, b) counter-clockwise means a comes
        // before b going counter-clockwise around v.
        let mut corners: Vec<Vec<(usize, usize, usize)>> = vec![Vec::new(); nv];
        for (f, face) in mesh.faces.iter().enumerate() {
            for k in 0..3 {
                corners[face[k]].push((f, face[(k + 1) % 3], face[(k + 2) % 3]));
            }
        }
        let mut vertex_faces = Vec::with_capacity(nv);
        let mut one_rings = Vec::with_capacity(nv);
        for (v, list) in corners.iter().enumerate() {
            let n = list.len();
            if n == 0 {
                vertex_faces.push(Vec::new());
                one_rings.push(Vec::new());
                continue;
            }
            let bad = || MeshError::NonManifoldVertex {
                vertex: v,
                n_faces: n,
            };
            // A boundary fan starts at the corner whose `a` is no corner's `b`.
            let starts: Vec<usize> = (0..n)
                .filter(|&k| !list.iter().any(|c| c.2 == list[k].1))
                .collect();
            let start = match starts.len() {
                0 => 0,
                1 => starts[0],
                _ => return Err(bad()),
            };
            let boundary = !starts.is_empty();
            let mut faces_v = Vec::with_capacity(n);
            let mut ring = Vec::with_capacity(n + 1);
            let mut cur = start;
            loop {
                let (f, a, b) = list[cur];
                faces_v.push(f);
                ring.push(a);
                match list.iter().position(|c| c.1 == b) {
                    Some(next) if next != start => {
                        if faces_v.len() >= n {
                            return Err(bad());
                        }
                        cur = next;
                    }
                    Some(_) => break, // closed back to the start
                    None => {
                        ring.push(b);
                        break;
                    }
                }
            }
            if faces_v.len() != n || (boundary && ring.len() != n + 1) {
                return Err(bad());
            }
            vertex_faces.push(faces_v);
            one_rings.push(ring);
        }
        Ok(Adjacency {
            vertex_faces,
            one_rings,
            edges,
        })
    }

    /// Index into [`Adjacency::edges`] of the edge between vertices `a` and `b`, if there is one
    /// (binary search, O(log E)).
    pub fn edge_index(&self, a: usize, b: usize) -> Option<usize> {
        let key = [a.min(b), a.max(b)];
        self.edges.binary_search_by(|e| e.vertices.cmp(&key)).ok()
    }

    /// The edges with a single face (the boundary of an open mesh), as indices into [`Adjacency::edges`].
    pub fn boundary_edges(&self) -> Vec<usize> {
        (0..self.edges.len())
            .filter(|&e| self.edges[e].is_boundary())
            .collect()
    }

    /// True when vertex `v` lies on an open boundary (its one-ring is not closed).
    pub fn is_boundary_vertex(&self, v: usize) -> bool {
        self.one_rings[v].len() > self.vertex_faces[v].len()
    }
}

impl TriMesh {
    /// The connectivity of this mesh; see [`Adjacency::new`] for the checks it makes.
    pub fn adjacency(&self) -> Result<Adjacency> {
        Adjacency::new(self)
    }
}
