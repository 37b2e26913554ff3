//! The layer-potential operator trait that the backends implement.

/// Single- and double-layer potentials of all objects, evaluated at all vertices.
///
/// Densities and results are per vertex in the global numbering of [`super::geometry::Geometry`]; results
/// are overwritten. No `1/(8 pi mu)` or `1/(8 pi)` prefactors are included.
pub trait LayerOperator: Sync {
    /// Total number of vertices (targets and sources).
    fn n_vertices(&self) -> usize;

    /// `out(x0) = sum_q w_q (N_q f)(x0)` with `(N_q f)_j(x0) = int_{S_q} f_i(x) S_ij(x - x0) dS(x)`, linear
    /// elements. `weights[q]` = 0 skips object `q`.
    fn single_layer(&self, f: &[[f64; 3]], weights: &[f64], out: &mut [[f64; 3]]);

    /// `out(x0) = sum_q w_q (K_q u)(x0)` with the principal-value double layer
    /// `(K_q u)_j(x0) = int_{S_q} u_i(x) T_ijk(x - x0) n_k(x) dS(x)` (source minus target, DESIGN.md section 3),
    /// linear elements, singularity subtracted on the target's own surface. `weights[q]` = 0 skips object `q`.
    fn double_layer(&self, u: &[[f64; 3]], weights: &[f64], out: &mut [[f64; 3]]);

    /// [`LayerOperator::single_layer`] to a relative accuracy `accuracy` (0: the operator's full accuracy),
    /// for inexact GMRES ([`super::gmres::gmres_relaxed`]). A backend may use a cheaper far field when
    /// `accuracy` is larger than its tolerance; the default is the full-accuracy product.
    fn single_layer_relaxed(
        &self,
        f: &[[f64; 3]],
        weights: &[f64],
        out: &mut [[f64; 3]],
        accuracy: f64,
    ) {
        let _ = accuracy;
        self.single_layer(f, weights, out);
    }

    /// [`LayerOperator::double_layer`] to a relative accuracy `accuracy` (as
    /// [`LayerOperator::single_layer_relaxed`]).
    fn double_layer_relaxed(
        &self,
        u: &[[f64; 3]],
        weights: &[f64],
        out: &mut [[f64; 3]],
        accuracy: f64,
    ) {
        let _ = accuracy;
        self.double_layer(u, weights, out);
    }
}
