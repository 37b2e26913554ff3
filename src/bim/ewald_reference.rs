//! A reference backend for tight tolerances in a periodic box: the [`super::dense`] discretisation with the
//! periodic kernels evaluated by the classical Ewald sum, without tables or grids.
//!
//! # What it computes
//!
//! The operators are those of [`Dense`] with the converged periodic kernels `S^per`, `T^per` (the same
//! collocation, singular and near-singular rules, near-field zone [`NearField`] and Radon 7-point regular
//! rule; `k = 0` dropped as in [`super::periodic`]), so they equal `Dense::assemble` with
//! [`super::periodic::PointwisePeriodic`] up to the Ewald truncation and round-off. The periodic kernel is
//! split with the Hasimoto split of hemobim-fmm at a parameter `xi` (1/length),
//! `S^per = sum_p S^R(r + p) + S^k(r)` and `T^per = sum_p T^R(r + p) + T^k(r)`
//! ([`hemobim_fmm::kernels`]):
//!
//! - **Real space and near field: assembled.** [`Dense::assemble`] with the Green's function
//!   [`RealSpaceGreen`], whose kernels are the real-space lattice sums `sum_p S^R(r + p)` and
//!   `sum_p T^R(r + p)` over every image within `r_c` (exact `erfc`, hemobim-fmm's closed forms), and whose
//!   smooth remainder is that lattice sum minus the free-space kernel. On a near triangle the dense
//!   assembly integrates the free-space kernel accurately and the remainder by the regular rule; on a far
//!   one it takes the real-space kernel at the 7 points.
//! - **k space: matrix-free.** Every triangle's 7 regular-rule points are point sources of strength
//!   `w_q A phi_a f_a` (stresslet: with the face normal), and the k-space part of the classical Ewald sum
//!   (structure factors over all modes `0 < |k| <= k_max`, then the sum over modes at every vertex;
//!   [`hemobim_fmm::direct`] with [`EwaldPart::Fourier`], `O(K (N_s + N_t))` per product) is added at every
//!   product. On near triangles this adds the k-space part of the remainder at the regular rule's points,
//!   on far ones that of the kernel: together with the assembled part, the remainder `S^per - S` and the
//!   kernel `S^per` of the dense discretisation.
//! - **Singularity subtraction.** The double layer on a target's own closed surface is
//!   `K u(x0) = int (u - u(x0)) T^per n dS + c u(x0)` with `c = -8 pi (1/2 - V_S/V)`
//!   ([`super::periodic`]). The assembled part subtracts the real-space share of the own-surface integral
//!   (as [`Dense`] does); the k-space share, `int_own T^k n dS` with the same 7 points, is computed at setup
//!   by three k-space sums per object with `u = e_i` (sources and targets on that object only) and
//!   subtracted at every product.
//!
//! # Accuracy and cost
//!
//! The cutoffs are hemobim-fmm's converged classical ones ([`ClassicalParams::from_xi`]:
//! `xi r_c = k_max/(2 xi) = 6.4`, truncation ~1e-13 relative), whatever `xi`. `xi` only moves work between
//! the setup (real-space lattice sums at every (target, regular-rule point) pair, `~ (4/3) pi r_c^3/V`
//! images each) and the products (`K ~ (1/2) (4/3) pi k_max^3 V/(2 pi)^3` modes times all sources and
//! targets); [`EwaldReference::balanced_xi`] balances the two for a guessed number of products. The unit
//! test holds the operators to the dense ones from pointwise lattice sums (`PointwisePeriodic`).
//!
//! Memory is that of [`Dense`] (two `3N x 3N` matrices), so the backend is for references up to a few
//! thousand vertices, where the tabulated [`super::periodic::Periodic`] kernel would need too fine a
//! table (tolerances below ~1e-6) and the pointwise kernels too many lattice terms per call.

