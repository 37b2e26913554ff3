//! Mesh generators: icosphere, ellipsoid, spheroid, Evans-Fung discocyte, planar wall patch and periodic
//! rectangular channel.
//!
//! Closed shapes are centred at the origin with counter-clockwise (outward) faces. The icosphere is built by
//! repeated 1-to-4 subdivision of the regular icosahedron with projection of the new vertices to the sphere;
//! the other closed shapes are maps of it.

use std::collections::HashMap;

use super::TriMesh;
use super::error::{MeshError, Result, require_positive};
use super::vec3::{add, normalize, scale};

pub use super::walls::{ChannelLayout, channel, periodic_seam_pairs, plane_patch};

/// The largest icosphere subdivision level (40962 vertices, 81920 faces).
pub const MAX_LEVEL: u32 = 6;

fn check_level(level: u32) -> Result<()> {
    if level > MAX_LEVEL {
        Err(MeshError::invalid(
            "level",
            level,
            format!("subdivision level must be 0..={MAX_LEVEL} (12 .. 40962 vertices)"),
        ))
    } else {
        Ok(())
    }
}

/// The unit icosphere at subdivision `level`: `10 * 4^level + 2` vertices on the unit sphere,
/// `20 * 4^level` faces.
fn unit_icosphere(level: u32) -> TriMesh {
    icosahedral_subdivision(level, true)
}

