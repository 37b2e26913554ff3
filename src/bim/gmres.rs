//! Restarted GMRES (Saad and Schultz 1986), matrix-free, with right preconditioning.
//!
//! Solves `A x = b` for a linear map given as a closure, minimising `|b - A x|` over the Krylov space of
//! `A M^{-1}` with Arnoldi (modified Gram-Schmidt) and Givens rotations. Right preconditioning keeps the
//! monitored residual the true one. Convergence is declared when `|b - A x| <= tol |b|`; after each restart
//! the true residual is recomputed.
//!
//! **Inexact (relaxed) products** ([`gmres_relaxed`]). Simoncini and Szyld (2003, SIAM J. Sci. Comput. 25,
//! 454) and Bouras and Fraysse (2005, SIAM J. Matrix Anal. Appl. 26, 660) show that the product of step `k`
//! may carry a relative error `eps_k ~ tol/|r_{k-1}|` (with `|r_{k-1}|` the relative residual estimate
//! before the step) while the attainable residual stays at `tol`: errors committed once the residual is small
//! are damped by the small component of the solution that the later Krylov vectors carry. The operator is
//! asked for `eps_k = min(max_accuracy, tol/|r_{k-1}|)`. Convergence is never declared on the inexact
//! estimate: every restart (and the final check) recomputes the true residual `b - A x` with a full-accuracy
//! product (`accuracy = 0`), and only that is compared with `tol` and reported.

use super::error::{BimError, Result};

/// Options of the GMRES solve.
#[derive(Clone, Copy, Debug)]
pub struct GmresOptions {
    /// Requested relative residual `|b - A x|/|b|`.
    pub tolerance: f64,
    /// Krylov dimension before a restart.
    pub restart: usize,
    /// Total iteration limit.
    pub max_iterations: usize,
}

impl Default for GmresOptions {
    fn default() -> Self {
        Self {
            tolerance: 1e-8,
            restart: 60,
            max_iterations: 1000,
        }
    }
}

/// Outcome of a converged GMRES solve.
#[derive(Clone, Debug)]
pub struct GmresReport {
    /// Iterations (operator applications inside Arnoldi).
    pub iterations: usize,
    /// Relative residual estimate after each iteration (true residual at restarts).
    pub residuals: Vec<f64>,
    /// Final true relative residual (full-accuracy product).
    pub residual: f64,
    /// Relative accuracy requested for the product of each inner iteration (0: full accuracy); all zero
    /// without relaxation.
    pub accuracies: Vec<f64>,
}

/// Relaxation of the product accuracy in [`gmres_relaxed`] (module docs).
#[derive(Clone, Copy, Debug)]
pub struct Relaxation {
    /// Largest relative accuracy ever requested of the operator.
    pub max_accuracy: f64,
}

/// The inner product of GMRES's Krylov vectors, and the reduction it needs across a distributed vector:
/// [`SerialDot`] on one process; the distributed solver's per-object partial sums across ranks
/// (`crate::parallel::gmres::ObjectInnerProduct`) over each rank's owned unknowns. Every Arnoldi
/// coefficient, norm and residual of [`gmres_with`] goes through it, so the same iteration runs serially
/// and over ranks.
pub trait InnerProduct {
    /// The error of a failed reduction (and of GMRES itself, which reports [`BimError`]s through it).
    type Error: From<BimError>;

    /// `sum_i a_i b_i` over the whole (possibly distributed) vector; `a` and `b` are this process's parts.
    fn dot(&mut self, a: &[f64], b: &[f64]) -> std::result::Result<f64, Self::Error>;

    /// The Euclidean norm `sqrt(dot(a, a))`.
    fn norm(&mut self, a: &[f64]) -> std::result::Result<f64, Self::Error> {
        Ok(self.dot(a, a)?.sqrt())
    }

    /// The largest Krylov dimension worth building for a local part of length `n_local`: the restart
    /// length is capped by it (a Krylov space of a dimension-`n` system has at most `n` directions). The
    /// serial product caps at `max(n_local, 1)`; a distributed one must give the same cap on every rank.
    fn krylov_cap(&self, n_local: usize) -> usize;
}

/// The serial inner product: `sum_i a_i b_i` in index order.
#[derive(Clone, Copy, Debug, Default)]
pub struct SerialDot;