use super::dense::Dense;
use super::error::{BimError, Result};
use super::geometry::Geometry;
use super::green::{GreensFunction, Mat3, stokeslet_free, stresslet_n_free};
use super::operator::LayerOperator;
use super::quadrature::{NearField, QPoint, regular_points};
use super::reference::object_block;
use super::system::{
    Domain, Scene, Solution, SolverOptions, needs_double_layer, solve_with, validate_scene,
};
use hemobim_fmm::PeriodicBox;
use hemobim_fmm::direct::{ClassicalParams, EwaldPart, ewald_stokeslet_with, ewald_stresslet_with};
use hemobim_fmm::kernels::{stokeslet, stresslet};
use rayon::prelude::*;
use std::f64::consts::PI;

/// The real-space part of the Ewald split of the periodic kernels, as a lattice sum over every image
/// within the cutoff: `S^R_lat(r) = sum_p S^R(r + p)` and `T^R_lat(r) = sum_p T^R(r + p)` (hemobim-fmm's
/// Hasimoto forms, exact `erfc`), with the smooth remainder `S^R_lat - S` (and `T^R_lat n - T n`) for the
/// near-field split of [`Dense`]. Not the periodic kernel by itself: [`EwaldReference`] adds the k-space
/// part. Units: `1/length` (`S`) and `1/length^2` (`T`), no `1/(8 pi mu)`.
#[derive(Clone, Debug)]
pub struct RealSpaceGreen {
    bx: PeriodicBox,
    xi: f64,
    r_c: f64,
    /// Lattice vectors that can bring a minimum-image displacement within `r_c`, by ascending length.
    images: Vec<([f64; 3], f64)>,
}

impl RealSpaceGreen {
    /// The real-space lattice sums of box `bx` with splitting parameter `xi` (1/length) and cutoff `r_c`
    /// (length).
    pub fn new(bx: PeriodicBox, xi: f64, r_c: f64) -> Result<Self> {
        bx.validate()
            .map_err(|e| BimError::invalid("box", format!("{:?}", bx.lengths), e.to_string()))?;
        if !(xi > 0.0 && xi.is_finite()) {
            return Err(BimError::invalid(
                "xi",
                xi,
                "a positive, finite Ewald splitting parameter (1/length)",
            ));
        }
        if !(r_c > 0.0 && r_c.is_finite()) {
            return Err(BimError::invalid(
                "r_c",
                r_c,
                "a positive, finite real-space cutoff (length)",
            ));
        }
        let l = bx.lengths;
        let half_diagonal = 0.5 * (l[0] * l[0] + l[1] * l[1] + l[2] * l[2]).sqrt();
        let reach = r_c + half_diagonal;
        let candidates = 4.0 / 3.0 * PI * reach.powi(3) / bx.volume();
        if candidates > MAX_IMAGES {
            return Err(BimError::invalid(
                "r_c",
                r_c,
                format!(
                    "a cutoff whose ball (plus the half box diagonal {half_diagonal}) holds at most {MAX_IMAGES:e} box images; raise xi"
                ),
            ));
        }
        let n: [i64; 3] = std::array::from_fn(|d| (reach / l[d]).ceil() as i64);
        let mut images = Vec::new();
        for i in -n[0]..=n[0] {
            for j in -n[1]..=n[1] {
                for k in -n[2]..=n[2] {
                    let p = [i as f64 * l[0], j as f64 * l[1], k as f64 * l[2]];
                    let len = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
                    if len < reach {
                        images.push((p, len));
                    }
                }
            }
        }
        images.sort_by(|a, b| a.1.total_cmp(&b.1));
        Ok(Self {
            bx,
            xi,
            r_c,
            images,
        })
    }

    /// The splitting parameter `xi` (1/length).
    pub fn xi(&self) -> f64 {
        self.xi
    }

    /// The real-space cutoff (length).
    pub fn cutoff(&self) -> f64 {
        self.r_c
    }

