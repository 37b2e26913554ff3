//! Geometry of the scene's surfaces as the quadrature needs it: flat triangles with their normals, areas,
//! centroids and radii, in one global vertex numbering (object after object).

use super::error::{BimError, Result};
use crate::mesh::TriMesh;
use crate::mesh::vec3::{add, cross, dot, norm, scale, sub};
use std::collections::HashMap;
use std::ops::Range;

/// One flat triangle of a surface.
#[derive(Clone, Debug)]
pub struct Face {
    /// Corner positions.
    pub corners: [[f64; 3]; 3],
    /// Global vertex indices of the corners.
    pub vertices: [usize; 3],
    /// Unit outward normal.
    pub normal: [f64; 3],
    /// Area.
    pub area: f64,
    /// Centroid.
    pub centroid: [f64; 3],
    /// Largest centroid-vertex distance.
    pub radius: f64,
}

/// The surfaces of all objects in one global vertex numbering.
#[derive(Clone, Debug)]
pub struct Geometry {
    /// All vertex positions, object after object.
    pub positions: Vec<[f64; 3]>,
    /// Vertex index range of each object.
    pub ranges: Vec<Range<usize>>,
    /// Triangles of each object (global vertex indices).
    pub faces: Vec<Vec<Face>>,
    /// Angle-weighted unit vertex normals, global numbering.
    pub vertex_normals: Vec<[f64; 3]>,
    /// Surface area of each object.
    pub areas: Vec<f64>,
    /// Enclosed volume of each object (divergence theorem; meaningful when closed).
    pub volumes: Vec<f64>,
    /// Whether each object's mesh is closed (every edge shared by exactly two triangles).
    pub closed: Vec<bool>,
}

impl Geometry {
    /// Build from meshes, checking indices, finiteness and non-degenerate triangles.
    pub fn new(meshes: &[&TriMesh]) -> Result<Self> {
        let mut positions = Vec::new();
        let mut ranges = Vec::new();
        let mut faces = Vec::new();
        let mut vertex_normals = Vec::new();
        let mut areas = Vec::new();
        let mut volumes = Vec::new();
        let mut closed = Vec::new();
        for (k, mesh) in meshes.iter().enumerate() {
            let bad = |problem: String| BimError::InvalidMesh { object: k, problem };
            if mesh.vertices.is_empty() || mesh.faces.is_empty() {
                return Err(bad("the mesh has no vertices or no triangles".into()));
            }
            if let Some(v) = mesh
                .vertices
                .iter()
                .position(|p| p.iter().any(|c| !c.is_finite()))
            {
                return Err(bad(format!(
                    "vertex {v} has a non-finite coordinate {:?}",
                    mesh.vertices[v]
                )));
            }
            let nv = mesh.vertices.len();
            let offset = positions.len();
            let mut list = Vec::with_capacity(mesh.faces.len());
            let mut normals = vec![[0.0; 3]; nv];
            let mut used = vec![false; nv];
            let mut edges: HashMap<(usize, usize), usize> = HashMap::new();
            let mut area = 0.0;
            let mut volume = 0.0;
            let scale_len = mesh
                .vertices
                .iter()
                .map(|p| norm(*p))
                .fold(0.0, f64::max)
                .max(1e-300);
            for (f, tri) in mesh.faces.iter().enumerate() {
                if tri.iter().any(|&v| v >= nv) {
                    return Err(bad(format!(
                        "triangle {f} has vertex index out of range 0..{nv}: {tri:?}"
                    )));
                }
                let c = [
                    mesh.vertices[tri[0]],
                    mesh.vertices[tri[1]],
                    mesh.vertices[tri[2]],
                ];
                let e1 = sub(c[1], c[0]);
                let e2 = sub(c[2], c[0]);
                let av = cross(e1, e2);
                let a2 = norm(av);
                let longest = norm(e1).max(norm(e2)).max(norm(sub(c[2], c[1])));
                if a2.is_nan() || a2 <= 1e-12 * longest * longest || longest < 1e-14 * scale_len {
                    return Err(bad(format!(
                        "triangle {f} {tri:?} is degenerate (area {:.3e})",
                        0.5 * a2
                    )));
                }
                let n = scale(av, 1.0 / a2);
                // Angle-weighted vertex normals (Thuermer and Wuethrich 1998).
                for a in 0..3 {
                    let p = c[a];
                    let u = sub(c[(a + 1) % 3], p);
                    let w = sub(c[(a + 2) % 3], p);
                    let ang = (dot(u, w) / (norm(u) * norm(w))).clamp(-1.0, 1.0).acos();
                    normals[tri[a]] = add(normals[tri[a]], scale(n, ang));
                    used[tri[a]] = true;
                    let (i, j) = (tri[a], tri[(a + 1) % 3]);
                    *edges.entry((i.min(j), i.max(j))).or_insert(0) += 1;
                }
                let (cc, rr) = super::quadrature::centroid_radius(&c);
                area += 0.5 * a2;
                volume += dot(c[0], cross(c[1], c[2])) / 6.0;
                list.push(Face {
                    corners: c,
                    vertices: [tri[0] + offset, tri[1] + offset, tri[2] + offset],
                    normal: n,
                    area: 0.5 * a2,
                    centroid: cc,
                    radius: rr,
                });
            }
            if let Some(v) = used.iter().position(|u| !u) {
                return Err(bad(format!("vertex {v} belongs to no triangle")));
            }
            for n in normals.iter_mut() {
                let l = norm(*n);
                *n = scale(*n, 1.0 / l);
            }
            positions.extend_from_slice(&mesh.vertices);
            ranges.push(offset..offset + nv);
            faces.push(list);
            vertex_normals.extend(normals);
            areas.push(area);
            volumes.push(volume);
            closed.push(edges.values().all(|&c| c == 2));
        }
        Ok(Self {
            positions,
            ranges,
            faces,
            vertex_normals,
            areas,
            volumes,
            closed,
        })
    }

