//! Small helpers for 3-vectors stored as `[f64; 3]`, shared by every module.
//!
//! Bulk data in hemobim is `Vec<[f64; 3]>`; these functions keep arithmetic on such points short and
//! allocation-free. They are plain Euclidean operations with no units of their own.

/// The sum `a + b`.
#[inline]
pub fn add(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

/// The difference `a - b`.
#[inline]
pub fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// The product `s a` of a scalar and a vector.
#[inline]
pub fn scale(a: [f64; 3], s: f64) -> [f64; 3] {
    [s * a[0], s * a[1], s * a[2]]
}

/// `a + s b` (the BLAS axpy pattern).
#[inline]
pub fn add_scaled(a: [f64; 3], s: f64, b: [f64; 3]) -> [f64; 3] {
    [a[0] + s * b[0], a[1] + s * b[1], a[2] + s * b[2]]
}

/// The negation `-a`.
#[inline]
pub fn neg(a: [f64; 3]) -> [f64; 3] {
    [-a[0], -a[1], -a[2]]
}

/// The dot product `a . b`.
#[inline]
pub fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// The cross product `a x b` (right-handed).
#[inline]
pub fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// The squared Euclidean norm `|a|^2`.
#[inline]
pub fn norm2(a: [f64; 3]) -> f64 {
    dot(a, a)
}

/// The Euclidean norm `|a|`.
#[inline]
pub fn norm(a: [f64; 3]) -> f64 {
    dot(a, a).sqrt()
}

/// The distance `|a - b|`.
#[inline]
pub fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    norm(sub(a, b))
}

/// The unit vector `a/|a|`, or `None` when `|a|` is zero or not finite.
#[inline]
pub fn normalize(a: [f64; 3]) -> Option<[f64; 3]> {
    let n = norm(a);
    if n > 0.0 && n.is_finite() {
        Some(scale(a, 1.0 / n))
    } else {
        None
    }
}

/// The matrix-vector product `m a` for a row-major 3x3 matrix `m` (`m[i]` is row i).
#[inline]
pub fn mat_vec(m: [[f64; 3]; 3], a: [f64; 3]) -> [f64; 3] {
    [dot(m[0], a), dot(m[1], a), dot(m[2], a)]
}

/// The angle in radians, in `[0, pi]`, between two nonzero vectors, computed as `atan2(|a x b|, a . b)`,
/// which stays accurate for nearly parallel vectors (unlike `acos`).
#[inline]
pub fn angle_between(a: [f64; 3], b: [f64; 3]) -> f64 {
    norm(cross(a, b)).atan2(dot(a, b))
}

#[cfg(test)]
mod tests {
    use super::{angle_between, cross, dot, norm, normalize};

    #[test]
    fn cross_is_right_handed_and_orthogonal() {
        let ex = [1.0, 0.0, 0.0];
        let ey = [0.0, 1.0, 0.0];
        assert_eq!(cross(ex, ey), [0.0, 0.0, 1.0]);
        let a = [0.3, -1.2, 2.5];
        let b = [-0.7, 0.4, 1.1];
        let c = cross(a, b);
        // Exact arithmetic gives zero; each product is O(1) so round-off is a few ulp.
        assert!(dot(a, c).abs() < 1e-14 && dot(b, c).abs() < 1e-14);
    }

    #[test]
    fn normalize_and_angle() {
        assert!(normalize([0.0; 3]).is_none());
        let u = normalize([3.0, 4.0, 0.0]).unwrap();
        assert!((norm(u) - 1.0).abs() < 1e-15);
        let ang = angle_between([1.0, 0.0, 0.0], [1.0, 1.0, 0.0]);
        assert!((ang - std::f64::consts::FRAC_PI_4).abs() < 1e-15);
    }
}
