//! Surface-intersection check: finds pairs of triangles of different surfaces (objects with objects and
//! with walls, or, optionally, of one object) that intersect, with the place, so that a run can stop with a clear message (DESIGN.md
//! section 6).
//!
//! Triangle-triangle test: two non-coplanar triangles intersect if and only if an edge of one crosses the
//! other. (Their intersection is a segment of the line where the planes meet; each of its end points lies on
//! the boundary of one of the triangles, i.e. on one of its edges.) Each of the six edge-triangle tests uses
//! orientation predicates `orient(a, b, c, d) = ((b - a) x (c - a)) . (d - a)`, as in Guigue and Devillers
//! (2003, J. Graphics Tools 8, 25): the edge `pq` crosses the plane of `abc` when `orient(a,b,c,p)` and
//! `orient(a,b,c,q)` differ in sign, and meets the triangle when `orient(p,q,a,b)`, `orient(p,q,b,c)`,
//! `orient(p,q,c,a)` share a sign. The reported point is where the edge pierces the plane. Coplanar
//! triangles are tested in 2-D (projected on the dominant axis of the normal): edge-edge crossings and
//! corner containment. Touching counts as intersecting.
//!
//! Candidate pairs come from a spatial hash of the triangles' bounding boxes (cells of about the mean edge
//! length). In a periodic box, the second triangle is shifted to the minimum image nearest the first.

use crate::mechanics::elastic::reference::check_indices_and_coordinates;
pub use crate::mechanics::spatial::SurfaceId;
use crate::mechanics::spatial::{
    CellGrid, PeriodicBox, TriangleHash, bounding_box, face_corners, mean_edge_length,
};
use crate::mechanics::{MechanicsError, Result};
use crate::mesh::TriMesh;
use crate::mesh::vec3::{add, add_scaled, cross, dot, sub};

/// One intersecting pair of triangles.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Intersection {
    /// The first surface (always an object).
    pub surface_a: SurfaceId,
    /// Face of the first surface.
    pub face_a: usize,
    /// The second surface (an object, possibly `surface_a` itself, or a wall).
    pub surface_b: SurfaceId,
    /// Face of the second surface.
    pub face_b: usize,
    /// A point common to both triangles (in the first triangle's periodic image).
    pub point: [f64; 3],
}

/// What to look for.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct IntersectionOptions {
    /// Also look for self-intersections of each object (pairs of its faces that share no vertex).
    pub self_intersections: bool,
    /// Minimum-image periodic box, if any.
    pub periodic: Option<PeriodicBox>,
    /// Stop after this many intersections (0: find all).
    pub limit: usize,
}

/// All intersecting triangle pairs object-object, object-wall and (optionally) object-self, ordered by
/// `(surface_a, face_a, surface_b, face_b)` (up to `options.limit`). Walls are not tested against each
/// other or themselves (they are fixed, and a periodic channel's seam faces coincide with their images).
pub fn find_intersections(
    objects: &[&TriMesh],
    walls: &[&TriMesh],
    options: &IntersectionOptions,
) -> Result<Vec<Intersection>> {
    let n_objects = objects.len();
    let id = |i: usize| {
        if i < n_objects {
            SurfaceId::Object(i)
        } else {
            SurfaceId::Wall(i - n_objects)
        }
    };
    let all: Vec<&TriMesh> = objects.iter().chain(walls).copied().collect();
    let surfaces = &all[..];
    for m in surfaces {
        check_indices_and_coordinates(m)?;
    }
    let periodic = options.periodic.as_ref();
    let h = mean_edge_length(surfaces, periodic);
    if h.is_nan() || h <= 0.0 {
        return Ok(Vec::new());
    }
    let hash = TriangleHash::new(surfaces, CellGrid::new(h, periodic), periodic)?;
    let mut scratch = hash.scratch();
    let mut candidates = Vec::new();
    let mut out = Vec::new();
    for (a, mesh) in objects.iter().enumerate() {
        for fa in 0..mesh.faces.len() {
            let pa = face_corners(mesh, fa, periodic);
            let (lo, hi) = bounding_box(&pa);
            let keep = |b: usize| b > a || (b == a && options.self_intersections);
            hash.candidates_into(lo, hi, 0, keep, &mut scratch, &mut candidates);
            for &(b, fb) in &candidates {
                if (b, fb) <= (a, fa) {
                    continue;
                }
                if a == b && mesh.faces[fa].iter().any(|v| mesh.faces[fb].contains(v)) {
                    continue;
                }
                let mut pb = face_corners(surfaces[b], fb, periodic);
                if let Some(bx) = periodic {
                    let shift = sub(bx.minimum_image(sub(pb[0], pa[0])), sub(pb[0], pa[0]));
                    for q in &mut pb {
                        *q = add(*q, shift);
                    }
                }
                if let Some(point) = triangle_triangle(&pa, &pb) {
                    out.push(Intersection {
                        surface_a: id(a),
                        face_a: fa,
                        surface_b: id(b),
                        face_b: fb,
                        point,
                    });
                    if options.limit > 0 && out.len() >= options.limit {
                        return Ok(out);
                    }
                }
            }
        }
    }
    Ok(out)
}

