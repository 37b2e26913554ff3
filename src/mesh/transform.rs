//! Rigid transforms and scaling of a mesh, in place: translation, rotation about the origin or a centre,
//! uniform scaling; and rotation matrices from an axis and an angle (Rodrigues' formula).
//!
//! Rotation matrices are row-major `[[f64; 3]; 3]` acting on column vectors: `x' = R x`, `x'_i = sum_j
//! R[i][j] x_j`.

use super::TriMesh;
use super::error::{MeshError, Result};
use super::vec3::{add, mat_vec, normalize, sub};

impl TriMesh {
    /// Moves every vertex by `d` (length units).
    pub fn translate(&mut self, d: [f64; 3]) {
        for v in &mut self.vertices {
            *v = add(*v, d);
        }
    }

    /// Scales every vertex position about the origin by the factor `s` (area scales by `s^2`, volume by
    /// `s^3`). A factor `s <= 0` would collapse or invert the mesh; [`TriMesh::try_scale`] refuses it.
    pub fn scale(&mut self, s: f64) {
        for v in &mut self.vertices {
            *v = [s * v[0], s * v[1], s * v[2]];
        }
    }

    /// [`TriMesh::scale`] after checking that `s` is finite and positive.
    pub fn try_scale(&mut self, s: f64) -> Result<()> {
        if !(s.is_finite() && s > 0.0) {
            return Err(MeshError::invalid(
                "scale",
                s,
                "the scale factor must be a finite number > 0",
            ));
        }
        self.scale(s);
        Ok(())
    }

    /// Rotates every vertex about the origin, `x -> R x`. `r` should be a proper rotation (orthogonal with
    /// determinant 1; see [`is_rotation`]); any other matrix deforms the mesh.
    pub fn rotate(&mut self, r: [[f64; 3]; 3]) {
        for v in &mut self.vertices {
            *v = mat_vec(r, *v);
        }
    }

    /// Rotates every vertex about `centre`, `x -> centre + R (x - centre)`.
    pub fn rotate_about(&mut self, r: [[f64; 3]; 3], centre: [f64; 3]) {
        for v in &mut self.vertices {
            *v = add(centre, mat_vec(r, sub(*v, centre)));
        }
    }
}

/// The rotation by `angle` radians about `axis` (right-hand rule; the axis need not be unit length), by
/// Rodrigues' formula `R = cos a I + sin a [k]x + (1 - cos a) k k^T` with `k = axis/|axis|`.
/// A zero or non-finite axis gives the identity; use [`try_rotation_from_axis_angle`] to get an error.
pub fn rotation_from_axis_angle(axis: [f64; 3], angle: f64) -> [[f64; 3]; 3] {
    try_rotation_from_axis_angle(axis, angle).unwrap_or([
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, 0.0, 1.0],
    ])
}

/// [`rotation_from_axis_angle`] with errors for a zero or non-finite axis and a non-finite angle.
pub fn try_rotation_from_axis_angle(axis: [f64; 3], angle: f64) -> Result<[[f64; 3]; 3]> {
    let k = normalize(axis).ok_or_else(|| {
        MeshError::invalid(
            "axis",
            format!("{axis:?}"),
            "the rotation axis must be a finite nonzero vector",
        )
    })?;
    if !angle.is_finite() {
        return Err(MeshError::invalid(
            "angle",
            angle,
            "the rotation angle must be finite (radians)",
        ));
    }
    let (s, c) = angle.sin_cos();
    let t = 1.0 - c;
    let [x, y, z] = k;
    Ok([
        [c + t * x * x, t * x * y - s * z, t * x * z + s * y],
        [t * y * x + s * z, c + t * y * y, t * y * z - s * x],
        [t * z * x - s * y, t * z * y + s * x, c + t * z * z],
    ])
}

/// True when `r` is orthogonal with determinant +1 to within `tol` in every entry of `R R^T - I` and in the
/// determinant.
pub fn is_rotation(r: [[f64; 3]; 3], tol: f64) -> bool {
    for i in 0..3 {
        for j in 0..3 {
            let d: f64 = (0..3).map(|k| r[i][k] * r[j][k]).sum();
            let e = if i == j { 1.0 } else { 0.0 };
            if (d - e).abs() > tol || d.is_nan() {
                return false;
            }
        }
    }
    let det = r[0][0] * (r[1][1] * r[2][2] - r[1][2] * r[2][1])
        - r[0][1] * (r[1][0] * r[2][2] - r[1][2] * r[2][0])
        + r[0][2] * (r[1][0] * r[2][1] - r[1][1] * r[2][0]);
    (det - 1.0).abs() <= tol
}