impl InnerProduct for SerialDot {
    type Error = BimError;

    fn dot(&mut self, a: &[f64], b: &[f64]) -> Result<f64> {
        Ok(a.iter().zip(b).map(|(x, y)| x * y).sum())
    }

    fn krylov_cap(&self, n_local: usize) -> usize {
        n_local.max(1)
    }
}

/// Solve `A x = b` from the initial guess in `x`. `apply(v, out)` sets `out = A v`; `precond(v, out)` sets
/// `out = M^{-1} v`. Returns an error naming the residual if the iteration limit is hit.
pub fn gmres<A, P>(
    mut apply: A,
    precond: P,
    b: &[f64],
    x: &mut [f64],
    options: &GmresOptions,
) -> Result<GmresReport>
where
    A: FnMut(&[f64], &mut [f64]),
    P: FnMut(&[f64], &mut [f64]),
{
    gmres_relaxed(|v, out, _| apply(v, out), precond, b, x, options, None)
}

/// [`gmres`] with inexact products: `apply(v, out, eps)` sets `out = A v` to a relative accuracy `eps`
/// (`eps = 0`: full accuracy). With `relaxation = None` every product is asked for full accuracy. The
/// convergence test and the reported residual use full-accuracy products only (module docs).
pub fn gmres_relaxed<A, P>(
    mut apply: A,
    mut precond: P,
    b: &[f64],
    x: &mut [f64],
    options: &GmresOptions,
    relaxation: Option<Relaxation>,
) -> Result<GmresReport>
where
    A: FnMut(&[f64], &mut [f64], f64),
    P: FnMut(&[f64], &mut [f64]),
{
    gmres_with(
        &mut SerialDot,
        |v, out, eps| {
            apply(v, out, eps);
            Ok(())
        },
        |v, out| {
            precond(v, out);
            Ok(())
        },
        b,
        x,
        options,
        relaxation,
    )
}

