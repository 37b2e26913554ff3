//! Layer potentials and the velocity at arbitrary points off the surfaces (post-processing, flow fields).
//!
//! For `x0` in the ambient fluid the representation of eq. (3.4)-(3.5) without the factor `2/(1 + lb)` holds:
//! `u(x0) = u_inf(x0) - (1/(8 pi mu)) sum_q (N_q Delta f)(x0) + (1/(8 pi)) sum_q (1 - lb_q) (K_q u)(x0)`,
//! with the double layer now a regular (or near-singular) integral. The same adaptive quadrature as in the
//! dense assembly is used, so points close to a surface are integrated to the requested tolerance.

use super::error::{BimError, Result};
use super::geometry::Geometry;
use super::green::{GreensFunction, Mat3, stokeslet_free, stresslet_n_free};
use super::quadrature::NearField;
use super::system::{Scene, Solution};
use crate::mesh::vec3::{add, add_scaled, dist, sub};
use rayon::prelude::*;
use std::f64::consts::PI;

/// Visit the quadrature points of every triangle of object `k` for target `x0`, with the kernel split of
/// [`super::dense`]: `f(x - x0, phi, w, face, singular_part)`; in a periodic box near triangles are visited
/// twice, once for the free-space part and once for the smooth remainder.
fn visit_object<
    G: GreensFunction,
    F: FnMut(&super::geometry::Face, [f64; 3], [f64; 3], f64, Part),
>(
    geometry: &Geometry,
    green: &G,
    near: &NearField,
    k: usize,
    x0: [f64; 3],
    f: &mut F,
) {
    for face in &geometry.faces[k] {
        let c = face.corners;
        let d = sub(c[0], x0);
        let shift = sub(green.wrap(d), d);
        let corners = [add(c[0], shift), add(c[1], shift), add(c[2], shift)];
        let vertex = corners.iter().position(|p| dist(*p, x0) == 0.0);
        if vertex.is_some() || near.is_near(&corners, x0) {
            near.visit(&corners, face.area, x0, vertex, &mut |x, phi, w| {
                f(face, sub(x, x0), phi, w, Part::FreeSpace)
            });
            if !green.is_free_space() {
                near.visit_regular(&corners, face.area, &mut |x, phi, w| {
                    f(face, sub(x, x0), phi, w, Part::Remainder)
                });
            }
        } else {
            near.visit_regular(&corners, face.area, &mut |x, phi, w| {
                f(face, sub(x, x0), phi, w, Part::Full)
            });
        }
    }
}

/// Which part of the kernel a quadrature point is for.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Part {
    FreeSpace,
    Remainder,
    Full,
}

/// `int_{S_k} T_ijk(x - x0) n_k(x) dS(x)` at `x0` (no singularity subtraction; the triangles touching `x0`
/// contribute zero when `x0` is one of their vertices). For a closed surface and the free-space kernel this
/// is `-8 pi delta_ij` inside, `-4 pi delta_ij` on a smooth part of the surface and 0 outside.
pub fn double_layer_identity<G: GreensFunction>(
    geometry: &Geometry,
    green: &G,
    near: &NearField,
    k: usize,
    x0: [f64; 3],
) -> Mat3 {
    let mut acc = [[0.0; 3]; 3];
    visit_object(
        geometry,
        green,
        near,
        k,
        x0,
        &mut |face, r, _phi, w, part| {
            if crate::mesh::vec3::norm(r) == 0.0 {
                return;
            }
            let t = match part {
                Part::FreeSpace => stresslet_n_free(r, face.normal),
                Part::Full => green.stresslet_n(r, face.normal),
                Part::Remainder => match green.remainder(r, face.normal) {
                    Some((_, t)) => t,
                    None => return,
                },
            };
            for i in 0..3 {
                for j in 0..3 {
                    acc[i][j] += w * t[i][j];
                }
            }
        },
    );
    acc
}

