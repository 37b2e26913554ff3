//! The `Fast` backend (periodic box): the far field through hemobim-fmm's spectral Ewald [`EwaldPlan`], the
//! near field by local corrections (DESIGN.md section 5).
//!
//! Sources of the fast sums are the regular rule's quadrature points of every triangle (Radon's 7 points),
//! with strength `w_q A_T f(x_q)` (`f` interpolated linearly), so that far from a target the fast sum *is*
//! the regular quadrature that [`super::dense`] uses. (Point sources `A_j f_j` at the vertices would be a
//! degree-1 rule, whose error `(R/d)^2` exceeds small tolerances at any practical near-field radius.)
//! For each target, the triangles that the dense backend treats as near (the same [`NearField`] policy,
//! nearest periodic image) get a correction: the accurate free-space integral (singular or adaptive) minus
//! the free-space kernel at the same 7 points. The periodic remainder `S^per - S` is then carried by the
//! fast sum at the 7 points, as in the dense backend. The correction blocks are assembled once, sparse.
//!
//! Double layer: `(K u)_j(x0) = int u_i T_ijk(x - x0) n_k dS` has `r = x - x0`, the fast layer's stresslet
//! sum `r = x_t - x_s`; `T` is odd, so `K u` is minus the fast stresslet sum with `f = u` (DESIGN.md
//! section 3). The singularity subtraction needs `I(x0) = int_{own surface} T^per n dS` with the same
//! quadrature: it is obtained from three fast sums with `u = e_i` on every closed surface, minus the other
//! surfaces' exact contribution `8 pi V_q/V delta_ij` (the periodic divergence identity of [`super::periodic`]).

use super::error::{BimError, Result};
use super::geometry::Geometry;
use super::green::{Mat3, stokeslet_free, stresslet_n_free};
use super::operator::LayerOperator;
use super::quadrature::{NearField, point};
use super::rules::TriangleRule;
use crate::mesh::vec3::{add, dist, sub};
use hemobim_fmm::direct::EwaldPart;
use hemobim_fmm::{EwaldOptions, EwaldPlan, KernelKind, PeriodicBox};
use rayon::prelude::*;
use std::f64::consts::PI;
use std::sync::Mutex;

/// One quadrature-point source of the fast sums.
#[derive(Clone, Copy, Debug)]
struct QPoint {
    object: usize,
    vertices: [usize; 3],
    phi: [f64; 3],
    weight: f64,
    normal: [f64; 3],
}

/// Sparse correction row of one target: `(source vertex, 3x3 block)`.
type CorrectionRow = Vec<(usize, Mat3)>;

/// Scratch buffers reused by every apply.
#[derive(Debug, Default)]
struct Scratch {
    strength: Vec<[f64; 3]>,
    normals: Vec<[f64; 3]>,
    out: Vec<[f64; 3]>,
}

/// Matrix-free single and double layer in a periodic box: spectral Ewald far field plus sparse near-field
/// corrections.
pub struct Fast {
    n: usize,
    object_of: Vec<usize>,
    targets: Vec<[f64; 3]>,
    q_pos: Vec<[f64; 3]>,
    q: Vec<QPoint>,
    sl_plan: Mutex<EwaldPlan>,
    dl_plan: Option<Mutex<EwaldPlan>>,
    sl_corr: Vec<CorrectionRow>,
    dl_corr: Vec<CorrectionRow>,
    dl_diag: Vec<Mat3>,
    scratch: Mutex<Scratch>,
}