    /// Visit every image `r0 + p` of the minimum image `r0` of `r` within the cutoff (`r0 + p != 0`).
    #[inline]
    fn for_images(&self, r: [f64; 3], mut f: impl FnMut([f64; 3])) {
        let r0 = self.bx.min_image(r);
        let len0 = (r0[0] * r0[0] + r0[1] * r0[1] + r0[2] * r0[2]).sqrt();
        let rc2 = self.r_c * self.r_c;
        for (p, len) in &self.images {
            // |r0 + p| >= |p| - |r0|: no later (longer) image is within the cutoff.
            if len - len0 >= self.r_c {
                break;
            }
            let ri = [r0[0] + p[0], r0[1] + p[1], r0[2] + p[2]];
            let r2 = ri[0] * ri[0] + ri[1] * ri[1] + ri[2] * ri[2];
            if r2 < rc2 && r2 > 0.0 {
                f(ri);
            }
        }
    }

    fn stokeslet_real(&self, r: [f64; 3]) -> Mat3 {
        let mut s = [[0.0; 3]; 3];
        self.for_images(r, |ri| {
            let t = stokeslet::real_space(ri, self.xi);
            for i in 0..3 {
                for j in 0..3 {
                    s[i][j] += t[i][j];
                }
            }
        });
        s
    }

    fn stresslet_real_n(&self, r: [f64; 3], n: [f64; 3]) -> Mat3 {
        let mut m = [[0.0; 3]; 3];
        self.for_images(r, |ri| {
            let t = stresslet::real_space(ri, self.xi);
            for i in 0..3 {
                for j in 0..3 {
                    m[i][j] += t[i][j][0] * n[0] + t[i][j][1] * n[1] + t[i][j][2] * n[2];
                }
            }
        });
        m
    }
}

impl GreensFunction for RealSpaceGreen {
    fn wrap(&self, r: [f64; 3]) -> [f64; 3] {
        self.bx.min_image(r)
    }
    fn stokeslet(&self, r: [f64; 3]) -> Mat3 {
        self.stokeslet_real(r)
    }
    fn stresslet_n(&self, r: [f64; 3], n: [f64; 3]) -> Mat3 {
        self.stresslet_real_n(r, n)
    }
    fn remainder(&self, r: [f64; 3], n: [f64; 3]) -> Option<(Mat3, Mat3)> {
        let mut s = self.stokeslet_real(r);
        let mut t = self.stresslet_real_n(r, n);
        let (sf, tf) = (stokeslet_free(r), stresslet_n_free(r, n));
        for i in 0..3 {
            for j in 0..3 {
                s[i][j] -= sf[i][j];
                t[i][j] -= tf[i][j];
            }
        }
        Some((s, t))
    }
    /// The principal value of the whole periodic stresslet (`-8 pi (1/2 - V_S/V)`, [`super::periodic`]):
    /// [`EwaldReference`] subtracts the k-space share of the own-surface integral itself.
    fn double_layer_self(&self, enclosed: f64) -> f64 {
        -8.0 * PI * (0.5 - enclosed / self.bx.volume())
    }
    fn is_free_space(&self) -> bool {
        false
    }
}

/// Most box images a real-space lattice sum may visit ([`RealSpaceGreen::new`] refuses longer cutoffs).
const MAX_IMAGES: f64 = 1e5;

/// Most half-space modes a k-space sum may have ([`EwaldReference::new`] refuses larger `xi`).
const MAX_MODES: f64 = 1e7;

/// Products assumed by [`EwaldReference::balanced_xi`]: three for the singularity subtraction and a few
/// dozen GMRES iterations of a second-kind solve to 1e-9.
const ASSUMED_PRODUCTS: f64 = 60.0;

/// Cost of one real-space image at one (target, point) pair, both layers, relative to that of one (mode,
/// point) term of a k-space sum (`cargo run --release --example ewald_reference_costs`: 21.6 at load 14).
const REAL_TO_MODE_COST: f64 = 20.0;

/// The dense discretisation with classical Ewald kernels: assembled near field and real space, matrix-free
/// k space (module docs).
pub struct EwaldReference {
    dense: Dense,
    bx: PeriodicBox,
    params: ClassicalParams,
    targets: Vec<[f64; 3]>,
    object_of: Vec<usize>,
    src_pos: Vec<[f64; 3]>,
    src: Vec<QPoint>,
    /// k-space share of the singularity subtraction, `-int_own T^k n dS` per target (zero elsewhere).
    dl_diag: Vec<Mat3>,
    /// Whether each object's double layer is assembled.
    double_layer: Vec<bool>,
    any_dl: bool,
    /// Wall-clock seconds of the assembly and of the k-space singularity subtraction.
    setup_s: (f64, f64),
}

