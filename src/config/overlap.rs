//! Exact overlap tests between triangle meshes, used by the scene validation to refuse objects that
//! intersect each other, their own periodic images or the walls.
//!
//! Two closed triangulated surfaces bound overlapping volumes if and only if their surfaces cross or one
//! encloses the other. Two triangles cross only if an edge of one meets the other, so the surfaces cross if
//! and only if some edge of one mesh meets some triangle of the other. The test is conservative-then-exact:
//! axis-aligned bounding boxes first, then a uniform grid of triangles, then the exact segment-triangle test
//! of Moller and Trumbore (1997) with a small relative tolerance that counts touching as crossing. When no
//! edge crosses, enclosure is decided by the generalized winding number of Jacobson et al. (2013): the sum
//! of the solid angles of the triangles seen from a point, over `4 pi`, which is 1 inside a closed
//! outward-oriented mesh and 0 outside, and does not suffer the edge and vertex cases of ray casting.
//!
//! A periodic image is handled by a shift vector added to the second mesh's coordinates.

use crate::mesh::TriMesh;
use crate::mesh::vec3::{add, cross, dot, norm, sub};

/// Relative parametric tolerance of the segment-triangle test: touching within this fraction of the edge
/// and triangle sizes counts as crossing (conservative).
const TOUCH_TOLERANCE: f64 = 1e-9;

/// An axis-aligned bounding box.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Aabb {
    /// Lower corner.
    pub lo: [f64; 3],
    /// Upper corner.
    pub hi: [f64; 3],
}

impl Aabb {
    /// The smallest box holding all `points` (an empty, inverted box for no points).
    pub fn of_points(points: &[[f64; 3]]) -> Aabb {
        let mut b = Aabb {
            lo: [f64::INFINITY; 3],
            hi: [f64::NEG_INFINITY; 3],
        };
        for p in points {
            for (k, &x) in p.iter().enumerate() {
                b.lo[k] = b.lo[k].min(x);
                b.hi[k] = b.hi[k].max(x);
            }
        }
        b
    }

    /// The box moved by `d`.
    pub fn shifted(&self, d: [f64; 3]) -> Aabb {
        Aabb {
            lo: add(self.lo, d),
            hi: add(self.hi, d),
        }
    }

    /// Whether the closed boxes share a point, after growing `self` by `pad` on every side.
    pub fn intersects(&self, other: &Aabb, pad: f64) -> bool {
        (0..3).all(|k| self.lo[k] - pad <= other.hi[k] && other.lo[k] <= self.hi[k] + pad)
    }

    /// Whether `self` lies inside `other` (closed boxes).
    pub fn is_inside(&self, other: &Aabb) -> bool {
        (0..3).all(|k| other.lo[k] <= self.lo[k] && self.hi[k] <= other.hi[k])
    }

    /// The largest side length.
    pub fn max_extent(&self) -> f64 {
        (0..3).map(|k| self.hi[k] - self.lo[k]).fold(0.0, f64::max)
    }
}

/// The generalized winding number of a closed, outward-oriented mesh about point `p` (Jacobson et al.
/// 2013): `(1/4 pi) sum_f Omega_f(p)`, with the signed solid angle of each triangle from Van Oosterom and
/// Strackee (1983), `tan(Omega/2) = a.(b x c) / (|a||b||c| + (a.b)|c| + (a.c)|b| + (b.c)|a|)` for the
/// corner vectors `a, b, c` relative to `p`. It is 1 for points inside, 0 outside, up to round-off.
pub fn winding_number(mesh: &TriMesh, p: [f64; 3]) -> f64 {
    let mut total = 0.0;
    for face in &mesh.faces {
        let a = sub(mesh.vertices[face[0]], p);
        let b = sub(mesh.vertices[face[1]], p);
        let c = sub(mesh.vertices[face[2]], p);
        let (la, lb, lc) = (norm(a), norm(b), norm(c));
        let numerator = dot(a, cross(b, c));
        let denominator = la * lb * lc + dot(a, b) * lc + dot(a, c) * lb + dot(b, c) * la;
        total += 2.0 * numerator.atan2(denominator);
    }
    total / (4.0 * std::f64::consts::PI)
}