impl Fast {
    /// Plan the fast sums for `geometry` in box `bx` to `tolerance` and assemble the near-field corrections.
    /// `double_layer[q]` says whether object `q`'s double layer is needed.
    pub fn new(
        geometry: &Geometry,
        bx: PeriodicBox,
        near: &NearField,
        tolerance: f64,
        double_layer: &[bool],
    ) -> Result<Self> {
        let rule = TriangleRule::radon7();
        let mut q_pos = Vec::new();
        let mut q = Vec::new();
        for (k, faces) in geometry.faces.iter().enumerate() {
            for f in faces {
                for (p, &w) in rule.points.iter().zip(&rule.weights) {
                    q_pos.push(point(&f.corners, *p));
                    q.push(QPoint {
                        object: k,
                        vertices: f.vertices,
                        phi: *p,
                        weight: w * f.area,
                        normal: f.normal,
                    });
                }
            }
        }
        let fmm_err =
            |e: hemobim_fmm::FmmError| BimError::invalid("fast layer", "EwaldPlan", e.to_string());
        let mut opts = EwaldOptions::new(tolerance, q_pos.len());
        opts.n_targets_hint = Some(geometry.n_vertices());
        let sl_plan = EwaldPlan::new(&bx, KernelKind::Stokeslet, opts.clone()).map_err(fmm_err)?;
        let any_dl = double_layer.iter().any(|d| *d);
        let dl_plan = if any_dl {
            Some(Mutex::new(
                EwaldPlan::new(&bx, KernelKind::Stresslet, opts).map_err(fmm_err)?,
            ))
        } else {
            None
        };
        let n = geometry.n_vertices();
        let object_of: Vec<usize> = (0..n).map(|v| geometry.object_of(v)).collect();
        let bins = FaceBins::new(geometry, &bx, near);
        let corr: Vec<(CorrectionRow, CorrectionRow)> = (0..n)
            .into_par_iter()
            .map(|t| corrections(geometry, &bx, near, &rule, &bins, double_layer, t))
            .collect();
        let (sl_corr, dl_corr): (Vec<_>, Vec<_>) = corr.into_iter().unzip();
        let mut fast = Self {
            n,
            object_of,
            targets: geometry.positions.clone(),
            q_pos,
            q,
            sl_plan: Mutex::new(sl_plan),
            dl_plan,
            sl_corr,
            dl_corr,
            dl_diag: vec![[[0.0; 3]; 3]; n],
            scratch: Mutex::new(Scratch::default()),
        };
        if any_dl {
            fast.build_dl_diag(geometry, &bx, double_layer)?;
        }
        Ok(fast)
    }

    /// The singularity-subtraction blocks `c I - I(x0)` on objects whose double layer is needed.
    fn build_dl_diag(
        &mut self,
        geometry: &Geometry,
        bx: &PeriodicBox,
        double_layer: &[bool],
    ) -> Result<()> {
        let weights: Vec<f64> = geometry
            .closed
            .iter()
            .map(|c| if *c { 1.0 } else { 0.0 })
            .collect();
        let mut cols = [
            vec![[0.0; 3]; self.n],
            vec![[0.0; 3]; self.n],
            vec![[0.0; 3]; self.n],
        ];
        for (i, col) in cols.iter_mut().enumerate() {
            let mut e = vec![[0.0; 3]; self.n];
            e.iter_mut().for_each(|v| v[i] = 1.0);
            // The raw double layer (no subtraction yet: dl_diag is zero at this point).
            self.double_layer(&e, &weights, col);
        }
        let v = bx.volume();
        let total_other: Vec<f64> = (0..geometry.n_objects())
            .map(|k| {
                if geometry.closed[k] {
                    8.0 * PI * geometry.volumes[k] / v
                } else {
                    0.0
                }
            })
            .collect();
        let sum_all: f64 = total_other.iter().sum();
        for t in 0..self.n {
            let k = self.object_of[t];
            if !(double_layer[k] && geometry.closed[k]) {
                continue;
            }
            let others = sum_all - total_other[k];
            let c = -8.0 * PI * (0.5 - geometry.volumes[k] / v);
            let mut d = [[0.0; 3]; 3];
            for (i, col) in cols.iter().enumerate() {
                for j in 0..3 {
                    // I_ji(x0) = (K e_i)_j minus the other surfaces' exact share.
                    let own = col[t][j] - if i == j { others } else { 0.0 };
                    d[j][i] = -own + if i == j { c } else { 0.0 };
                }
            }
            self.dl_diag[t] = d;
        }
        Ok(())
    }

    /// Number of quadrature-point sources.
    pub fn n_sources(&self) -> usize {
        self.q.len()
    }

    /// Stored near-field correction blocks (single and double layer).
    pub fn n_corrections(&self) -> (usize, usize) {
        (
            self.sl_corr.iter().map(|c| c.len()).sum(),
            self.dl_corr.iter().map(|c| c.len()).sum(),
        )
    }

    /// The fast layer's parameters: `(xi, r_c, grid)` of the Stokeslet plan.
    pub fn ewald_parameters(&self) -> (f64, f64, [usize; 3]) {
        let p = self
            .sl_plan
            .lock()
            .map(|p| (p.xi(), p.r_c(), p.params().grid));
        p.unwrap_or((0.0, 0.0, [0; 3]))
    }

