//! Restarted GMRES with distributed vectors: the algorithm of [`crate::bim::gmres`] (Saad and Schultz
//! 1986; Arnoldi with modified Gram-Schmidt, Givens rotations, right preconditioning) over each rank's owned
//! unknowns, with every inner product reduced across ranks as per-object partial sums added in global
//! object order ([`ObjectInnerProduct`]), so that the iteration does not depend on the partition.

use std::ops::Range;

use hemobim_fmm::comm::Comm;

use super::Result;
use crate::bim::{BimError, GmresOptions, GmresReport};

/// The inner product of vectors over this rank's owned unknowns: per owned object the partial sum in
/// unknown order; the partials of all objects all-gathered (pure data movement: each rank sends its owned
/// objects' partials, `8 n_owned_objects (size - 1)` bytes) and added in global object order on every rank.
pub struct ObjectInnerProduct<'c> {
    comm: &'c dyn Comm,
    /// Per owned object, in object order: its unknowns in the local vector.
    blocks: Vec<Range<usize>>,
    /// Objects owned by each rank (contiguous blocks in rank order).
    per_rank: Vec<usize>,
    send: Vec<f64>,
    mine: Vec<f64>,
    partial: Vec<f64>,
    reductions: usize,
}

impl<'c> ObjectInnerProduct<'c> {
    /// `blocks[i]`: the local unknowns of this rank's `i`-th owned object (objects in global order);
    /// `per_rank[r]`: the number of objects rank `r` owns (the same on every rank).
    pub fn new(comm: &'c dyn Comm, blocks: Vec<Range<usize>>, per_rank: Vec<usize>) -> Self {
        let n_objects = per_rank.iter().sum();
        Self {
            comm,
            mine: vec![0.0; blocks.len()],
            send: Vec::with_capacity(blocks.len() * comm.size()),
            blocks,
            per_rank,
            partial: vec![0.0; n_objects],
            reductions: 0,
        }
    }

    /// `a . b` over all ranks (a collective).
    pub fn dot(&mut self, a: &[f64], b: &[f64]) -> Result<f64> {
        for (p, r) in self.mine.iter_mut().zip(&self.blocks) {
            *p = a[r.clone()]
                .iter()
                .zip(&b[r.clone()])
                .map(|(x, y)| x * y)
                .sum();
        }
        let size = self.comm.size();
        if size > 1 {
            self.send.clear();
            for _ in 0..size {
                self.send.extend_from_slice(&self.mine);
            }
            let counts = vec![self.mine.len(); size];
            self.comm
                .all_to_all_v_f64(&self.send, &counts, &mut self.partial, &self.per_rank)?;
        } else {
            self.partial.copy_from_slice(&self.mine);
        }
        self.reductions += 1;
        Ok(self.partial.iter().sum())
    }

    /// `|a|` over all ranks.
    pub fn norm(&mut self, a: &[f64]) -> Result<f64> {
        Ok(self.dot(a, a)?.sqrt())
    }

    /// Reductions (collectives) so far.
    pub fn reductions(&self) -> usize {
        self.reductions
    }
}

/// Solves `A x = b` from the initial guess in `x` (owned unknowns; a collective: every rank calls it with
/// its part). `apply(v, out)` sets `out = A v` and `precond(v, out)` `out = M^{-1} v` (both collectives;
/// their errors stop the solve on every rank). Convergence when `|b - A x| <= tol |b|`, as
/// [`crate::bim::gmres`]; every rank takes the same decisions, since the norms are the same on every rank.
pub fn gmres<A, P>(
    ip: &mut ObjectInnerProduct<'_>,
    mut apply: A,
    mut precond: P,
    b: &[f64],
    x: &mut [f64],
    options: &GmresOptions,
) -> Result<GmresReport>
where
    A: FnMut(&[f64], &mut [f64]) -> Result<()>,
    P: FnMut(&[f64], &mut [f64]) -> Result<()>,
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
    if bnorm == 0.0 {
        x.iter_mut().for_each(|v| *v = 0.0);
        return Ok(GmresReport {
            iterations: 0,
            residuals,
            residual: 0.0,
            accuracies: Vec::new(),
        });
    }
    // The Krylov dimension must not depend on the local length: use the restart length alone.
    let m = o.restart;
    let mut v: Vec<Vec<f64>> = vec![vec![0.0; n]; m + 1];
    let mut h = vec![vec![0.0; m]; m + 1];
    let mut cs = vec![0.0; m];
    let mut sn = vec![0.0; m];
    let mut g = vec![0.0; m + 1];
    let mut z = vec![0.0; n];
    let mut w = vec![0.0; n];
    let mut r = vec![0.0; n];
    let mut iterations = 0;
    let not_converged = |iterations, residual| BimError::NotConverged {
        iterations,
        residual,
        tolerance: o.tolerance,
        max_iterations: o.max_iterations,
    };
    loop {
        apply(x, &mut r)?;
        for (ri, bi) in r.iter_mut().zip(b) {
            *ri = bi - *ri;
        }
        let beta = ip.norm(&r)?;
        let rel = beta / bnorm;
        residuals.push(rel);
        if !rel.is_finite() {
            return Err(not_converged(iterations, rel).into());
        }
        if rel <= o.tolerance {
            return Ok(GmresReport {
                iterations,
                residuals,
                residual: rel,
                // Exact products only (no relaxation in the distributed solver).
                accuracies: vec![0.0; iterations],
            });
        }
        if iterations >= o.max_iterations {
            return Err(not_converged(iterations, rel).into());
        }
        for (vi, ri) in v[0].iter_mut().zip(&r) {
            *vi = ri / beta;
        }
        g.iter_mut().for_each(|x| *x = 0.0);
        g[0] = beta;
        let mut k_used = 0;
        for k in 0..m {
            precond(&v[k], &mut z)?;
            apply(&z, &mut w)?;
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
            if est <= o.tolerance || hk1 == 0.0 || iterations >= o.max_iterations {
                break;
            }
        }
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
        residuals.pop();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hemobim_fmm::comm::SerialComm;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn matches_the_exact_solution_on_one_rank() {
        // A = I + 0.5 R/sqrt(n), R uniform in [-1, 1] (as bim::gmres's test): cond(A) of a few, so the error
        // is below a few times the residual tolerance 1e-10; 1e-8 leaves a wide margin. Three "objects".
        let n = 157;
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let a: Vec<f64> = (0..n * n)
            .map(|k| {
                let d = if k / n == k % n { 1.0 } else { 0.0 };
                d + 0.5 * rng.gen_range(-1.0..1.0) / (n as f64).sqrt()
            })
            .collect();
        let x_true: Vec<f64> = (0..n).map(|_| rng.gen_range(-1.0..1.0)).collect();
        let b: Vec<f64> = (0..n)
            .map(|i| (0..n).map(|j| a[i * n + j] * x_true[j]).sum())
            .collect();
        let comm = SerialComm::new();
        let mut ip = ObjectInnerProduct::new(&comm, vec![0..50, 50..51, 51..n], vec![3]);
        let mut x = vec![0.0; n];
        let opts = GmresOptions {
            tolerance: 1e-10,
            restart: 10,
            max_iterations: 500,
        };
        let rep = gmres(
            &mut ip,
            |v, out| {
                for i in 0..n {
                    out[i] = (0..n).map(|j| a[i * n + j] * v[j]).sum();
                }
                Ok(())
            },
            |v, out| {
                out.copy_from_slice(v);
                Ok(())
            },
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
        assert!(err < 1e-8, "error {err}");
    }
}