/// Whether the segment `[p, q]` meets the triangle `(a, b, c)`, both taken as closed sets, by the
/// Moller-Trumbore test in barycentric and segment parameters, widened by `tol` (relative) on every side.
/// A segment parallel to the triangle's plane (to round-off) is reported as not meeting it: coplanar
/// contact bounds no volume, and any real crossing of two surfaces also shows as a transversal crossing of
/// another edge.
fn segment_meets_triangle(p: [f64; 3], q: [f64; 3], tri: [[f64; 3]; 3], tol: f64) -> bool {
    let [a, b, c] = tri;
    let d = sub(q, p);
    let e1 = sub(b, a);
    let e2 = sub(c, a);
    let h = cross(d, e2);
    let det = dot(e1, h);
    let scale = norm(d) * norm(e1) * norm(e2);
    if det.abs() <= 1e-14 * scale || scale == 0.0 {
        return false;
    }
    let inv = 1.0 / det;
    let s = sub(p, a);
    let u = dot(s, h) * inv;
    if u < -tol || u > 1.0 + tol {
        return false;
    }
    let qv = cross(s, e1);
    let v = dot(d, qv) * inv;
    if v < -tol || u + v > 1.0 + tol {
        return false;
    }
    let t = dot(e2, qv) * inv;
    (-tol..=1.0 + tol).contains(&t)
}

/// The unique edges of a mesh as vertex pairs `(i, j)` with `i < j`.
fn unique_edges(mesh: &TriMesh) -> Vec<[usize; 2]> {
    let mut edges: Vec<[usize; 2]> = mesh
        .faces
        .iter()
        .flat_map(|f| [[f[0], f[1]], [f[1], f[2]], [f[2], f[0]]])
        .map(|[i, j]| [i.min(j), i.max(j)])
        .collect();
    edges.sort_unstable();
    edges.dedup();
    edges
}

/// A mesh prepared for repeated intersection queries: its bounding box, unique edges and a uniform grid of
/// its triangles.
pub struct MeshIndex<'a> {
    mesh: &'a TriMesh,
    bbox: Aabb,
    edges: Vec<[usize; 2]>,
    cell: f64,
    dims: [usize; 3],
    cells: Vec<Vec<u32>>,
}