impl EwaldReference {
    /// The splitting parameter (1/length) that balances the setup's real-space work (`n_targets` times
    /// `n_points` regular-rule points, times the images within `r_c`) against the k-space work of 60
    /// products over `n_points + n_targets` points (module docs), with the measured cost ratio of one
    /// real-space image to one k-space term.
    pub fn balanced_xi(bx: &PeriodicBox, n_points: usize, n_targets: usize) -> f64 {
        let v = bx.volume();
        let c = ClassicalParams::from_xi(bx, 1.0);
        // Real: n_t n_p (4/3 pi r_c^3)/V with r_c = c.r_c/xi; k: products (n_p + n_t) (1/2)(4/3 pi k_max^3) V/(2 pi)^3.
        let real =
            REAL_TO_MODE_COST * n_targets as f64 * n_points as f64 * 4.0 / 3.0 * PI * c.r_c.powi(3)
                / v;
        let kmax = c.k_max.unwrap_or(12.8);
        let kspace = ASSUMED_PRODUCTS * (n_points + n_targets) as f64 * 0.5 * 4.0 / 3.0
            * PI
            * kmax.powi(3)
            * v
            / (8.0 * PI.powi(3));
        (real / kspace).powf(1.0 / 6.0)
    }

    /// Assemble the reference operators of `geometry` in box `bx` with the quadrature policy `near`;
    /// `double_layer[q]` says whether object `q`'s double layer is needed. `xi` is the Ewald splitting
    /// parameter (1/length; `None`: [`EwaldReference::balanced_xi`]).
    pub fn new(
        geometry: &Geometry,
        bx: PeriodicBox,
        near: &NearField,
        double_layer: &[bool],
        xi: Option<f64>,
    ) -> Result<Self> {
        bx.validate()
            .map_err(|e| BimError::invalid("box", format!("{:?}", bx.lengths), e.to_string()))?;
        if double_layer.len() != geometry.n_objects() {
            return Err(BimError::invalid(
                "double_layer",
                double_layer.len(),
                format!("one flag per object ({})", geometry.n_objects()),
            ));
        }
        let (src_pos, src) = regular_points(geometry, 0..geometry.n_objects());
        let n = geometry.n_vertices();
        let xi = xi.unwrap_or_else(|| Self::balanced_xi(&bx, src.len(), n));
        if !(xi > 0.0 && xi.is_finite()) {
            return Err(BimError::invalid(
                "xi",
                xi,
                "a positive, finite Ewald splitting parameter (1/length)",
            ));
        }
        let params = ClassicalParams::from_xi(&bx, xi);
        let modes = 0.5 * 4.0 / 3.0 * PI * params.k_max.unwrap_or(0.0).powi(3) * bx.volume()
            / (8.0 * PI.powi(3));
        if modes > MAX_MODES {
            return Err(BimError::invalid(
                "xi",
                xi,
                format!(
                    "a splitting parameter whose k-space sum has at most {MAX_MODES:e} modes (this one {modes:.3e}); lower xi"
                ),
            ));
        }
        let green = RealSpaceGreen::new(bx, params.xi, params.r_c)?;
        let t = std::time::Instant::now();
        let dense = Dense::assemble(geometry, &green, near, double_layer)?;
        let assembly_s = t.elapsed().as_secs_f64();
        let mode_box: usize = {
            let nm = params.n_max;
            ((2 * nm[0] + 1) * (2 * nm[1] + 1) * (2 * nm[2] + 1)) as usize
        };
        tracing::info!(
            xi,
            r_c = params.r_c,
            k_max = params.k_max,
            mode_box,
            seconds = assembly_s,
            "bim: Ewald reference, near field and real space assembled"
        );
        let mut op = Self {
            dense,
            bx,
            params,
            targets: geometry.positions.clone(),
            object_of: (0..n).map(|v| geometry.object_of(v)).collect(),
            src_pos,
            src,
            dl_diag: vec![[[0.0; 3]; 3]; n],
            double_layer: double_layer.to_vec(),
            any_dl: double_layer.iter().any(|d| *d),
            setup_s: (assembly_s, 0.0),
        };
        let t = std::time::Instant::now();
        for (k, want) in double_layer.iter().enumerate() {
            if *want && geometry.closed[k] {
                op.own_surface_kspace(geometry, k)?;
            }
        }
        op.setup_s.1 = t.elapsed().as_secs_f64();
        tracing::info!(
            seconds = op.setup_s.1,
            "bim: Ewald reference, k-space singularity subtraction"
        );
        Ok(op)
    }