/// The regular icosahedron (vertices on the unit sphere) subdivided `level` times, each triangle into four.
/// With `project_midpoints` every new vertex is projected onto the unit sphere as it is made (the icosphere);
/// without, the midpoints stay on the flat faces (a uniform triangular lattice on each face). Vertex order
/// and faces are the same either way: the first `10 * 4^(l-1) + 2` vertices are those of level `l - 1`.
pub(crate) fn icosahedral_subdivision(level: u32, project_midpoints: bool) -> TriMesh {
    let t = (1.0 + 5.0_f64.sqrt()) / 2.0;
    let raw = [
        [-1.0, t, 0.0],
        [1.0, t, 0.0],
        [-1.0, -t, 0.0],
        [1.0, -t, 0.0],
        [0.0, -1.0, t],
        [0.0, 1.0, t],
        [0.0, -1.0, -t],
        [0.0, 1.0, -t],
        [t, 0.0, -1.0],
        [t, 0.0, 1.0],
        [-t, 0.0, -1.0],
        [-t, 0.0, 1.0],
    ];
    let mut vertices: Vec<[f64; 3]> = raw.iter().map(|&p| unit(p)).collect();
    let mut faces: Vec<[usize; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for _ in 0..level {
        let mut midpoint: HashMap<(usize, usize), usize> =
            HashMap::with_capacity(faces.len() * 3 / 2);
        let mut mid = |a: usize, b: usize, vertices: &mut Vec<[f64; 3]>| -> usize {
            let key = (a.min(b), a.max(b));
            *midpoint.entry(key).or_insert_with(|| {
                let m = scale(add(vertices[a], vertices[b]), 0.5);
                vertices.push(if project_midpoints { unit(m) } else { m });
                vertices.len() - 1
            })
        };
        let mut next = Vec::with_capacity(faces.len() * 4);
        for &[a, b, c] in &faces {
            let ab = mid(a, b, &mut vertices);
            let bc = mid(b, c, &mut vertices);
            let ca = mid(c, a, &mut vertices);
            next.push([a, ab, ca]);
            next.push([b, bc, ab]);
            next.push([c, ca, bc]);
            next.push([ab, bc, ca]);
        }
        faces = next;
    }
    TriMesh::new(vertices, faces)
}

fn unit(p: [f64; 3]) -> [f64; 3] {
    // Never zero: icosahedron vertices and midpoints of their (non-antipodal) pairs.
    normalize(p).unwrap_or(p)
}

/// An icosphere of the given `radius` centred at the origin: the regular icosahedron subdivided `level`
/// times (each triangle into four), new vertices projected onto the sphere.
///
/// `level` is 0..=6 (12, 42, 162, 642, 2562, 10242, 40962 vertices); `radius` is a length in the caller's
/// (dimensionless) units. Area and enclosed volume converge to `4 pi R^2` and `4/3 pi R^3` at second order in
/// the edge length. Errors name `level` or `radius` when out of range.
pub fn icosphere(level: u32, radius: f64) -> Result<TriMesh> {
    check_level(level)?;
    require_positive("radius", radius)?;
    let mut m = unit_icosphere(level);
    for v in &mut m.vertices {
        *v = scale(*v, radius);
    }
    Ok(m)
}

/// An ellipsoid with the given semi-axes along x, y and z, centred at the origin: the icosphere of `level`
/// mapped by `(x, y, z) -> (a x, b y, c z)`. The map keeps the vertices on the exact surface and the
/// orientation outward; for axis ratios far from 1 the triangles stretch by the same ratio.
pub fn ellipsoid(level: u32, semi_axes: [f64; 3]) -> Result<TriMesh> {
    check_level(level)?;
    for (k, &a) in semi_axes.iter().enumerate() {
        if !(a.is_finite() && a > 0.0) {
            return Err(MeshError::invalid(
                "semi_axes",
                format!("{semi_axes:?} (component {k} = {a})"),
                "every semi-axis must be a finite number > 0",
            ));
        }
    }
    let mut m = unit_icosphere(level);
    for v in &mut m.vertices {
        *v = [
            v[0] * semi_axes[0],
            v[1] * semi_axes[1],
            v[2] * semi_axes[2],
        ];
    }
    Ok(m)
}

/// A spheroid with symmetry axis z: equatorial semi-axis `equatorial` (x and y) and polar semi-axis `polar`
/// (z); prolate when `polar > equatorial`, oblate when smaller. It is [`ellipsoid`] with semi-axes
/// `[equatorial, equatorial, polar]`.
pub fn spheroid(level: u32, equatorial: f64, polar: f64) -> Result<TriMesh> {
    require_positive("equatorial", equatorial)?;
    require_positive("polar", polar)?;
    ellipsoid(level, [equatorial, equatorial, polar])
}

/// Blend weight of the conformal polar map that [`discocyte`] used before its mesh was rebuilt (0 = plain
/// `rho = R sin u`, 1 = conformal); kept for [`discocyte_with_weight`] comparisons.
pub const DISCOCYTE_CONFORMAL_WEIGHT: f64 = 0.5;

/// The Evans-Fung discocyte of radius `radius` (the rim radius R, a length), symmetry axis z, centred at the
/// origin (see the module [`super::discocyte`](mod@super::discocyte) for the profile and for how the mesh is
/// built: a flat-face icosahedral lattice with a valence-5 vertex at each pole, projected to the sphere and
/// mapped onto the exact surface by a polar map that is conformal wherever a valence-5 vertex lies).
///
/// Same connectivity as [`icosphere`] of the same `level`; every vertex lies on the exact surface;
/// orientation is outward. Errors name `level` (0..=6) or `radius` (> 0).
pub fn discocyte(level: u32, radius: f64) -> Result<TriMesh> {
    check_level(level)?;
    require_positive("radius", radius)?;
    Ok(super::discocyte::evans_fung_mesh(level, radius))
}

/// The icosphere of `level` mapped onto the Evans-Fung discocyte by the polar map `t(u)` that blends the
/// identity (weight `1 - beta`) with the conformal map (weight `beta`, in `[0, 1]`): a vertex at polar angle
/// `u` (from the nearer pole) goes to `rho = R sin t(u)`, `z = +-(R/2) cos t P(sin^2 t)`, same azimuth. The
/// identity squashes the rim triangles by `P(1)/2 = 0.54`; the conformal map keeps the icosphere's angles
/// but thins the rim. This was [`discocyte`] (with `beta` = [`DISCOCYTE_CONFORMAL_WEIGHT`]) before the mesh
/// was rebuilt; the bending study keeps it for comparison.
pub fn discocyte_with_weight(level: u32, radius: f64, beta: f64) -> Result<TriMesh> {
    check_level(level)?;
    require_positive("radius", radius)?;
    if !(0.0..=1.0).contains(&beta) {
        return Err(MeshError::invalid(
            "beta",
            beta,
            "the conformal blend weight must lie in [0, 1]",
        ));
    }
    let map = super::discocyte::PolarMap::new(beta);
    let mut m = unit_icosphere(level);
    for v in &mut m.vertices {
        let rxy = (v[0] * v[0] + v[1] * v[1]).sqrt();
        let u = rxy.atan2(v[2].abs());
        let t = map.map(u);
        let (rho, z) = super::discocyte::profile(t, radius);
        let (cx, cy) = if rxy > 0.0 {
            (v[0] / rxy, v[1] / rxy)
        } else {
            (0.0, 0.0)
        };
        *v = [rho * cx, rho * cy, z.copysign(v[2])];
    }
    Ok(m)
}