    fn interpolate(&self, x: &[[f64; 3]], weights: &[f64], s: &mut Scratch, with_normals: bool) {
        s.strength.resize(self.q.len(), [0.0; 3]);
        if with_normals {
            s.normals.resize(self.q.len(), [0.0; 3]);
        }
        s.strength.par_iter_mut().zip(&self.q).for_each(|(st, qp)| {
            let w = weights[qp.object] * qp.weight;
            let [a, b, c] = qp.vertices;
            for d in 0..3 {
                st[d] = w * (qp.phi[0] * x[a][d] + qp.phi[1] * x[b][d] + qp.phi[2] * x[c][d]);
            }
        });
        if with_normals {
            for (nm, qp) in s.normals.iter_mut().zip(&self.q) {
                *nm = qp.normal;
            }
        }
        s.out.resize(self.n, [0.0; 3]);
    }

    fn add_corrections(
        &self,
        corr: &[Vec<(usize, Mat3)>],
        x: &[[f64; 3]],
        weights: &[f64],
        out: &mut [[f64; 3]],
    ) {
        out.par_iter_mut().zip(corr).for_each(|(o, list)| {
            for (s, m) in list {
                let w = weights[self.object_of[*s]];
                if w == 0.0 {
                    continue;
                }
                for j in 0..3 {
                    o[j] += w * (m[j][0] * x[*s][0] + m[j][1] * x[*s][1] + m[j][2] * x[*s][2]);
                }
            }
        });
    }
}

impl LayerOperator for Fast {
    fn n_vertices(&self) -> usize {
        self.n
    }

    fn single_layer(&self, f: &[[f64; 3]], weights: &[f64], out: &mut [[f64; 3]]) {
        let mut guard = self.scratch.lock().unwrap_or_else(|e| e.into_inner());
        let s = &mut *guard;
        self.interpolate(f, weights, s, false);
        let mut plan = self.sl_plan.lock().unwrap_or_else(|e| e.into_inner());
        // Inputs are finite and sized by construction; an error here is a bug in this module.
        if let Err(e) = plan.apply_part(
            EwaldPart::Total,
            &self.q_pos,
            &s.strength,
            None,
            Some(&self.targets),
            out,
        ) {
            tracing::error!("fast single layer: {e}");
            out.fill([f64::NAN; 3]);
            return;
        }
        self.add_corrections(&self.sl_corr, f, weights, out);
    }

    fn double_layer(&self, u: &[[f64; 3]], weights: &[f64], out: &mut [[f64; 3]]) {
        let Some(plan) = &self.dl_plan else {
            out.fill([0.0; 3]);
            return;
        };
        let mut guard = self.scratch.lock().unwrap_or_else(|e| e.into_inner());
        let s = &mut *guard;
        self.interpolate(u, weights, s, true);
        let mut plan = plan.lock().unwrap_or_else(|e| e.into_inner());
        if let Err(e) = plan.apply_stresslet(
            &self.q_pos,
            &s.strength,
            &s.normals,
            Some(&self.targets),
            out,
        ) {
            tracing::error!("fast double layer: {e}");
            out.fill([f64::NAN; 3]);
            return;
        }
        // K u = - (stresslet sum with r = x_t - x_s).
        out.par_iter_mut().for_each(|o| *o = o.map(|c| -c));
        self.add_corrections(&self.dl_corr, u, weights, out);
        for (t, o) in out.iter_mut().enumerate() {
            let w = weights[self.object_of[t]];
            if w == 0.0 {
                continue;
            }
            let m = &self.dl_diag[t];
            for j in 0..3 {
                o[j] += w * (m[j][0] * u[t][0] + m[j][1] * u[t][1] + m[j][2] * u[t][2]);
            }
        }
    }
}

/// Face centroids binned in the box, for near-field searches.
struct FaceBins {
    nb: [usize; 3],
    size: [f64; 3],
    bins: Vec<Vec<(usize, usize)>>,
}

impl FaceBins {
    fn new(geometry: &Geometry, bx: &PeriodicBox, near: &NearField) -> Self {
        let rmax = geometry
            .faces
            .iter()
            .flatten()
            .map(|f| f.radius)
            .fold(0.0, f64::max);
        let reach = near.eta * rmax;
        let nb: [usize; 3] =
            std::array::from_fn(|d| ((bx.lengths[d] / reach).floor() as usize).clamp(1, 256));
        let size: [f64; 3] = std::array::from_fn(|d| bx.lengths[d] / nb[d] as f64);
        let mut bins = vec![Vec::new(); nb[0] * nb[1] * nb[2]];
        for (k, faces) in geometry.faces.iter().enumerate() {
            for (i, f) in faces.iter().enumerate() {
                let c = bx.wrap(f.centroid);
                let b: [usize; 3] =
                    std::array::from_fn(|d| ((c[d] / size[d]) as usize).min(nb[d] - 1));
                bins[(b[0] * nb[1] + b[1]) * nb[2] + b[2]].push((k, i));
            }
        }
        Self { nb, size, bins }
    }