    /// The Ewald parameters used (`xi`, `r_c`, `k_max`, mode range).
    pub fn params(&self) -> &ClassicalParams {
        &self.params
    }

    /// Wall-clock seconds of the setup: the assembly (near field and real space) and the k-space
    /// singularity subtraction.
    pub fn setup_seconds(&self) -> (f64, f64) {
        self.setup_s
    }

    /// The assembled part (near field and real space).
    pub fn assembled(&self) -> &Dense {
        &self.dense
    }

    /// `dl_diag` on object `k`: minus the k-space part of `int_{S_k} T n dS` at its vertices.
    fn own_surface_kspace(&mut self, geometry: &Geometry, k: usize) -> Result<()> {
        let idx: Vec<usize> = (0..self.src.len())
            .filter(|&s| self.src[s].object == k)
            .collect();
        let pos: Vec<[f64; 3]> = idx.iter().map(|&s| self.src_pos[s]).collect();
        let normals: Vec<[f64; 3]> = idx.iter().map(|&s| self.src[s].normal).collect();
        let r = geometry.ranges[k].clone();
        let targets = &self.targets[r.clone()];
        for i in 0..3 {
            let f: Vec<[f64; 3]> = idx
                .iter()
                .map(|&s| {
                    let mut e = [0.0; 3];
                    e[i] = self.src[s].weight;
                    e
                })
                .collect();
            let sum = ewald_stresslet_with(
                &self.bx,
                &self.params,
                EwaldPart::Fourier,
                &pos,
                &f,
                &normals,
                targets,
            )
            .map_err(|e| BimError::invalid("Ewald reference", "k-space sum", e.to_string()))?;
            // (K_own e_i)_j = -sum_j (r = x_t - x_s); dl_diag = -(K_own e_i)_j.
            for (t, u) in r.clone().zip(&sum) {
                for j in 0..3 {
                    self.dl_diag[t][j][i] = u[j];
                }
            }
        }
        Ok(())
    }

    /// The k-space point sources of the objects with nonzero weight (and, for the double layer `dl`, an
    /// assembled double layer): positions, strengths `w_obj w_q A sum_a phi_a x_a` and normals.
    #[allow(clippy::type_complexity)]
    fn sources(
        &self,
        x: &[[f64; 3]],
        weights: &[f64],
        dl: bool,
    ) -> (Vec<[f64; 3]>, Vec<[f64; 3]>, Vec<[f64; 3]>) {
        let mut pos = Vec::new();
        let mut strength = Vec::new();
        let mut normals = Vec::new();
        for (s, p) in self.src.iter().zip(&self.src_pos) {
            let w = weights[s.object];
            if w == 0.0 || (dl && !self.double_layer[s.object]) {
                continue;
            }
            let c = w * s.weight;
            let v = s.vertices;
            let f: [f64; 3] = std::array::from_fn(|d| {
                c * (s.phi[0] * x[v[0]][d] + s.phi[1] * x[v[1]][d] + s.phi[2] * x[v[2]][d])
            });
            pos.push(*p);
            strength.push(f);
            normals.push(s.normal);
        }
        (pos, strength, normals)
    }
}

impl LayerOperator for EwaldReference {
    fn n_vertices(&self) -> usize {
        self.targets.len()
    }