    /// Total number of vertices.
    pub fn n_vertices(&self) -> usize {
        self.positions.len()
    }

    /// Number of objects.
    pub fn n_objects(&self) -> usize {
        self.ranges.len()
    }

    /// The object that vertex `v` (global index) belongs to.
    pub fn object_of(&self, v: usize) -> usize {
        self.ranges.partition_point(|r| r.end <= v)
    }

    /// The flux `oint u . n dS` of a field linear on each flat triangle over object `k` (exact for linear
    /// elements: `sum_T A_T n_T . (u_a + u_b + u_c)/3`). `u` is in global numbering.
    pub fn flux(&self, k: usize, u: &[[f64; 3]]) -> f64 {
        self.faces[k]
            .iter()
            .map(|f| {
                let s = add(add(u[f.vertices[0]], u[f.vertices[1]]), u[f.vertices[2]]);
                f.area * dot(f.normal, s) / 3.0
            })
            .sum()
    }

    /// The integral `int f dS` over object `k` of a field linear on each triangle (e.g. the force of a traction).
    pub fn integral(&self, k: usize, f: &[[f64; 3]]) -> [f64; 3] {
        let mut acc = [0.0; 3];
        for face in &self.faces[k] {
            let s = add(
                add(f[face.vertices[0]], f[face.vertices[1]]),
                f[face.vertices[2]],
            );
            acc = add(acc, scale(s, face.area / 3.0));
        }
        acc
    }

    /// Geometric centroid of object `k` (volume centroid by the divergence theorem).
    pub fn centroid(&self, k: usize) -> [f64; 3] {
        let mut m = [0.0; 3];
        for f in &self.faces[k] {
            let [a, b, c] = f.corners;
            let v6 = dot(a, cross(b, c));
            let s = add(add(a, b), c);
            m = add(m, scale(s, v6 / 24.0));
        }
        scale(m, 1.0 / self.volumes[k])
    }

    /// Solid-angle winding number of the point `x` with respect to closed object `k`: 1 inside, 0 outside
    /// (van Oosterom and Strackee 1983).
    pub fn winding_number(&self, k: usize, x: [f64; 3]) -> f64 {
        let mut omega = 0.0;
        for f in &self.faces[k] {
            let a = sub(f.corners[0], x);
            let b = sub(f.corners[1], x);
            let c = sub(f.corners[2], x);
            let (la, lb, lc) = (norm(a), norm(b), norm(c));
            let num = dot(a, cross(b, c));
            let den = la * lb * lc + dot(a, b) * lc + dot(b, c) * la + dot(c, a) * lb;
            omega += 2.0 * num.atan2(den);
        }
        omega / (4.0 * std::f64::consts::PI)
    }

    /// Axis-aligned bounding box of object `k`.
    pub fn bounding_box(&self, k: usize) -> ([f64; 3], [f64; 3]) {
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for p in &self.positions[self.ranges[k].clone()] {
            for d in 0..3 {
                lo[d] = lo[d].min(p[d]);
                hi[d] = hi[d].max(p[d]);
            }
        }
        (lo, hi)
    }
}