    /// Faces whose centroid lies in the bins around `x` (all faces within one bin size of `x`).
    fn around(&self, bx: &PeriodicBox, x: [f64; 3], mut f: impl FnMut(usize, usize)) {
        let c = bx.wrap(x);
        let b: [isize; 3] =
            std::array::from_fn(|d| ((c[d] / self.size[d]) as isize).min(self.nb[d] as isize - 1));
        let range = |d: usize| -> Vec<usize> {
            let n = self.nb[d] as isize;
            let mut v: Vec<usize> = (-1..=1)
                .map(|o| (b[d] + o).rem_euclid(n) as usize)
                .collect();
            v.sort_unstable();
            v.dedup();
            v
        };
        let (r0, r1, r2) = (range(0), range(1), range(2));
        for &i in &r0 {
            for &j in &r1 {
                for &k in &r2 {
                    for &(o, fi) in &self.bins[(i * self.nb[1] + j) * self.nb[2] + k] {
                        f(o, fi);
                    }
                }
            }
        }
    }
}

/// Near-field correction blocks of target `t`: per source vertex, accurate minus 7-point free-space
/// integrals over its near triangles (nearest image).
fn corrections(
    geometry: &Geometry,
    bx: &PeriodicBox,
    near: &NearField,
    rule: &TriangleRule,
    bins: &FaceBins,
    double_layer: &[bool],
    t: usize,
) -> (CorrectionRow, CorrectionRow) {
    let x0 = geometry.positions[t];
    let k = geometry.object_of(t);
    let mut sl: Vec<(usize, Mat3)> = Vec::new();
    let mut dl: Vec<(usize, Mat3)> = Vec::new();
    let acc = |list: &mut Vec<(usize, Mat3)>, s: usize, m: &Mat3| {
        let slot = match list.iter().position(|(v, _)| *v == s) {
            Some(i) => i,
            None => {
                list.push((s, [[0.0; 3]; 3]));
                list.len() - 1
            }
        };
        for (a, b) in list[slot].1.iter_mut().zip(m) {
            for (x, y) in a.iter_mut().zip(b) {
                *x += y;
            }
        }
    };
    bins.around(bx, x0, |q, fi| {
        let face = &geometry.faces[q][fi];
        let d = sub(face.centroid, x0);
        let shift = sub(bx.min_image(d), d);
        let corners = face.corners.map(|c| add(c, shift));
        let centroid = add(face.centroid, shift);
        let vertex = if q == k {
            face.vertices.iter().position(|&v| v == t)
        } else {
            None
        };
        if vertex.is_none() && !near.is_near_centroid(centroid, face.radius, x0) {
            return;
        }
        let want_dl = double_layer[q];
        let mut s_blk = [[[0.0; 3]; 3]; 3];
        let mut d_blk = [[[0.0; 3]; 3]; 3];
        let n = face.normal;
        near.visit(&corners, face.area, x0, vertex, &mut |x, phi, w| {
            let r = sub(x, x0);
            let s = stokeslet_free(r);
            let tn = if want_dl && vertex.is_none() {
                Some(stresslet_n_free(r, n))
            } else {
                None
            };
            for a in 0..3 {
                for i in 0..3 {
                    for j in 0..3 {
                        s_blk[a][i][j] += w * phi[a] * s[i][j];
                        if let Some(tn) = &tn {
                            d_blk[a][i][j] += w * phi[a] * tn[i][j];
                        }
                    }
                }
            }
        });
        for (p, &wq) in rule.points.iter().zip(&rule.weights) {
            let x = point(&corners, *p);
            if dist(x, x0) == 0.0 {
                continue;
            }
            let r = sub(x, x0);
            let s = stokeslet_free(r);
            let tn = stresslet_n_free(r, n);
            let w = wq * face.area;
            for a in 0..3 {
                for i in 0..3 {
                    for j in 0..3 {
                        s_blk[a][i][j] -= w * p[a] * s[i][j];
                        if want_dl {
                            d_blk[a][i][j] -= w * p[a] * tn[i][j];
                        }
                    }
                }
            }
        }
        for a in 0..3 {
            acc(&mut sl, face.vertices[a], &s_blk[a]);
            if want_dl {
                acc(&mut dl, face.vertices[a], &d_blk[a]);
            }
        }
    });
    (sl, dl)
}