impl<'a> MeshIndex<'a> {
    /// Builds the index. The grid cell is the mean edge length, enlarged if needed so that the grid has at
    /// most about four cells per triangle.
    pub fn new(mesh: &'a TriMesh) -> MeshIndex<'a> {
        let bbox = Aabb::of_points(&mesh.vertices);
        let edges = unique_edges(mesh);
        let mean_edge = if edges.is_empty() {
            1.0
        } else {
            edges
                .iter()
                .map(|&[i, j]| norm(sub(mesh.vertices[i], mesh.vertices[j])))
                .sum::<f64>()
                / edges.len() as f64
        };
        let extent = [0, 1, 2].map(|k| (bbox.hi[k] - bbox.lo[k]).max(0.0));
        let mut cell = mean_edge
            .max(bbox.max_extent() * 1e-6)
            .max(f64::MIN_POSITIVE);
        let max_cells = 4 * mesh.faces.len().max(1) + 64;
        let mut dims = [1usize; 3];
        loop {
            for k in 0..3 {
                dims[k] = ((extent[k] / cell).floor() as usize + 1).max(1);
            }
            if dims[0] * dims[1] * dims[2] <= max_cells {
                break;
            }
            cell *= 1.5;
        }
        let mut index = MeshIndex {
            mesh,
            bbox,
            edges,
            cell,
            dims,
            cells: vec![Vec::new(); dims[0] * dims[1] * dims[2]],
        };
        for (f, face) in mesh.faces.iter().enumerate() {
            let tb = Aabb::of_points(&face.map(|v| mesh.vertices[v]));
            let (lo, hi) = index.cell_range(&tb);
            for i in lo[0]..=hi[0] {
                for j in lo[1]..=hi[1] {
                    for k in lo[2]..=hi[2] {
                        let c = index.cell_id([i, j, k]);
                        index.cells[c].push(f as u32);
                    }
                }
            }
        }
        index
    }

    /// The bounding box of the mesh.
    pub fn bbox(&self) -> Aabb {
        self.bbox
    }

    fn cell_id(&self, ijk: [usize; 3]) -> usize {
        (ijk[0] * self.dims[1] + ijk[1]) * self.dims[2] + ijk[2]
    }

    /// The range of grid cells a box touches, clamped to the grid.
    fn cell_range(&self, b: &Aabb) -> ([usize; 3], [usize; 3]) {
        let clamp = |x: f64, k: usize| -> usize {
            let c = ((x - self.bbox.lo[k]) / self.cell).floor();
            if c <= 0.0 {
                0
            } else {
                (c as usize).min(self.dims[k] - 1)
            }
        };
        (
            [0, 1, 2].map(|k| clamp(b.lo[k], k)),
            [0, 1, 2].map(|k| clamp(b.hi[k], k)),
        )
    }

    /// Whether the segment `[p, q]` (in this mesh's coordinates) meets one of its triangles.
    fn segment_hits(&self, p: [f64; 3], q: [f64; 3], tol: f64, stamp: &mut [u32], id: u32) -> bool {
        let sb = Aabb::of_points(&[p, q]);
        let pad = tol * norm(sub(q, p));
        if !sb.intersects(&self.bbox, pad) {
            return false;
        }
        let (lo, hi) = self.cell_range(&sb);
        for i in lo[0]..=hi[0] {
            for j in lo[1]..=hi[1] {
                for k in lo[2]..=hi[2] {
                    for &f in &self.cells[self.cell_id([i, j, k])] {
                        if stamp[f as usize] == id {
                            continue;
                        }
                        stamp[f as usize] = id;
                        if segment_meets_triangle(p, q, self.mesh.face_points(f as usize), tol) {
                            return true;
                        }
                    }
                }
            }
        }
        false
    }

    /// Whether some edge of `other`, moved by `shift`, meets a triangle of `self`.
    fn edges_of_hit(&self, other: &MeshIndex<'_>, shift: [f64; 3], tol: f64) -> bool {
        let mut stamp = vec![u32::MAX; self.mesh.faces.len()];
        let region = self.bbox.shifted([-shift[0], -shift[1], -shift[2]]);
        for (e, &[i, j]) in other.edges.iter().enumerate() {
            let p = other.mesh.vertices[i];
            let q = other.mesh.vertices[j];
            if !Aabb::of_points(&[p, q]).intersects(&region, 0.0) {
                continue;
            }
            if self.segment_hits(add(p, shift), add(q, shift), tol, &mut stamp, e as u32) {
                return true;
            }
        }
        false
    }

    /// Whether the surfaces of `self` and of `other` moved by `shift` cross or touch (within the relative
    /// touch tolerance).
    pub fn surfaces_meet(&self, other: &MeshIndex<'_>, shift: [f64; 3]) -> bool {
        self.bbox
            .intersects(&other.bbox.shifted(shift), 1e-9 * self.bbox.max_extent())
            && (self.edges_of_hit(other, shift, TOUCH_TOLERANCE)
                || other.edges_of_hit(self, [-shift[0], -shift[1], -shift[2]], TOUCH_TOLERANCE))
    }

    /// Whether the point `p` lies inside this mesh, which must be closed and outward-oriented (winding
    /// number above 1/2).
    pub fn encloses(&self, p: [f64; 3]) -> bool {
        let b = self.bbox;
        (0..3).all(|k| b.lo[k] <= p[k] && p[k] <= b.hi[k]) && winding_number(self.mesh, p) > 0.5
    }

    /// The mesh indexed.
    pub fn mesh(&self) -> &TriMesh {
        self.mesh
    }
}

/// How two closed meshes overlap.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Overlap {
    /// The surfaces cross or touch.
    SurfacesMeet,
    /// The first mesh lies inside the second.
    FirstInsideSecond,
    /// The second mesh lies inside the first.
    SecondInsideFirst,
}

/// Whether the volumes bounded by the closed meshes `a` and `b` (moved by `shift_b`) overlap, and how.
pub fn closed_overlap(a: &MeshIndex<'_>, b: &MeshIndex<'_>, shift_b: [f64; 3]) -> Option<Overlap> {
    if a.surfaces_meet(b, shift_b) {
        return Some(Overlap::SurfacesMeet);
    }
    // No crossing: all vertices of one mesh are on the same side of the other, so one vertex decides.
    let bb = b.bbox.shifted(shift_b);
    if let Some(&v) = a.mesh.vertices.first()
        && a.bbox.is_inside(&bb)
        && b.encloses(sub(v, shift_b))
    {
        return Some(Overlap::FirstInsideSecond);
    }
    if let Some(&v) = b.mesh.vertices.first()
        && bb.is_inside(&a.bbox)
        && a.encloses(add(v, shift_b))
    {
        return Some(Overlap::SecondInsideFirst);
    }
    None
}

#[cfg(test)]
mod tests {
    use super::{MeshIndex, Overlap, closed_overlap, winding_number};
    use crate::mesh::{TriMesh, icosphere, plane_patch};

    fn moved(mut m: TriMesh, d: [f64; 3]) -> TriMesh {
        for v in &mut m.vertices {
            for k in 0..3 {
                v[k] += d[k];
            }
        }
        m
    }

    /// Radius of the sphere inscribed in an icosphere of circumradius 1: the smallest distance from the
    /// centre to a face plane, computed from the mesh itself.
    fn inradius(m: &TriMesh) -> f64 {
        let normals = m.face_normals();
        (0..m.faces.len())
            .map(|f| crate::mesh::vec3::dot(normals[f], m.vertices[m.faces[f][0]]))
            .fold(f64::INFINITY, f64::min)
    }

