//! [`DistFast`]: the single and double layer of [`crate::bim::Fast`] distributed over ranks: the k-space
//! part of the far field by [`DistEwaldPlan`] over each rank's owned quadrature-point sources and owned
//! targets, the near field and the Ewald real space by the correction rows of the owned targets only
//! ([`crate::bim::fast`] module docs for the method, "Real space").
//!
//! The serial operator and this one add the same terms: the plans have the same parameters (the options
//! of `crate::bim::fast::split_options`, `xi` at `XI_FACTOR` of hemobim-fmm's choice, for the global
//! source and target counts), an apply runs only the k-space part of the plan
//! ([`EwaldPart::Fourier`], the distributed k-space sum equal to the single-node one to round-off), and
//! a target's correction row, real space included, is assembled by the same function on whichever rank
//! owns it, so it is the same bit for bit. The results then differ from the serial ones by the round-off
//! of the distributed k-space sum only (issue 7: 1e-12 relative).

use std::ops::Range;

use hemobim_fmm::comm::Comm;
use hemobim_fmm::direct::EwaldPart;
use hemobim_fmm::dist::{CommVolume, DistError, DistEwaldPlan};
use hemobim_fmm::{EwaldOptions, KernelKind, PeriodicBox};
use rayon::prelude::*;

use super::{Ownership, Result};
use crate::bim::fast::{
    OwnedCorrections, RealSpace, correction_radii, dl_diag_blocks, single_options, split_options,
};
use crate::bim::green::Mat3;
use crate::bim::quadrature::{NearField, QPoint, regular_points};
use crate::bim::rules::TriangleRule;
use crate::bim::{BimError, Geometry};

/// The distributed matrix-free single and double layer in a periodic box (module docs). Densities are
/// given in the global vertex numbering (replicated); results are this rank's owned rows.
pub struct DistFast {
    owned: Range<usize>,
    object_of: Vec<usize>,
    targets: Vec<[f64; 3]>,
    q_pos: Vec<[f64; 3]>,
    q: Vec<QPoint>,
    sl_plan: DistEwaldPlan,
    dl_plan: Option<DistEwaldPlan>,
    corr: OwnedCorrections,
    /// Singularity-subtraction blocks of the owned targets (zero where no double layer is needed).
    dl_diag: Vec<Mat3>,
    strength: Vec<[f64; 3]>,
    normals: Vec<[f64; 3]>,
    volume: CommVolume,
    /// Whether the single layer's real space is in the rows ([`crate::bim::Fast::with_options`]).
    fold_single: bool,
}

