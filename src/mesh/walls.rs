//! Wall meshes: an open planar patch and a rectangular channel (four walls forming a duct) that is periodic
//! along its axis.
//!
//! Normal convention for walls: the faces are counter-clockwise seen from the fluid, so the normal
//! `(x1 - x0) x (x2 - x0)` points INTO the fluid region. This is the same rule as for cells and drops, whose
//! outward normal also points into the suspending fluid: every surface in a scene has its normal pointing into
//! the suspending fluid, and the boundary integral code treats a wall as a surface with that normal.
//!
//! Both generators use a structured grid of right triangles: each grid cell (at most `edge_length` on each
//! side, as close to it as the lengths allow) is split along one diagonal, the diagonal direction alternating
//! in a checkerboard so that the mesh has no preferred direction. Angles are 45-45-90 for square cells.

use super::TriMesh;
use super::error::{MeshError, Result, require_positive};
use super::vec3::{add, cross, norm, scale};

/// Largest number of vertices a wall generator will build; a smaller `edge_length` is refused.
pub const MAX_WALL_VERTICES: usize = 4_000_000;

/// Number of segments for a side of `length` at target `edge_length` (at least 1).
fn segments(length: f64, edge_length: f64) -> usize {
    ((length / edge_length) * (1.0 - 1e-12)).ceil().max(1.0) as usize
}

fn check_size(n: usize, edge_length: f64) -> Result<()> {
    if n > MAX_WALL_VERTICES {
        Err(MeshError::invalid(
            "edge_length",
            edge_length,
            format!(
                "would give {n} vertices, more than the limit {MAX_WALL_VERTICES}; use a larger edge length"
            ),
        ))
    } else {
        Ok(())
    }
}

/// Triangles of the grid cell with corners a = (i, j), b = (i+1, j), c = (i+1, j+1), d = (i, j+1),
/// counter-clockwise when a -> b -> c -> d is counter-clockwise, split along a-c or b-d by parity.
fn split_cell(a: usize, b: usize, c: usize, d: usize, parity: bool) -> [[usize; 3]; 2] {
    if parity {
        [[a, b, c], [a, c, d]]
    } else {
        [[a, b, d], [b, c, d]]
    }
}

/// An open planar parallelogram `origin + s u + t v`, `s, t` in `[0, 1]`, meshed with edges of at most
/// `edge_length` along `u` and `v` (`ceil(|u|/h)` by `ceil(|v|/h)` cells, each split into two triangles).
///
/// The normal is `u x v / |u x v|`: choose the order of `u` and `v` so that it points into the fluid (see the
/// module doc). Vertex `(i, j)` (step i along u, j along v) has index `j (n_u + 1) + i`. Lengths in the
/// caller's units. Errors for non-finite input, zero or parallel `u` and `v`, or a non-positive or too small
/// `edge_length`.
pub fn plane_patch(
    origin: [f64; 3],
    u: [f64; 3],
    v: [f64; 3],
    edge_length: f64,
) -> Result<TriMesh> {
    require_positive("edge_length", edge_length)?;
    if !origin.iter().all(|x| x.is_finite()) {
        return Err(MeshError::invalid(
            "origin",
            format!("{origin:?}"),
            "must be finite",
        ));
    }
    let (lu, lv) = (norm(u), norm(v));
    if !(lu.is_finite() && lu > 0.0) {
        return Err(MeshError::invalid(
            "u",
            format!("{u:?}"),
            "must be a finite nonzero vector",
        ));
    }
    if !(lv.is_finite() && lv > 0.0) {
        return Err(MeshError::invalid(
            "v",
            format!("{v:?}"),
            "must be a finite nonzero vector",
        ));
    }
    let sin_angle = norm(cross(u, v)) / (lu * lv);
    if sin_angle < 1e-3 {
        return Err(MeshError::invalid(
            "v",
            format!("{v:?}"),
            format!("must not be parallel to u = {u:?} (sine of their angle is {sin_angle:e})"),
        ));
    }
    let nu = segments(lu, edge_length);
    let nv = segments(lv, edge_length);
    check_size((nu + 1).saturating_mul(nv + 1), edge_length)?;
    let mut vertices = Vec::with_capacity((nu + 1) * (nv + 1));
    for j in 0..=nv {
        for i in 0..=nu {
            let s = i as f64 / nu as f64;
            let t = j as f64 / nv as f64;
            vertices.push(add(origin, add(scale(u, s), scale(v, t))));
        }
    }
    let id = |i: usize, j: usize| j * (nu + 1) + i;
    let mut faces = Vec::with_capacity(2 * nu * nv);
    for j in 0..nv {
        for i in 0..nu {
            let tri = split_cell(
                id(i, j),
                id(i + 1, j),
                id(i + 1, j + 1),
                id(i, j + 1),
                (i + j) % 2 == 0,
            );
            faces.extend_from_slice(&tri);
        }
    }
    Ok(TriMesh::new(vertices, faces))
}