    #[test]
    fn winding_number_is_one_inside_and_zero_outside() {
        // The icosphere of level 2 lies between its inradius r_in and 1. Points well inside r_in have
        // winding number 1 and points outside radius 1 have 0; the solid-angle sum is exact up to
        // round-off (80 * 320 atan2 terms, about 1e-13).
        let m = icosphere(2, 1.0).unwrap();
        let r_in = inradius(&m);
        for p in [[0.0; 3], [0.5, -0.3, 0.2], [0.0, 0.0, 0.99 * r_in]] {
            assert!((winding_number(&m, p) - 1.0).abs() < 1e-12, "{p:?}");
        }
        for p in [[1.01, 0.0, 0.0], [3.0, 4.0, -2.0], [0.0, -1.0001, 0.0]] {
            assert!(winding_number(&m, p).abs() < 1e-12, "{p:?}");
        }
    }

    #[test]
    fn two_spheres_overlap_exactly_when_their_polyhedra_do() {
        // Icospheres of circumradius 1 at centre distance d: the polyhedra overlap for d < 2 r_in
        // (inscribed spheres overlap) and are disjoint for d > 2 (circumscribed spheres disjoint).
        let a = icosphere(3, 1.0).unwrap();
        let r_in = inradius(&a);
        let ia = MeshIndex::new(&a);
        for (dir, d) in [([1.0, 0.0, 0.0], 1.99 * r_in), ([0.6, 0.0, 0.8], 1.5)] {
            let b = moved(a.clone(), dir.map(|c: f64| c * d));
            let ib = MeshIndex::new(&b);
            assert_eq!(
                closed_overlap(&ia, &ib, [0.0; 3]),
                Some(Overlap::SurfacesMeet)
            );
        }
        for (dir, d) in [([1.0, 0.0, 0.0], 2.001), ([0.0, 0.6, 0.8], 2.3)] {
            let b = moved(a.clone(), dir.map(|c: f64| c * d));
            let ib = MeshIndex::new(&b);
            assert_eq!(closed_overlap(&ia, &ib, [0.0; 3]), None);
        }
    }

    #[test]
    fn enclosure_and_periodic_images_are_found() {
        // A small sphere inside a large one has no crossing edges but overlaps; an image shift that brings
        // two far spheres together is found as well.
        let big = icosphere(3, 2.0).unwrap();
        let small = moved(icosphere(2, 0.5).unwrap(), [0.3, 0.2, -0.1]);
        let (ib, is) = (MeshIndex::new(&big), MeshIndex::new(&small));
        assert_eq!(
            closed_overlap(&is, &ib, [0.0; 3]),
            Some(Overlap::FirstInsideSecond)
        );
        assert_eq!(
            closed_overlap(&ib, &is, [0.0; 3]),
            Some(Overlap::SecondInsideFirst)
        );
        let far = moved(icosphere(3, 1.0).unwrap(), [9.5, 0.0, 0.0]);
        let unit = icosphere(3, 1.0).unwrap();
        let (i_far, i_unit) = (MeshIndex::new(&far), MeshIndex::new(&unit));
        assert_eq!(closed_overlap(&i_unit, &i_far, [0.0; 3]), None);
        // With period 10 along x, the image of `far` at x = -0.5 overlaps the unit sphere at the origin.
        assert_eq!(
            closed_overlap(&i_unit, &i_far, [-10.0, 0.0, 0.0]),
            Some(Overlap::SurfacesMeet)
        );
    }

    #[test]
    fn crossing_grids_are_found_even_when_crossings_lie_on_edges() {
        // Two perpendicular planar grids of step 2 crossing along the line x = 5, z = 5: every crossing
        // point lies on a grid line or a diagonal of the other mesh, the degenerate case that the touch
        // tolerance must count. Grids 1 apart do not meet.
        let a = plane_patch([0.0, 0.0, 5.0], [20.0, 0.0, 0.0], [0.0, 20.0, 0.0], 2.0).unwrap();
        let b = plane_patch([5.0, 0.0, 0.0], [0.0, 20.0, 0.0], [0.0, 0.0, 20.0], 2.0).unwrap();
        let (ia, ib) = (MeshIndex::new(&a), MeshIndex::new(&b));
        assert!(ia.surfaces_meet(&ib, [0.0; 3]));
        assert!(ib.surfaces_meet(&ia, [0.0; 3]));
        assert!(!ia.surfaces_meet(&ib, [0.0, 0.0, 16.0]));
        assert!(ia.surfaces_meet(&ib, [-5.0, 0.0, 0.0]));
    }
}