    fn single_layer(&self, f: &[[f64; 3]], weights: &[f64], out: &mut [[f64; 3]]) {
        self.dense.single_layer(f, weights, out);
        let (pos, strength, _) = self.sources(f, weights, false);
        if pos.is_empty() {
            return;
        }
        match ewald_stokeslet_with(
            &self.bx,
            &self.params,
            EwaldPart::Fourier,
            &pos,
            &strength,
            &self.targets,
        ) {
            Ok(u) => out
                .par_iter_mut()
                .zip(&u)
                .for_each(|(o, v)| (0..3).for_each(|d| o[d] += v[d])),
            Err(e) => {
                tracing::error!("Ewald reference single layer: {e}");
                out.fill([f64::NAN; 3]);
            }
        }
    }

    fn double_layer(&self, u: &[[f64; 3]], weights: &[f64], out: &mut [[f64; 3]]) {
        self.dense.double_layer(u, weights, out);
        if !self.any_dl {
            return;
        }
        let (pos, strength, normals) = self.sources(u, weights, true);
        if pos.is_empty() {
            return;
        }
        match ewald_stresslet_with(
            &self.bx,
            &self.params,
            EwaldPart::Fourier,
            &pos,
            &strength,
            &normals,
            &self.targets,
        ) {
            // K u = - (stresslet sum with r = x_t - x_s), plus the k-space singularity subtraction.
            Ok(v) => out.par_iter_mut().enumerate().for_each(|(t, o)| {
                let w = weights[self.object_of[t]];
                let m = &self.dl_diag[t];
                for j in 0..3 {
                    o[j] -= v[t][j];
                    if w != 0.0 {
                        o[j] += w * (m[j][0] * u[t][0] + m[j][1] * u[t][1] + m[j][2] * u[t][2]);
                    }
                }
            }),
            Err(e) => {
                tracing::error!("Ewald reference double layer: {e}");
                out.fill([f64::NAN; 3]);
            }
        }
    }
}

/// The [`EwaldReference`] operators of a periodic scene, reusable for many right-hand sides: the dense
/// discretisation with classical Ewald kernels, for references at tolerances the tabulated
/// [`super::reference::DenseSolver`] cannot reach.
pub struct EwaldReferenceSolver {
    /// The scene's surfaces.
    pub geometry: Geometry,
    /// The reference operators.
    pub operator: EwaldReference,
    /// Whether each object's double layer was assembled.
    pub double_layer: Vec<bool>,
    /// The box.
    pub bx: PeriodicBox,
}

impl EwaldReferenceSolver {
    /// Validate `scene` (periodic) and assemble the operators with the quadrature policy of
    /// `options.tolerance` (the discretisation of `DenseSolver` at that tolerance).
    pub fn new(scene: &Scene<'_>, options: &SolverOptions) -> Result<Self> {
        options.validate()?;
        let Domain::Periodic { bx, .. } = &scene.domain else {
            return Err(BimError::Unsupported(
                "the Ewald reference is for periodic boxes; use DenseSolver in free space".into(),
            ));
        };
        let meshes: Vec<_> = scene.objects.iter().map(|o| o.mesh).collect();
        let geometry = Geometry::new(&meshes)?;
        validate_scene(scene, &geometry)?;
        let near = NearField::from_tolerance(options.tolerance)?;
        let double_layer = needs_double_layer(scene);
        let operator = EwaldReference::new(&geometry, *bx, &near, &double_layer, None)?;
        Ok(Self {
            geometry,
            operator,
            double_layer,
            bx: *bx,
        })
    }

