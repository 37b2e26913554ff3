//! The `Dense` backend: single- and double-layer matrices assembled by accurate quadrature.
//!
//! Row block `t` (3 rows) holds the velocity at target vertex `t`, column block `s` (3 columns) the density at
//! source vertex `s`. Per target and triangle the quadrature of [`super::quadrature`] is used: singular on
//! the target's own triangles, adaptive near it, regular far away. With a periodic Green's function the
//! triangle is first shifted to its image nearest the target; near triangles then get the free-space kernel
//! by the accurate quadrature plus the smooth remainder by the regular rule.
//!
//! The double layer on the target's own surface is singularity-subtracted:
//! `K u(x0) = int (u(x) - u(x0)) T n dS + c u(x0)` with `c delta_ij = PV int T_ijk n_k dS`
//! ([`super::green::GreensFunction::double_layer_self`]). On the triangles that touch the target,
//! `T(x - x0) n = 0` exactly because `(x - x0) . n = 0` on a flat triangle, so they contribute nothing.

use super::error::{BimError, Result};
use super::geometry::Geometry;
use super::green::{GreensFunction, Mat3, stokeslet_free, stresslet_n_free};
use super::operator::LayerOperator;
use super::quadrature::NearField;
use crate::mesh::vec3::{add, sub};
use rayon::prelude::*;
use std::ops::Range;

/// Memory limit of the dense backend's two matrices, in GiB.
pub const DENSE_LIMIT_GIB: f64 = 8.0;

/// Assembled single- and double-layer matrices (`3 N x 3 N`, row-major).
#[derive(Clone, Debug)]
pub struct Dense {
    n: usize,
    ranges: Vec<Range<usize>>,
    single: Vec<f64>,
    double: Vec<f64>,
}

impl Dense {
    /// Assemble both matrices for `geometry` with Green's function `green` and quadrature policy `near`.
    /// `double_layer[q]` says whether object `q`'s double layer is needed (its columns are zero otherwise).
    pub fn assemble<G: GreensFunction>(
        geometry: &Geometry,
        green: &G,
        near: &NearField,
        double_layer: &[bool],
    ) -> Result<Self> {
        let n = geometry.n_vertices();
        let gib = 2.0 * (3 * n) as f64 * (3 * n) as f64 * 8.0 / (1u64 << 30) as f64;
        if gib > DENSE_LIMIT_GIB {
            return Err(BimError::TooLarge {
                vertices: n,
                gib,
                limit_gib: DENSE_LIMIT_GIB,
            });
        }
        let cols = 3 * n;
        let mut single = vec![0.0; 9 * n * n];
        let mut double = vec![0.0; 9 * n * n];
        single
            .par_chunks_mut(3 * cols)
            .zip(double.par_chunks_mut(3 * cols))
            .enumerate()
            .for_each(|(t, (srow, drow))| {
                assemble_row(geometry, green, near, double_layer, t, srow, drow);
            });
        Ok(Self {
            n,
            ranges: geometry.ranges.clone(),
            single,
            double,
        })
    }

    /// The single-layer matrix (row-major `3N x 3N`).
    pub fn single_matrix(&self) -> &[f64] {
        &self.single
    }

    /// The double-layer matrix (row-major `3N x 3N`).
    pub fn double_matrix(&self) -> &[f64] {
        &self.double
    }

    fn apply(&self, m: &[f64], x: &[[f64; 3]], weights: &[f64], out: &mut [[f64; 3]]) {
        let cols = 3 * self.n;
        let flat: &[f64] = x.as_flattened();
        out.par_iter_mut().enumerate().for_each(|(t, o)| {
            for (j, oj) in o.iter_mut().enumerate() {
                let row = &m[(3 * t + j) * cols..(3 * t + j + 1) * cols];
                let mut acc = 0.0;
                for (q, r) in self.ranges.iter().enumerate() {
                    let w = weights[q];
                    if w == 0.0 {
                        continue;
                    }
                    let s: f64 = row[3 * r.start..3 * r.end]
                        .iter()
                        .zip(&flat[3 * r.start..3 * r.end])
                        .map(|(a, b)| a * b)
                        .sum();
                    acc += w * s;
                }
                *oj = acc;
            }
        });
    }
}

impl LayerOperator for Dense {
    fn n_vertices(&self) -> usize {
        self.n
    }
    fn single_layer(&self, f: &[[f64; 3]], weights: &[f64], out: &mut [[f64; 3]]) {
        self.apply(&self.single, f, weights, out);
    }
    fn double_layer(&self, u: &[[f64; 3]], weights: &[f64], out: &mut [[f64; 3]]) {
        self.apply(&self.double, u, weights, out);
    }
}

/// Add `w phi_a M` to column block `s` of a 3-row block.
#[inline]
fn scatter(row: &mut [f64], cols: usize, s: usize, m: &Mat3) {
    for (j, mj) in m.iter().enumerate() {
        let r = &mut row[j * cols + 3 * s..j * cols + 3 * s + 3];
        for (ri, mi) in r.iter_mut().zip(mj) {
            *ri += mi;
        }
    }
}

#[inline]
fn axpy(acc: &mut Mat3, w: f64, m: &Mat3) {
    for (a, b) in acc.iter_mut().zip(m) {
        for (x, y) in a.iter_mut().zip(b) {
            *x += w * y;
        }
    }
}