/// Errors with [`MechanicsError::SurfaceIntersection`] naming the first intersecting pair, if any.
pub fn check_no_intersection(
    objects: &[&TriMesh],
    walls: &[&TriMesh],
    options: &IntersectionOptions,
) -> Result<()> {
    let first = find_intersections(
        objects,
        walls,
        &IntersectionOptions {
            limit: 1,
            ..*options
        },
    )?;
    match first.first() {
        None => Ok(()),
        Some(i) => Err(MechanicsError::SurfaceIntersection {
            surface_a: i.surface_a,
            face_a: i.face_a,
            surface_b: i.surface_b,
            face_b: i.face_b,
            point: i.point,
        }),
    }
}

fn orient(a: [f64; 3], b: [f64; 3], c: [f64; 3], d: [f64; 3]) -> f64 {
    dot(cross(sub(b, a), sub(c, a)), sub(d, a))
}

/// A common point of triangles `t` and `s`, if they intersect (module docs).
pub fn triangle_triangle(t: &[[f64; 3]; 3], s: &[[f64; 3]; 3]) -> Option<[f64; 3]> {
    let ds = [
        orient(t[0], t[1], t[2], s[0]),
        orient(t[0], t[1], t[2], s[1]),
        orient(t[0], t[1], t[2], s[2]),
    ];
    if ds.iter().all(|&d| d > 0.0) || ds.iter().all(|&d| d < 0.0) {
        return None;
    }
    let dt = [
        orient(s[0], s[1], s[2], t[0]),
        orient(s[0], s[1], s[2], t[1]),
        orient(s[0], s[1], s[2], t[2]),
    ];
    if dt.iter().all(|&d| d > 0.0) || dt.iter().all(|&d| d < 0.0) {
        return None;
    }
    if ds.iter().all(|&d| d == 0.0) {
        return coplanar(t, s);
    }
    for k in 0..3 {
        if let Some(p) = segment_triangle(s[k], s[(k + 1) % 3], ds[k], ds[(k + 1) % 3], t) {
            return Some(p);
        }
        if let Some(p) = segment_triangle(t[k], t[(k + 1) % 3], dt[k], dt[(k + 1) % 3], s) {
            return Some(p);
        }
    }
    None
}

/// Where segment `pq`, with signed plane distances `dp`, `dq` (orientations) to triangle `t`'s plane,
/// meets `t`, if it does. A segment lying in the plane is left to the other edge tests.
fn segment_triangle(
    p: [f64; 3],
    q: [f64; 3],
    dp: f64,
    dq: f64,
    t: &[[f64; 3]; 3],
) -> Option<[f64; 3]> {
    if (dp > 0.0 && dq > 0.0) || (dp < 0.0 && dq < 0.0) || (dp == 0.0 && dq == 0.0) {
        return None;
    }
    let o = [
        orient(p, q, t[0], t[1]),
        orient(p, q, t[1], t[2]),
        orient(p, q, t[2], t[0]),
    ];
    let pos = o.iter().all(|&v| v >= 0.0);
    let neg = o.iter().all(|&v| v <= 0.0);
    if !(pos || neg) {
        return None;
    }
    let s = dp / (dp - dq);
    Some(add_scaled(p, s, sub(q, p)))
}

/// Coplanar triangles: edge-edge crossings and corner containment in the projection on the plane that drops
/// the dominant component of the normal.
fn coplanar(t: &[[f64; 3]; 3], s: &[[f64; 3]; 3]) -> Option<[f64; 3]> {
    let n = cross(sub(t[1], t[0]), sub(t[2], t[0]));
    let drop = (0..3)
        .max_by(|&i, &j| n[i].abs().total_cmp(&n[j].abs()))
        .unwrap_or(2);
    let (i, j) = match drop {
        0 => (1, 2),
        1 => (2, 0),
        _ => (0, 1),
    };
    let p2 = |x: [f64; 3]| [x[i], x[j]];
    let cross2 = |o: [f64; 2], a: [f64; 2], b: [f64; 2]| {
        (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
    };
    for a in 0..3 {
        for b in 0..3 {
            let (p, q) = (t[a], t[(a + 1) % 3]);
            let (r, u) = (s[b], s[(b + 1) % 3]);
            let (p2p, q2p, r2p, u2p) = (p2(p), p2(q), p2(r), p2(u));
            let d1 = cross2(r2p, u2p, p2p);
            let d2 = cross2(r2p, u2p, q2p);
            let d3 = cross2(p2p, q2p, r2p);
            let d4 = cross2(p2p, q2p, u2p);
            if ((d1 > 0.0 && d2 < 0.0) || (d1 < 0.0 && d2 > 0.0))
                && ((d3 > 0.0 && d4 < 0.0) || (d3 < 0.0 && d4 > 0.0))
            {
                let w = d1 / (d1 - d2);
                return Some(add_scaled(p, w, sub(q, p)));
            }
        }
    }
    let inside = |x: [f64; 3], tri: &[[f64; 3]; 3]| {
        let c = [
            cross2(p2(tri[0]), p2(tri[1]), p2(x)),
            cross2(p2(tri[1]), p2(tri[2]), p2(x)),
            cross2(p2(tri[2]), p2(tri[0]), p2(x)),
        ];
        c.iter().all(|&v| v >= 0.0) || c.iter().all(|&v| v <= 0.0)
    };
    s.iter()
        .find(|&&x| inside(x, t))
        .or_else(|| t.iter().find(|&&x| inside(x, s)))
        .copied()
}