    /// Solve eq. (3.5) for `scene` (same meshes and box as at assembly) with GMRES to
    /// `0.1 options.tolerance`, which may be tighter than the assembly's tolerance. Walls are
    /// preconditioned with their assembled (near-field and real-space) single-layer self block.
    pub fn solve(&self, scene: &Scene<'_>, options: &SolverOptions) -> Result<Solution> {
        options.validate()?;
        let Domain::Periodic { bx, .. } = &scene.domain else {
            return Err(BimError::Unsupported(
                "the Ewald reference is for periodic boxes".into(),
            ));
        };
        if *bx != self.bx {
            return Err(BimError::Unsupported(
                "the scene's box differs from the one the reference operators were assembled for"
                    .into(),
            ));
        }
        validate_scene(scene, &self.geometry)?;
        for (k, need) in needs_double_layer(scene).into_iter().enumerate() {
            if need && !self.double_layer[k] {
                return Err(BimError::Unsupported(format!(
                    "object {k} now needs its double layer, which was not assembled; build a new EwaldReferenceSolver"
                )));
            }
        }
        let g = &self.geometry;
        let n3 = 3 * g.n_vertices();
        let single = self.operator.dense.single_matrix();
        solve_with(scene, g, &self.operator, options, |k| {
            Some(object_block(single, n3, g.ranges[k].clone()))
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bim::periodic::PointwisePeriodic;
    use crate::mesh::{discocyte, icosphere};

    #[test]
    fn refuses_bad_splitting() {
        let bx = PeriodicBox::new([2.0, 2.0, 2.0]).unwrap();
        let g = Geometry::new(&[&icosphere(0, 0.5).unwrap()]).unwrap();
        let near = NearField::from_tolerance(1e-6).unwrap();
        for xi in [0.0, -1.0, f64::NAN, 1e-4, 1e4] {
            let e = EwaldReference::new(&g, bx, &near, &[true], Some(xi))
                .err()
                .unwrap_or_else(|| panic!("xi {xi} accepted"))
                .to_string();
            assert!(e.contains("xi") || e.contains("r_c"), "{e}");
        }
        assert!(EwaldReference::new(&g, bx, &near, &[true, false], None).is_err());
    }

    /// The reference operators against the dense ones from pointwise lattice sums, on a level-1 RBC and a
    /// sphere 0.15 apart in a box shorter than twice the real-space cutoff.
    #[test]
    fn matches_pointwise_dense() {
        let bx = PeriodicBox::new([2.6, 2.2, 2.4]).unwrap();
        let a = discocyte(1, 0.8).unwrap();
        let mut b = icosphere(1, 0.35).unwrap();
        for v in &mut b.vertices {
            v[0] += 1.3;
            v[2] += 0.1;
        }
        let g = Geometry::new(&[&a, &b]).unwrap();
        let near = NearField::from_tolerance(1e-7).unwrap();
        let dl = [true, true];
        let pw = Dense::assemble(&g, &PointwisePeriodic::new(bx).unwrap(), &near, &dl).unwrap();
        let n = g.n_vertices();
        let x: Vec<[f64; 3]> = g
            .positions
            .iter()
            .map(|p| [(2.0 * p[1]).sin(), (p[0] + p[2]).cos(), 0.5 + p[0] * p[1]])
            .collect();
        let w = [1.0, -0.7];
        let rel = |a: &[[f64; 3]], b: &[[f64; 3]]| {
            let (mut num, mut den) = (0.0, 0.0);
            for (u, v) in a.iter().zip(b) {
                for d in 0..3 {
                    num += (u[d] - v[d]).powi(2);
                    den += v[d] * v[d];
                }
            }
            (num / den).sqrt()
        };
        for xi in [None, Some(2.5)] {
            let op = EwaldReference::new(&g, bx, &near, &dl, xi).unwrap();
            let (mut s0, mut s1, mut d0, mut d1) = (
                vec![[0.0; 3]; n],
                vec![[0.0; 3]; n],
                vec![[0.0; 3]; n],
                vec![[0.0; 3]; n],
            );
            op.single_layer(&x, &w, &mut s0);
            pw.single_layer(&x, &w, &mut s1);
            op.double_layer(&x, &w, &mut d0);
            pw.double_layer(&x, &w, &mut d1);
            let (es, ed) = (rel(&s0, &s1), rel(&d0, &d1));
            eprintln!("xi {:.3}: single {es:.2e}, double {ed:.2e}", op.params().xi);
            // Both sides converge their lattice sums to ~1e-13 (hemobim-fmm's classical cutoffs, the
            // same for both) and add them in different orders; measured 1.0e-15 / 2.4e-15 (balanced xi
            // 1.43 / xi 2.5). 1e-12 is ten times the truncation.
            assert!(es < 1e-12 && ed < 1e-12, "single {es:.2e}, double {ed:.2e}");
        }
    }
}