/// Layout of a [`channel`] mesh, for code that needs to find the two periodic ends.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ChannelLayout {
    /// Number of segments along the axis (even, at least 2).
    pub n_axial: usize,
    /// Number of vertices around the perimeter of one cross-section.
    pub n_perimeter: usize,
    /// Segments along the width (y) walls.
    pub n_width: usize,
    /// Segments along the height (z) walls.
    pub n_height: usize,
}

impl ChannelLayout {
    /// Layout of the channel that [`channel`] builds for these arguments (same rounding).
    pub fn new(length: f64, width: f64, height: f64, edge_length: f64) -> Self {
        let mut n_axial = segments(length, edge_length).max(2);
        n_axial += n_axial % 2;
        let n_width = segments(width, edge_length);
        let n_height = segments(height, edge_length);
        Self {
            n_axial,
            n_perimeter: 2 * (n_width + n_height),
            n_width,
            n_height,
        }
    }

    /// Vertex index of perimeter point `k` at axial station `i` (`i` in `0..=n_axial`): `i n_perimeter + k`.
    /// The vertex `(n_axial, k)` at `x = length` is the periodic image of `(0, k)` at `x = 0`.
    pub fn vertex(&self, i: usize, k: usize) -> usize {
        i * self.n_perimeter + k
    }
}

/// A rectangular duct of four walls along the x axis, periodic in x with period `length`: x in
/// `[0, length]`, y in `[centre[0] - width/2, centre[0] + width/2]`, z in `[centre[1] - height/2,
/// centre[1] + height/2]`.
///
/// The mesh is one open tube (Euler characteristic 0) with shared vertices along the four corner lines. It is
/// open at `x = 0` and `x = length`, and the two end cross-sections carry the same (y, z) points, so that
/// copies translated by `length` tile the periodic box seamlessly (vertex `(n_axial, k)` is the image of
/// `(0, k)`; see [`ChannelLayout`]). The grid has `n_axial` (even, so the checkerboard of diagonals is itself
/// periodic) axial segments of `length/n_axial <= edge_length`, and each wall side is split into segments of
/// at most `edge_length`. Normals point INTO the duct, the fluid region (module doc). Lengths in the
/// caller's units.
pub fn channel(
    length: f64,
    width: f64,
    height: f64,
    centre: [f64; 2],
    edge_length: f64,
) -> Result<TriMesh> {
    require_positive("length", length)?;
    require_positive("width", width)?;
    require_positive("height", height)?;
    require_positive("edge_length", edge_length)?;
    if !centre.iter().all(|x| x.is_finite()) {
        return Err(MeshError::invalid(
            "centre",
            format!("{centre:?}"),
            "must be finite",
        ));
    }
    let lay = ChannelLayout::new(length, width, height, edge_length);
    check_size(
        (lay.n_axial + 1).saturating_mul(lay.n_perimeter),
        edge_length,
    )?;
    let (y0, z0) = (centre[0] - 0.5 * width, centre[1] - 0.5 * height);
    let (y1, z1) = (centre[0] + 0.5 * width, centre[1] + 0.5 * height);
    // Perimeter counter-clockwise seen from +x (y right, z up): bottom, right, top, left.
    let mut ring: Vec<[f64; 2]> = Vec::with_capacity(lay.n_perimeter);
    let (ny, nz) = (lay.n_width, lay.n_height);
    for k in 0..ny {
        ring.push([y0 + width * k as f64 / ny as f64, z0]);
    }
    for k in 0..nz {
        ring.push([y1, z0 + height * k as f64 / nz as f64]);
    }
    for k in 0..ny {
        ring.push([y1 - width * k as f64 / ny as f64, z1]);
    }
    for k in 0..nz {
        ring.push([y0, z1 - height * k as f64 / nz as f64]);
    }
    let np = lay.n_perimeter;
    let mut vertices = Vec::with_capacity((lay.n_axial + 1) * np);
    for i in 0..=lay.n_axial {
        // The last station is exactly `length`, not an accumulated sum.
        let x = if i == lay.n_axial {
            length
        } else {
            length * i as f64 / lay.n_axial as f64
        };
        for p in &ring {
            vertices.push([x, p[0], p[1]]);
        }
    }
    let mut faces = Vec::with_capacity(2 * lay.n_axial * np);
    for i in 0..lay.n_axial {
        for k in 0..np {
            let kn = (k + 1) % np;
            // With a = (i, k), b = (i + 1, k), c = (i + 1, k + 1), d = (i, k + 1), the order a -> b -> c -> d
            // is counter-clockwise seen from inside the duct (axis x cross perimeter tangent points inward).
            let tri = split_cell(
                lay.vertex(i, k),
                lay.vertex(i + 1, k),
                lay.vertex(i + 1, kn),
                lay.vertex(i, kn),
                (i + k) % 2 == 0,
            );
            faces.extend_from_slice(&tri);
        }
    }
    Ok(TriMesh::new(vertices, faces))
}