/// The integrals of one target against every triangle: three single- and three double-layer blocks per face.
fn assemble_row<G: GreensFunction>(
    geometry: &Geometry,
    green: &G,
    near: &NearField,
    double_layer: &[bool],
    t: usize,
    srow: &mut [f64],
    drow: &mut [f64],
) {
    let cols = 3 * geometry.n_vertices();
    let x0 = geometry.positions[t];
    let k = geometry.object_of(t);
    let mut diag = [[0.0; 3]; 3];
    for (q, faces) in geometry.faces.iter().enumerate() {
        let want_dl = double_layer[q];
        for face in faces {
            let vertex = if q == k {
                face.vertices.iter().position(|&v| v == t)
            } else {
                None
            };
            // Shift the triangle to the image nearest the target (identity in free space).
            let c = face.corners;
            let (corners, centroid) = if green.is_free_space() {
                (c, face.centroid)
            } else {
                let d = sub(face.centroid, x0);
                let shift = sub(green.wrap(d), d);
                (
                    [add(c[0], shift), add(c[1], shift), add(c[2], shift)],
                    add(face.centroid, shift),
                )
            };
            let mut sl = [[[0.0; 3]; 3]; 3];
            let mut dl = [[[0.0; 3]; 3]; 3];
            let n = face.normal;
            if vertex.is_some() || near.is_near_centroid(centroid, face.radius, x0) {
                near.visit(&corners, face.area, x0, vertex, &mut |x, phi, w| {
                    let r = sub(x, x0);
                    let s = stokeslet_free(r);
                    for a in 0..3 {
                        axpy(&mut sl[a], w * phi[a], &s);
                    }
                    if want_dl && vertex.is_none() {
                        let tn = stresslet_n_free(r, n);
                        for a in 0..3 {
                            axpy(&mut dl[a], w * phi[a], &tn);
                        }
                    }
                });
                if !green.is_free_space() {
                    near.visit_regular(&corners, face.area, &mut |x, phi, w| {
                        if let Some((s, tn)) = green.remainder(sub(x, x0), n) {
                            for a in 0..3 {
                                axpy(&mut sl[a], w * phi[a], &s);
                                if want_dl {
                                    axpy(&mut dl[a], w * phi[a], &tn);
                                }
                            }
                        }
                    });
                }
            } else if green.is_free_space() {
                far_free_space(near, &corners, face.area, x0, n, want_dl, &mut sl, &mut dl);
            } else {
                near.visit_regular(&corners, face.area, &mut |x, phi, w| {
                    let r = sub(x, x0);
                    let s = green.stokeslet(r);
                    for a in 0..3 {
                        axpy(&mut sl[a], w * phi[a], &s);
                    }
                    if want_dl {
                        let tn = green.stresslet_n(r, n);
                        for a in 0..3 {
                            axpy(&mut dl[a], w * phi[a], &tn);
                        }
                    }
                });
            }
            for a in 0..3 {
                scatter(srow, cols, face.vertices[a], &sl[a]);
            }
            if want_dl {
                for a in 0..3 {
                    scatter(drow, cols, face.vertices[a], &dl[a]);
                    if q == k {
                        axpy(&mut diag, -1.0, &dl[a]);
                    }
                }
            }
        }
    }
    if double_layer[k] && geometry.closed[k] {
        let c = green.double_layer_self(geometry.volumes[k]);
        for (j, dj) in diag.iter_mut().enumerate() {
            dj[j] += c;
        }
        scatter(drow, cols, t, &diag);
    }
}

/// The regular rule on a far triangle with the free-space kernels, accumulating the symmetric blocks with
/// the six independent entries only.
#[allow(clippy::too_many_arguments)]
#[inline]
fn far_free_space(
    near: &NearField,
    corners: &[[f64; 3]; 3],
    area: f64,
    x0: [f64; 3],
    n: [f64; 3],
    want_dl: bool,
    sl: &mut [Mat3; 3],
    dl: &mut [Mat3; 3],
) {
    // acc[a] = [xx, yy, zz, xy, xz, yz, diag-part 1/r] for the Stokeslet; the stresslet's r r (r.n)/r^5 alike.
    let mut s_acc = [[0.0f64; 7]; 3];
    let mut t_acc = [[0.0f64; 6]; 3];
    near.visit_regular(corners, area, &mut |x, phi, w| {
        let r = sub(x, x0);
        let r2 = r[0] * r[0] + r[1] * r[1] + r[2] * r[2];
        let ri = 1.0 / r2.sqrt();
        let ri3 = ri / r2;
        let rr = [
            r[0] * r[0],
            r[1] * r[1],
            r[2] * r[2],
            r[0] * r[1],
            r[0] * r[2],
            r[1] * r[2],
        ];
        let tc = -6.0 * (r[0] * n[0] + r[1] * n[1] + r[2] * n[2]) * ri3 / r2;
        for a in 0..3 {
            let wa = w * phi[a];
            let ws = wa * ri3;
            for m in 0..6 {
                s_acc[a][m] += ws * rr[m];
            }
            s_acc[a][6] += wa * ri;
            if want_dl {
                let wt = wa * tc;
                for m in 0..6 {
                    t_acc[a][m] += wt * rr[m];
                }
            }
        }
    });
    let sym = |v: &[f64]| -> Mat3 { [[v[0], v[3], v[4]], [v[3], v[1], v[5]], [v[4], v[5], v[2]]] };
    for a in 0..3 {
        let mut m = sym(&s_acc[a]);
        for (i, mi) in m.iter_mut().enumerate() {
            mi[i] += s_acc[a][6];
        }
        axpy(&mut sl[a], 1.0, &m);
        if want_dl {
            axpy(&mut dl[a], 1.0, &sym(&t_acc[a]));
        }
    }
}
