//! The inner product of the distributed GMRES: [`crate::bim::gmres::gmres_with`] (Saad and Schultz 1986;
//! Arnoldi with modified Gram-Schmidt, Givens rotations, right preconditioning; one implementation for the
//! serial and the distributed solver) runs over each rank's owned unknowns, with every inner product
//! reduced across ranks as per-object partial sums added in global object order ([`ObjectInnerProduct`]),
//! so that the iteration does not depend on the partition.

use std::ops::Range;

use hemobim_fmm::comm::Comm;

use super::{ParallelError, Result};
use crate::bim::gmres::InnerProduct;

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

impl InnerProduct for ObjectInnerProduct<'_> {
    type Error = ParallelError;

    fn dot(&mut self, a: &[f64], b: &[f64]) -> Result<f64> {
        ObjectInnerProduct::dot(self, a, b)
    }

    /// No cap from the local length (it differs between ranks, and the restart length must not): the
    /// restart length as given.
    fn krylov_cap(&self, _n_local: usize) -> usize {
        usize::MAX
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bim::GmresOptions;
    use crate::bim::gmres::gmres_with;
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
        let rep = gmres_with(
            &mut ip,
            |v, out, _| {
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
            None,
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