impl DistFast {
    /// Plans the distributed fast sums for `geometry` (replicated on every rank) in `bx` to `tolerance`,
    /// with this rank's part given by `ownership` (a collective). `double_layer[q]` says whether object
    /// `q`'s double layer is needed. The Ewald parameters are those of [`crate::bim::Fast::new`] (global
    /// source and target counts, `xi` lowered as there), and the correction rows hold the same real
    /// space (module docs). `fold_single`: whether the single layer's real space is folded into the rows
    /// too, as [`crate::bim::Fast::with_options`] takes it (the serial and distributed solvers both fold
    /// it when the scene has walls, `crate::bim::system::single_layer_in_gmres`).
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        comm: &dyn Comm,
        geometry: &Geometry,
        bx: PeriodicBox,
        near: &NearField,
        tolerance: f64,
        double_layer: &[bool],
        ownership: &Ownership,
        fold_single: bool,
    ) -> Result<Self> {
        let rank = comm.rank();
        let rule = TriangleRule::radon7();
        let n = geometry.n_vertices();
        let owned = ownership.vertices(rank);
        let (q_pos, q) = regular_points(geometry, ownership.objects(rank));
        let n_sources: usize =
            geometry.faces.iter().map(|f| f.len()).sum::<usize>() * rule.weights.len();
        if u32::try_from(n).is_err() {
            return Err(BimError::invalid(
                "vertices",
                n,
                "at most 2^32 - 1 vertices (the correction rows index sources with u32)",
            )
            .into());
        }
        let mut opts = EwaldOptions::new(tolerance, n_sources);
        opts.n_targets_hint = Some(n);
        let split = |kind: KernelKind| {
            agreed_split(
                comm,
                split_options(&bx, kind, &opts).map_err(DistError::Fmm),
            )
        };
        let sl_opts = agreed_split(
            comm,
            single_options(&bx, &opts, fold_single).map_err(DistError::Fmm),
        )?;
        let sl_plan = DistEwaldPlan::new(comm, &bx, KernelKind::Stokeslet, sl_opts)?;
        let any_dl = double_layer.iter().any(|d| *d);
        let dl_plan = if any_dl {
            Some(DistEwaldPlan::new(
                comm,
                &bx,
                KernelKind::Stresslet,
                split(KernelKind::Stresslet)?,
            )?)
        } else {
            None
        };
        let xi_rc = |p: &DistEwaldPlan| (p.params().xi, p.params().r_c);
        let real = RealSpace::of(
            fold_single.then(|| xi_rc(&sl_plan)),
            dl_plan.as_ref().map(xi_rc),
        );
        let zone = correction_radii(geometry, tolerance);
        let corr = OwnedCorrections::new(
            geometry,
            &bx,
            near,
            &zone,
            &real,
            double_layer,
            owned.clone(),
        );
        let n_owned = owned.len();
        let mut fast = Self {
            object_of: (0..n).map(|v| geometry.object_of(v)).collect(),
            targets: geometry.positions[owned.clone()].to_vec(),
            owned,
            q_pos,
            q,
            sl_plan,
            dl_plan,
            corr,
            dl_diag: vec![[[0.0; 3]; 3]; n_owned],
            strength: Vec::new(),
            normals: Vec::new(),
            volume: CommVolume::default(),
            fold_single,
        };
        if any_dl {
            // The raw double layer of u = e_i on every closed surface (dl_diag is still zero).
            let weights: Vec<f64> = geometry
                .closed
                .iter()
                .map(|c| if *c { 1.0 } else { 0.0 })
                .collect();
            let mut cols: [Vec<[f64; 3]>; 3] = std::array::from_fn(|_| vec![[0.0; 3]; n_owned]);
            for (i, col) in cols.iter_mut().enumerate() {
                let mut e = vec![[0.0; 3]; n];
                e.iter_mut().for_each(|v| v[i] = 1.0);
                fast.double_layer(comm, &e, &weights, col)?;
            }
            let range = fast.owned.clone();
            fast.dl_diag = dl_diag_blocks(geometry, &bx, double_layer, &cols, range);
        }
        Ok(fast)
    }

    /// The vertices this rank owns (global numbering): the rows of the results.
    pub fn owned(&self) -> Range<usize> {
        self.owned.clone()
    }

    /// Quadrature-point sources of this rank.
    pub fn n_sources(&self) -> usize {
        self.q.len()
    }

    /// Near-field correction pairs stored on this rank.
    pub fn n_corrections(&self) -> usize {
        self.corr.n_pairs()
    }

    /// Bytes held on this rank by the correction rows, sources and Ewald grids.
    pub fn memory_bytes(&self) -> usize {
        self.corr.bytes()
            + self.q.capacity() * std::mem::size_of::<QPoint>()
            + self.q_pos.capacity() * 24
            + self.dl_diag.capacity() * 72
            + self.sl_plan.memory_bytes()
            + self.dl_plan.as_ref().map_or(0, |p| p.memory_bytes())
    }

    /// Bytes this rank sent in the fast sums since the last [`DistFast::take_comm_volume`].
    pub fn take_comm_volume(&mut self) -> CommVolume {
        std::mem::take(&mut self.volume)
    }

    /// `(xi, r_c, grid)` of the Stokeslet plan (the same on every rank).
    pub fn ewald_parameters(&self) -> (f64, f64, [usize; 3]) {
        let p = self.sl_plan.params();
        (p.xi, p.r_c, p.grid)
    }

    fn interpolate(&mut self, x: &[[f64; 3]], weights: &[f64], with_normals: bool) {
        self.strength.resize(self.q.len(), [0.0; 3]);
        self.strength
            .par_iter_mut()
            .zip(&self.q)
            .for_each(|(st, qp)| {
                let w = weights[qp.object] * qp.weight;
                let [a, b, c] = qp.vertices;
                for d in 0..3 {
                    st[d] = w * (qp.phi[0] * x[a][d] + qp.phi[1] * x[b][d] + qp.phi[2] * x[c][d]);
                }
            });
        if with_normals {
            self.normals.clear();
            self.normals.extend(self.q.iter().map(|qp| qp.normal));
        }
    }

    fn add_volume(&mut self, v: CommVolume) {
        let s = &mut self.volume;
        s.migrate += v.migrate;
        s.ghosts += v.ghosts;
        s.fold += v.fold;
        s.fft += v.fft;
        s.unfold += v.unfold;
        s.return_results += v.return_results;
    }

    /// `out(x0) = sum_q w_q (N_q f)(x0)` at the owned vertices (a collective): the operator of
    /// [`crate::bim::LayerOperator::single_layer`], `f` in the global numbering.
    pub fn single_layer(
        &mut self,
        comm: &dyn Comm,
        f: &[[f64; 3]],
        weights: &[f64],
        out: &mut [[f64; 3]],
    ) -> Result<()> {
        self.interpolate(f, weights, false);
        // The k-space part only when the real space is in the correction rows (module docs).
        let part = if self.fold_single {
            EwaldPart::Fourier
        } else {
            EwaldPart::Total
        };
        self.sl_plan.apply_part(
            comm,
            part,
            &self.q_pos,
            &self.strength,
            None,
            Some(&self.targets),
            out,
        )?;
        let v = self.sl_plan.comm_volume();
        self.add_volume(v);
        self.corr.add(false, &self.object_of, f, weights, out);
        Ok(())
    }

    /// `out(x0) = sum_q w_q (K_q u)(x0)` at the owned vertices (a collective): the principal-value double
    /// layer of [`crate::bim::LayerOperator::double_layer`] with the singularity subtraction, `u` in the
    /// global numbering. `K u` is minus the fast layer's stresslet sum (DESIGN.md section 3).
    pub fn double_layer(
        &mut self,
        comm: &dyn Comm,
        u: &[[f64; 3]],
        weights: &[f64],
        out: &mut [[f64; 3]],
    ) -> Result<()> {
        if self.dl_plan.is_none() {
            out.fill([0.0; 3]);
            return Ok(());
        }
        self.interpolate(u, weights, true);
        if let Some(plan) = self.dl_plan.as_mut() {
            plan.apply_part(
                comm,
                EwaldPart::Fourier,
                &self.q_pos,
                &self.strength,
                Some(&self.normals),
                Some(&self.targets),
                out,
            )?;
            let v = plan.comm_volume();
            self.add_volume(v);
        }
        out.par_iter_mut().for_each(|o| *o = o.map(|c| -c));
        self.corr.add(true, &self.object_of, u, weights, out);
        let first = self.owned.start;
        for (i, o) in out.iter_mut().enumerate() {
            let t = first + i;
            let w = weights[self.object_of[t]];
            if w == 0.0 {
                continue;
            }
            let m = &self.dl_diag[i];
            for j in 0..3 {
                o[j] += w * (m[j][0] * u[t][0] + m[j][1] * u[t][1] + m[j][2] * u[t][2]);
            }
        }
        Ok(())
    }
}

/// The split options of one rank, agreed by all (the parameter search is deterministic, so a failure is
/// the same on every rank; agreeing keeps a rank from entering the plan's collective alone).
fn agreed_split(
    comm: &dyn Comm,
    local: std::result::Result<EwaldOptions, DistError>,
) -> Result<EwaldOptions> {
    comm.agree(local.as_ref().map(|_| ()).map_err(|e| e.to_string()))?;
    Ok(local?)
}
