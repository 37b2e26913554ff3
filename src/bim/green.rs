//! Green's functions of the boundary integral equation, free space and (later) periodic.
//!
//! Conventions (DESIGN.md section 3): `S_ij(r) = delta_ij/r + r_i r_j/r^3` and
//! `T_ijk(r) = -6 r_i r_j r_k/r^5`, without the `1/(8 pi mu)` prefactor. In the boundary integrals the argument
//! is `r = x - x0`, source minus target, so that `(K u)_j(x0) = int u_i T_ijk(x - x0) n_k dS(x)`.

use crate::mesh::vec3::dot;

/// A 3x3 matrix, row-major.
pub type Mat3 = [[f64; 3]; 3];

/// A Stokes Green's function pair (Stokeslet, stresslet) as used by the dense assembly.
///
/// The kernels split into the free-space part, singular at `r = 0` and integrated by the near-field
/// quadrature, and a smooth remainder (zero in free space), integrated by point quadrature.
pub trait GreensFunction: Sync {
    /// The displacement used for `r` (the minimum image in a periodic box, `r` itself in free space).
    fn wrap(&self, r: [f64; 3]) -> [f64; 3];
    /// Full Stokeslet `S(r)` at a wrapped displacement `r != 0`.
    fn stokeslet(&self, r: [f64; 3]) -> Mat3;
    /// Full stresslet contracted with a normal, `T_ijk(r) n_k`, at a wrapped displacement `r != 0`.
    fn stresslet_n(&self, r: [f64; 3], n: [f64; 3]) -> Mat3;
    /// Smooth remainders `(S - S_free, (T - T_free) n)` at a wrapped `r`, or `None` in free space.
    fn remainder(&self, r: [f64; 3], n: [f64; 3]) -> Option<(Mat3, Mat3)>;
    /// The principal-value self-integral `int_{S} T_ijk(x - x0) n_k dS(x) = c delta_ij` for `x0` on a closed
    /// surface enclosing volume `enclosed`; returns `c` (`-4 pi` in free space).
    fn double_layer_self(&self, enclosed: f64) -> f64;
    /// Whether this is the free-space kernel.
    fn is_free_space(&self) -> bool;
}

/// The free-space Green's functions.
#[derive(Clone, Copy, Debug, Default)]
pub struct FreeSpace;

/// Free-space Stokeslet `S_ij(r) = delta_ij/r + r_i r_j/r^3`.
#[inline]
pub fn stokeslet_free(r: [f64; 3]) -> Mat3 {
    let r2 = dot(r, r);
    let ri = 1.0 / r2.sqrt();
    let ri3 = ri / r2;
    let mut s = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            s[i][j] = r[i] * r[j] * ri3;
        }
        s[i][i] += ri;
    }
    s
}

/// Free-space stresslet contracted with `n`: `T_ijk(r) n_k = -6 r_i r_j (r . n)/r^5`.
#[inline]
pub fn stresslet_n_free(r: [f64; 3], n: [f64; 3]) -> Mat3 {
    let r2 = dot(r, r);
    let c = -6.0 * dot(r, n) / (r2 * r2 * r2.sqrt());
    let mut t = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            t[i][j] = c * r[i] * r[j];
        }
    }
    t
}

impl GreensFunction for FreeSpace {
    fn wrap(&self, r: [f64; 3]) -> [f64; 3] {
        r
    }
    fn stokeslet(&self, r: [f64; 3]) -> Mat3 {
        stokeslet_free(r)
    }
    fn stresslet_n(&self, r: [f64; 3], n: [f64; 3]) -> Mat3 {
        stresslet_n_free(r, n)
    }
    fn remainder(&self, _r: [f64; 3], _n: [f64; 3]) -> Option<(Mat3, Mat3)> {
        None
    }
    fn double_layer_self(&self, _enclosed: f64) -> f64 {
        -4.0 * std::f64::consts::PI
    }
    fn is_free_space(&self) -> bool {
        true
    }
}
