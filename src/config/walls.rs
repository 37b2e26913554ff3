//! Wall geometry against the domain: a channel needs a periodic box whose length along the channel axis is
//! its period and whose cross-section holds the duct; a plane wall either spans the box period or is a
//! finite patch inside one period. Then the wall mesh is built.

use super::error::{ConfigError, Result};
use super::scene::{Domain, WallGeometry, transverse_axes};
use super::units::Units;
use crate::mesh::vec3::cross;
use crate::mesh::{self, TriMesh};

const AXES: [&str; 3] = ["x", "y", "z"];

/// Checks that the wall at `path` fits the domain and builds its mesh (internal units).
pub fn wall_mesh(
    path: &str,
    geometry: &WallGeometry,
    domain: &Domain,
    units: &Units,
) -> Result<TriMesh> {
    let um = |x: f64| units.length_to_um(x);
    match *geometry {
        WallGeometry::Channel {
            axis,
            size,
            centre,
            edge_length,
        } => {
            let Some(l) = domain.lengths() else {
                return Err(ConfigError::conflict(
                    format!("{path}.kind"),
                    "a channel is periodic along its axis with the box length as period, so it needs \
                     [domain] kind = \"periodic\"",
                ));
            };
            let axes = transverse_axes(axis);
            for k in 0..2 {
                let (lo, hi) = (centre[k] - 0.5 * size[k], centre[k] + 0.5 * size[k]);
                let lk = l[axes[k]];
                if !(lo > 0.0 && hi < lk) {
                    return Err(ConfigError::invalid(
                        format!("{path}.size[{k}]"),
                        um(size[k]),
                        format!(
                            "the duct spans {} = {} .. {} um (centre {} um), which must lie strictly inside \
                             the box period 0 .. {} um along {}; the walls would otherwise meet their \
                             periodic images",
                            AXES[axes[k]],
                            um(lo),
                            um(hi),
                            um(centre[k]),
                            um(lk),
                            AXES[axes[k]]
                        ),
                    ));
                }
            }
            let shortest = size[0].min(size[1]).min(l[axis]);
            if edge_length > 0.5 * shortest {
                return Err(ConfigError::invalid(
                    format!("{path}.edge_length"),
                    um(edge_length),
                    format!(
                        "must be at most half the shortest side of the duct and of its period ({} um), so \
                         that every side has at least two triangle edges",
                        um(0.5 * shortest)
                    ),
                ));
            }
        }
        WallGeometry::Plane {
            normal,
            offset,
            size,
            centre,
            spans_period,
            edge_length,
        } => {
            let axes = transverse_axes(normal.axis);
            if let Some(l) = domain.lengths() {
                if !(0.0..l[normal.axis]).contains(&offset) {
                    return Err(ConfigError::invalid(
                        format!("{path}.offset"),
                        um(offset),
                        format!(
                            "the plane must lie in the box: 0 <= offset < {} um along {}",
                            um(l[normal.axis]),
                            AXES[normal.axis]
                        ),
                    ));
                }
                if !spans_period {
                    for k in 0..2 {
                        let lk = l[axes[k]];
                        let (lo, hi) = (centre[k] - 0.5 * size[k], centre[k] + 0.5 * size[k]);
                        if !(lo >= 0.0 && hi <= lk) {
                            return Err(ConfigError::invalid(
                                format!("{path}.size[{k}]"),
                                um(size[k]),
                                format!(
                                    "a finite patch spans {} = {} .. {} um, which must lie within the box \
                                     period 0 .. {} um; give size = the box lengths ({} um) for a wall that \
                                     spans the box",
                                    AXES[axes[k]],
                                    um(lo),
                                    um(hi),
                                    um(lk),
                                    um(lk)
                                ),
                            ));
                        }
                    }
                }
            }
            let shortest = size[0].min(size[1]);
            if edge_length > 0.5 * shortest {
                return Err(ConfigError::invalid(
                    format!("{path}.edge_length"),
                    um(edge_length),
                    format!(
                        "must be at most half the shortest side of the patch ({} um)",
                        um(0.5 * shortest)
                    ),
                ));
            }
        }
    }
    let built = match *geometry {
        WallGeometry::Channel {
            axis,
            size,
            centre,
            edge_length,
        } => {
            let period = domain.lengths().map_or(0.0, |l| l[axis]);
            mesh::channel(period, size[0], size[1], centre, edge_length).map(|m| axis_x_to(m, axis))
        }
        WallGeometry::Plane {
            normal,
            offset,
            size,
            centre,
            edge_length,
            ..
        } => {
            let axes = transverse_axes(normal.axis);
            let mut origin = [0.0; 3];
            origin[normal.axis] = offset;
            let mut u = [0.0; 3];
            let mut v = [0.0; 3];
            for k in 0..2 {
                origin[axes[k]] = centre[k] - 0.5 * size[k];
            }
            u[axes[0]] = size[0];
            v[axes[1]] = size[1];
            // The mesh normal is u x v / |u x v|; swap u and v if that is not the wall's `normal`.
            let n = cross(u, v);
            let (u, v) = if (n[normal.axis] > 0.0) == normal.positive {
                (u, v)
            } else {
                (v, u)
            };
            mesh::plane_patch(origin, u, v, edge_length)
        }
    };
    built.map_err(|source| ConfigError::Mesh {
        field: path.to_string(),
        source,
    })
}

/// Maps a channel built along x (with its cross-section in y, z) to one along `axis`, with the generated
/// y and z going to the two other axes in increasing order. An odd permutation of the coordinates
/// (axis y: x <-> y) mirrors the mesh, so its faces are reversed to keep the normals pointing into the
/// duct.
fn axis_x_to(mut m: TriMesh, axis: usize) -> TriMesh {
    if axis == 0 {
        return m;
    }
    let t = transverse_axes(axis);
    for p in &mut m.vertices {
        let mut q = [0.0; 3];
        q[axis] = p[0];
        q[t[0]] = p[1];
        q[t[1]] = p[2];
        *p = q;
    }
    // The permutation (0 -> axis, 1 -> t0, 2 -> t1) is even for axis z (cyclic) and odd for axis y.
    if axis == 1 {
        for f in &mut m.faces {
            f.swap(1, 2);
        }
    }
    m
}