/// Pairs `(a, b)` of vertices that are periodic images across the two ends of an open mesh along coordinate
/// `axis` (0, 1, 2): `a` on the low end (coordinate = the mesh minimum), `b` on the high end (minimum +
/// `period`), with the other two coordinates equal to within `tol`. Errors if an end vertex has no image.
pub fn periodic_seam_pairs(
    mesh: &TriMesh,
    axis: usize,
    period: f64,
    tol: f64,
) -> Result<Vec<(usize, usize)>> {
    if axis > 2 {
        return Err(MeshError::invalid(
            "axis",
            axis,
            "must be 0 (x), 1 (y) or 2 (z)",
        ));
    }
    require_positive("period", period)?;
    require_positive("tol", tol)?;
    let lo = mesh
        .vertices
        .iter()
        .map(|v| v[axis])
        .fold(f64::INFINITY, f64::min);
    let low: Vec<usize> = (0..mesh.vertices.len())
        .filter(|&i| (mesh.vertices[i][axis] - lo).abs() <= tol)
        .collect();
    let high: Vec<usize> = (0..mesh.vertices.len())
        .filter(|&i| (mesh.vertices[i][axis] - lo - period).abs() <= tol)
        .collect();
    let (p, q) = ((axis + 1) % 3, (axis + 2) % 3);
    let mut pairs = Vec::with_capacity(low.len());
    let mut taken = vec![false; high.len()];
    for &a in &low {
        let va = mesh.vertices[a];
        let m = high.iter().enumerate().position(|(j, &b)| {
            let vb = mesh.vertices[b];
            !taken[j] && (va[p] - vb[p]).abs() <= tol && (va[q] - vb[q]).abs() <= tol
        });
        match m {
            Some(j) => {
                taken[j] = true;
                pairs.push((a, high[j]));
            }
            None => {
                return Err(MeshError::invalid(
                    "period",
                    period,
                    format!(
                        "vertex {a} at {va:?} has no periodic image one period away along axis {axis} (tolerance {tol:e})"
                    ),
                ));
            }
        }
    }
    if let Some(j) = taken.iter().position(|&t| !t) {
        let b = high[j];
        return Err(MeshError::invalid(
            "period",
            period,
            format!(
                "vertex {b} at {:?} on the high end has no image on the low end",
                mesh.vertices[b]
            ),
        ));
    }
    Ok(pairs)
}