/// Single layer `(N_k f)(x0)` and double layer `(K_k u)(x0)` of object `k` at an off-surface point.
pub fn layers_at<G: GreensFunction>(
    geometry: &Geometry,
    green: &G,
    near: &NearField,
    k: usize,
    f: &[[f64; 3]],
    u: Option<&[[f64; 3]]>,
    x0: [f64; 3],
) -> ([f64; 3], [f64; 3]) {
    let mut sl = [0.0; 3];
    let mut dl = [0.0; 3];
    let off = geometry.ranges[k].start;
    visit_object(
        geometry,
        green,
        near,
        k,
        x0,
        &mut |face, r, phi, w, part| {
            let (s, t) = match part {
                Part::FreeSpace => (
                    stokeslet_free(r),
                    u.map(|_| stresslet_n_free(r, face.normal)),
                ),
                Part::Full => (
                    green.stokeslet(r),
                    u.map(|_| green.stresslet_n(r, face.normal)),
                ),
                Part::Remainder => match green.remainder(r, face.normal) {
                    Some((s, t)) => (s, u.map(|_| t)),
                    None => return,
                },
            };
            let mut fx = [0.0; 3];
            let mut ux = [0.0; 3];
            for a in 0..3 {
                let v = face.vertices[a] - off;
                fx = add_scaled(fx, phi[a], f[v]);
                if let Some(u) = u {
                    ux = add_scaled(ux, phi[a], u[v]);
                }
            }
            for j in 0..3 {
                for i in 0..3 {
                    sl[j] += w * s[j][i] * fx[i];
                    if let Some(t) = &t {
                        dl[j] += w * t[i][j] * ux[i];
                    }
                }
            }
        },
    );
    (sl, dl)
}

/// The velocity at points in the ambient fluid for a solved scene, to the quadrature tolerance. `green`
/// must be the kernel of the scene's domain ([`super::green::FreeSpace`] or [`super::periodic::Periodic`]).
/// Points inside a closed object (in a periodic box: inside an image), or on a surface, are refused.
pub fn velocity_at_points<G: GreensFunction>(
    scene: &Scene<'_>,
    geometry: &Geometry,
    green: &G,
    solution: &Solution,
    points: &[[f64; 3]],
    tolerance: f64,
) -> Result<Vec<[f64; 3]>> {
    let near = NearField::from_tolerance(tolerance)?;
    for (i, p) in points.iter().enumerate() {
        if p.iter().any(|c| !c.is_finite()) {
            return Err(BimError::invalid(
                "points",
                format!("point {i} = {p:?}"),
                "finite coordinates",
            ));
        }
        for k in 0..geometry.n_objects() {
            if geometry.closed[k] {
                let (lo, hi) = geometry.bounding_box(k);
                let mid = crate::mesh::vec3::scale(add(lo, hi), 0.5);
                let q = add(mid, green.wrap(sub(*p, mid)));
                let w = geometry.winding_number(k, q);
                if w > 1e-6 {
                    return Err(BimError::invalid(
                        "points",
                        format!("point {i} = {p:?} (winding number {w:.3} w.r.t. object {k})"),
                        "points in the ambient fluid, outside every object and off its surface",
                    ));
                }
            }
        }
    }
    let mu = scene.viscosity;
    // Periodic zero-mode term -(1/V) sum_q (1 - lb_q) oint x (u . n) dS (module docs of `periodic`).
    let mut zero_mode = [0.0; 3];
    if let Some(v) = scene.box_volume() {
        for (k, obj) in scene.objects.iter().enumerate() {
            let w = if obj.kind.is_wall() {
                0.0
            } else {
                1.0 - obj.kind.lambda_bar()
            };
            if w == 0.0 {
                continue;
            }
            let off = geometry.ranges[k].start;
            for f in &geometry.faces[k] {
                let un: [f64; 3] = f
                    .vertices
                    .map(|i| crate::mesh::vec3::dot(solution.velocity[k][i - off], f.normal));
                let sx = add(add(f.corners[0], f.corners[1]), f.corners[2]);
                let mut acc = crate::mesh::vec3::scale(sx, un[0] + un[1] + un[2]);
                for a in 0..3 {
                    acc = add_scaled(acc, un[a], f.corners[a]);
                }
                zero_mode = add_scaled(zero_mode, -w * f.area / (12.0 * v), acc);
            }
        }
    }
    // Compensating sink of a net bubble flux (module docs of `periodic`, "A net flux"); zero otherwise.
    let sink = super::system::sink_velocity_at_points(scene, geometry, green, &near, points);
    Ok(points
        .par_iter()
        .zip(&sink)
        .map(|(&x0, e)| {
            let mut u = add(add(scene.imposed_velocity(geometry, x0), zero_mode), *e);
            for (k, obj) in scene.objects.iter().enumerate() {
                let lb = obj.kind.lambda_bar();
                let w_dl = if obj.kind.is_wall() { 0.0 } else { 1.0 - lb };
                let uk = (w_dl != 0.0).then_some(solution.velocity[k].as_slice());
                let (sl, dl) = layers_at(
                    geometry,
                    green,
                    &near,
                    k,
                    &solution.traction_jump[k],
                    uk,
                    x0,
                );
                u = add_scaled(u, -1.0 / (8.0 * PI * mu), sl);
                u = add_scaled(u, w_dl / (8.0 * PI), dl);
            }
            u
        })
        .collect())
}