/// Restarted GMRES over the inner product `ip` (module docs): solves `apply(x) = b` with right
/// preconditioner `precond`, the operator asked for the relative accuracy of each product as in
/// [`gmres_relaxed`] (`0`: full accuracy; always `0` without `relaxation`). `b` and `x` are this process's
/// parts of the vectors; `apply` and `precond` map local parts to local parts (a distributed operator
/// communicates inside them) and may fail with `ip`'s error, which stops the solve. With [`SerialDot`] this
/// is [`gmres_relaxed`].
#[allow(clippy::too_many_arguments)]
pub fn gmres_with<I, A, P>(
    ip: &mut I,
    mut apply: A,
    mut precond: P,
    b: &[f64],
    x: &mut [f64],
    options: &GmresOptions,
    relaxation: Option<Relaxation>,
) -> std::result::Result<GmresReport, I::Error>
where
    I: InnerProduct,
    A: FnMut(&[f64], &mut [f64], f64) -> std::result::Result<(), I::Error>,
    P: FnMut(&[f64], &mut [f64]) -> std::result::Result<(), I::Error>,
{
    let n = b.len();
    let o = options;
    if !(o.tolerance > 0.0 && o.tolerance < 1.0) {
        return Err(BimError::invalid(
            "gmres tolerance",
            o.tolerance,
            "a relative residual in (0, 1)",
        )
        .into());
    }
    if o.restart == 0 || o.max_iterations == 0 {
        return Err(BimError::invalid(
            "gmres restart/max_iterations",
            format!("{}/{}", o.restart, o.max_iterations),
            "both at least 1",
        )
        .into());
    }
    let bnorm = ip.norm(b)?;
    let mut residuals = Vec::new();
    let mut accuracies = Vec::new();
    if bnorm == 0.0 {
        x.iter_mut().for_each(|v| *v = 0.0);
        return Ok(GmresReport {
            iterations: 0,
            residuals,
            residual: 0.0,
            accuracies,
        });
    }
    let m = o.restart.min(ip.krylov_cap(n));
    let mut v: Vec<Vec<f64>> = vec![vec![0.0; n]; m + 1];
    let mut h = vec![vec![0.0; m]; m + 1];
    let mut cs = vec![0.0; m];
    let mut sn = vec![0.0; m];
    let mut g = vec![0.0; m + 1];
    let mut z = vec![0.0; n];
    let mut w = vec![0.0; n];
    let mut r = vec![0.0; n];
    let mut iterations = 0;
    loop {
        // True residual r = b - A x, full accuracy.
        apply(x, &mut r, 0.0)?;
        for (ri, bi) in r.iter_mut().zip(b) {
            *ri = bi - *ri;
        }
        let beta = ip.norm(&r)?;
        let rel = beta / bnorm;
        residuals.push(rel);
        if !rel.is_finite() {
            return Err(BimError::NotConverged {
                iterations,
                residual: rel,
                tolerance: o.tolerance,
                max_iterations: o.max_iterations,
            }
            .into());
        }
        if rel <= o.tolerance {
            return Ok(GmresReport {
                iterations,
                residuals,
                residual: rel,
                accuracies,
            });
        }
        if iterations >= o.max_iterations {
            return Err(BimError::NotConverged {
                iterations,
                residual: rel,
                tolerance: o.tolerance,
                max_iterations: o.max_iterations,
            }
            .into());
        }
        for (vi, ri) in v[0].iter_mut().zip(&r) {
            *vi = ri / beta;
        }
        g.iter_mut().for_each(|x| *x = 0.0);
        g[0] = beta;
        let mut k_used = 0;
        for k in 0..m {
            // The residual estimate before this step (relative), for the relaxed accuracy.
            let before = g[k].abs() / bnorm;
            let eps = match relaxation {
                Some(rl) => (o.tolerance / before.max(o.tolerance)).min(rl.max_accuracy),
                None => 0.0,
            };
            accuracies.push(eps);
            precond(&v[k], &mut z)?;
            apply(&z, &mut w, eps)?;
            iterations += 1;
            for i in 0..=k {
                let hik = ip.dot(&w, &v[i])?;
                h[i][k] = hik;
                for (wj, vj) in w.iter_mut().zip(&v[i]) {
                    *wj -= hik * vj;
                }
            }
            let hk1 = ip.norm(&w)?;
            h[k + 1][k] = hk1;
            if hk1 > 0.0 {
                for (vj, wj) in v[k + 1].iter_mut().zip(&w) {
                    *vj = wj / hk1;
                }
            }
            for i in 0..k {
                let t = cs[i] * h[i][k] + sn[i] * h[i + 1][k];
                h[i + 1][k] = -sn[i] * h[i][k] + cs[i] * h[i + 1][k];
                h[i][k] = t;
            }
            let den = h[k][k].hypot(h[k + 1][k]);
            cs[k] = if den == 0.0 { 1.0 } else { h[k][k] / den };
            sn[k] = if den == 0.0 { 0.0 } else { h[k + 1][k] / den };
            h[k][k] = den;
            h[k + 1][k] = 0.0;
            g[k + 1] = -sn[k] * g[k];
            g[k] *= cs[k];
            k_used = k + 1;
            let est = g[k + 1].abs() / bnorm;
            residuals.push(est);
            tracing::trace!(iteration = iterations, residual = est, "gmres");
            if est <= o.tolerance || hk1 == 0.0 || iterations >= o.max_iterations {
                break;
            }
        }
        // Back substitution for y, then x += M^{-1} V y.
        let mut y = vec![0.0; k_used];
        for i in (0..k_used).rev() {
            let mut s = g[i];
            for j in i + 1..k_used {
                s -= h[i][j] * y[j];
            }
            y[i] = if h[i][i] != 0.0 { s / h[i][i] } else { 0.0 };
        }
        w.iter_mut().for_each(|x| *x = 0.0);
        for (yi, vi) in y.iter().zip(&v) {
            for (wj, vj) in w.iter_mut().zip(vi) {
                *wj += yi * vj;
            }
        }
        precond(&w, &mut z)?;
        for (xi, zi) in x.iter_mut().zip(&z) {
            *xi += zi;
        }
        // Drop the estimate of the last inner step: the true residual of the restart follows.
        residuals.pop();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn norm(a: &[f64]) -> f64 {
        a.iter().map(|x| x * x).sum::<f64>().sqrt()
    }

    #[test]
    fn solves_a_nonsymmetric_system_with_restarts() {
        // A = I + 0.5 R/sqrt(n) with R uniform in [-1, 1]: well conditioned, non-symmetric. The exact
        // solution is known, so the error is bounded by cond(A) times the residual tolerance.
        let n = 157;
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let a: Vec<f64> = (0..n * n)
            .map(|k| {
                let d = if k / n == k % n { 1.0 } else { 0.0 };
                d + 0.5 * rng.gen_range(-1.0..1.0) / (n as f64).sqrt()
            })
            .collect();
        let x_true: Vec<f64> = (0..n).map(|_| rng.gen_range(-1.0..1.0)).collect();
        let mut b = vec![0.0; n];
        for i in 0..n {
            b[i] = (0..n).map(|j| a[i * n + j] * x_true[j]).sum();
        }
        let mut x = vec![0.0; n];
        let opts = GmresOptions {
            tolerance: 1e-10,
            restart: 10,
            max_iterations: 500,
        };
        let rep = gmres(
            |v, out| {
                for i in 0..n {
                    out[i] = (0..n).map(|j| a[i * n + j] * v[j]).sum();
                }
            },
            |v, out| out.copy_from_slice(v),
            &b,
            &mut x,
            &opts,
        )
        .unwrap();
        assert!(rep.residual <= 1e-10);
        let err = x
            .iter()
            .zip(&x_true)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        // cond(A) <= (1 + 0.5 sqrt(3)... ) / (1 - ...): a few; 1e-8 leaves a wide margin.
        assert!(err < 1e-8, "error {err}");
    }

    #[test]
    fn relaxed_products_still_reach_the_true_residual() {
        // The same well-conditioned system, but every product A v is perturbed by a random vector of
        // relative size eps (the accuracy GMRES asked for). The relaxation theory (module docs) bounds the
        // residual gap by about tol; the reported residual is a full-accuracy one and must meet tol, and the
        // later products must indeed have been relaxed (eps grows as the residual falls).
        let n = 157;
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let a: Vec<f64> = (0..n * n)
            .map(|k| {
                let d = if k / n == k % n { 1.0 } else { 0.0 };
                d + 0.5 * rng.gen_range(-1.0..1.0) / (n as f64).sqrt()
            })
            .collect();
        let b: Vec<f64> = (0..n).map(|_| rng.gen_range(-1.0..1.0)).collect();
        let mut x = vec![0.0; n];
        let opts = GmresOptions {
            tolerance: 1e-9,
            restart: 40,
            max_iterations: 500,
        };
        let mut noise = ChaCha8Rng::seed_from_u64(12);
        let rep = gmres_relaxed(
            |v, out, eps| {
                for i in 0..n {
                    out[i] = (0..n).map(|j| a[i * n + j] * v[j]).sum();
                }
                let scale = eps * norm(v) / (n as f64).sqrt();
                for o in out.iter_mut() {
                    *o += scale * noise.gen_range(-1.0..1.0);
                }
            },
            |v, out| out.copy_from_slice(v),
            &b,
            &mut x,
            &opts,
            Some(Relaxation { max_accuracy: 1e-2 }),
        )
        .unwrap();
        assert!(rep.residual <= 1e-9, "true residual {}", rep.residual);
        let mut r = b.clone();
        for i in 0..n {
            r[i] -= (0..n).map(|j| a[i * n + j] * x[j]).sum::<f64>();
        }
        assert!(norm(&r) / norm(&b) <= 1e-9);
        let loosest = rep.accuracies.iter().fold(0.0, |m: f64, e| m.max(*e));
        assert!(
            loosest >= 1e-4,
            "products were not relaxed: {:?}",
            rep.accuracies
        );
    }

    #[test]
    fn reports_non_convergence() {
        // A rotation by 90 degrees in pairs: GMRES makes no progress with restart 1.
        let n = 4;
        let apply = |v: &[f64], out: &mut [f64]| {
            out[0] = -v[1];
            out[1] = v[0];
            out[2] = -v[3];
            out[3] = v[2];
        };
        let b = vec![1.0, 0.0, 1.0, 0.0];
        let mut x = vec![0.0; n];
        let opts = GmresOptions {
            tolerance: 1e-10,
            restart: 1,
            max_iterations: 20,
        };
        let err = gmres(apply, |v, o| o.copy_from_slice(v), &b, &mut x, &opts).unwrap_err();
        assert!(matches!(err, BimError::NotConverged { .. }), "{err}");
    }
}
