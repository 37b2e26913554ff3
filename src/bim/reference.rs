//! The dense reference solver: validate, assemble [`Dense`] once, solve eq. (3.5) for given data.

use super::dense::Dense;
use super::error::Result;
use super::geometry::Geometry;
use super::green::FreeSpace;
use super::periodic::Periodic;
use super::quadrature::NearField;
use super::system::Domain;
use super::system::{
    Scene, Solution, SolverOptions, needs_double_layer, single_layer_in_gmres, solve_with,
    validate_scene,
};

/// Assembled dense operators for a scene's geometry, reusable for many right-hand sides.
pub struct DenseSolver {
    /// The scene's surfaces.
    pub geometry: Geometry,
    /// The assembled layer matrices.
    pub dense: Dense,
    /// The quadrature policy used.
    pub near: NearField,
    /// Whether each object's double layer was assembled.
    pub double_layer: Vec<bool>,
    /// The domain the operators were assembled for.
    pub domain: Domain,
}

impl DenseSolver {
    /// Validate `scene` and assemble the free-space dense operators to `options.tolerance`.
    pub fn new(scene: &Scene<'_>, options: &SolverOptions) -> Result<Self> {
        options.validate()?;
        let meshes: Vec<_> = scene.objects.iter().map(|o| o.mesh).collect();
        let geometry = Geometry::new(&meshes)?;
        validate_scene(scene, &geometry)?;
        let near = NearField::from_tolerance(options.tolerance)?;
        let double_layer = needs_double_layer(scene);
        let t = std::time::Instant::now();
        let dense = match &scene.domain {
            Domain::FreeSpace => {
                tracing::info!("bim: free space, free-space kernels");
                Dense::assemble(&geometry, &FreeSpace, &near, &double_layer)?
            }
            Domain::Periodic { bx, .. } => {
                let margin = geometry
                    .faces
                    .iter()
                    .flatten()
                    .map(|f| f.radius)
                    .fold(0.0, f64::max);
                let kernel = Periodic::new(
                    *bx,
                    options.tolerance,
                    2.0 * margin,
                    double_layer.iter().any(|d| *d),
                )?;
                tracing::info!(box_lengths = ?bx.lengths, "bim: periodic box, tabulated periodic kernels");
                Dense::assemble(&geometry, &kernel, &near, &double_layer)?
            }
        };
        tracing::info!(
            vertices = geometry.n_vertices(),
            seconds = t.elapsed().as_secs_f64(),
            "bim: dense assembly"
        );
        Ok(Self {
            geometry,
            dense,
            near,
            double_layer,
            domain: scene.domain.clone(),
        })
    }

    /// Solve eq. (3.5) for `scene` (same meshes as at assembly; kinds and data may differ, but an object
    /// whose double layer was not assembled must keep `lambda = 1` or stay a wall).
    pub fn solve(&self, scene: &Scene<'_>, options: &SolverOptions) -> Result<Solution> {
        options.validate()?;
        validate_scene(scene, &self.geometry)?;
        let g = &self.geometry;
        let same = match (&scene.domain, &self.domain) {
            (Domain::FreeSpace, Domain::FreeSpace) => true,
            (Domain::Periodic { bx: a, .. }, Domain::Periodic { bx: b, .. }) => a == b,
            _ => false,
        };
        if !same {
            return Err(super::error::BimError::Unsupported(
                "the scene's domain differs from the one the dense operators were assembled for"
                    .into(),
            ));
        }
        for (k, need) in needs_double_layer(scene).into_iter().enumerate() {
            if need && !self.double_layer[k] {
                return Err(super::error::BimError::Unsupported(format!(
                    "object {k} now needs its double layer (lambda = {}, or a net bubble flux), which was not assembled; build a new DenseSolver",
                    scene.objects[k].kind.lambda_bar()
                )));
            }
        }
        let n3 = 3 * g.n_vertices();
        let single = self.dense.single_matrix();
        solve_with(scene, g, &self.dense, options, |k| {
            Some(object_block(single, n3, g.ranges[k].clone()))
        })
    }
}

/// Validate, assemble and solve a free-space scene with the dense reference backend.
pub fn solve_dense(scene: &Scene<'_>, options: &SolverOptions) -> Result<Solution> {
    DenseSolver::new(scene, options)?.solve(scene, options)
}

/// The fast solver (periodic box only): [`super::fast::Fast`] operators, reusable for many right-hand sides.
pub struct FastSolver {
    /// The scene's surfaces.
    pub geometry: Geometry,
    /// The fast operators.
    pub fast: super::fast::Fast,
    /// Whether each object's double layer was planned.
    pub double_layer: Vec<bool>,
    /// The box.
    pub bx: hemobim_fmm::PeriodicBox,
}

impl FastSolver {
    /// Validate `scene` (which must be in a periodic box) and plan the fast operators to `options.tolerance`.
    pub fn new(scene: &Scene<'_>, options: &SolverOptions) -> Result<Self> {
        options.validate()?;
        let Domain::Periodic { bx, .. } = &scene.domain else {
            return Err(super::error::BimError::Unsupported(
                "the Fast backend needs a periodic box (its far field is spectral Ewald); use DenseSolver in free space"
                    .into(),
            ));
        };
        let meshes: Vec<_> = scene.objects.iter().map(|o| o.mesh).collect();
        let geometry = Geometry::new(&meshes)?;
        validate_scene(scene, &geometry)?;
        let near = NearField::from_tolerance(options.tolerance)?;
        let double_layer = needs_double_layer(scene);
        let t = std::time::Instant::now();
        let fast = super::fast::Fast::with_options(
            &geometry,
            *bx,
            &near,
            options.tolerance,
            &double_layer,
            options.relaxation,
            single_layer_in_gmres(scene),
        )?;
        tracing::info!(
            vertices = geometry.n_vertices(),
            sources = fast.n_sources(),
            seconds = t.elapsed().as_secs_f64(),
            "bim: fast operators planned"
        );
        Ok(Self {
            geometry,
            fast,
            double_layer,
            bx: *bx,
        })
    }

    /// Solve eq. (3.5) for `scene` (same meshes and box as at planning).
    pub fn solve(&self, scene: &Scene<'_>, options: &SolverOptions) -> Result<Solution> {
        options.validate()?;
        let Domain::Periodic { bx, .. } = &scene.domain else {
            return Err(super::error::BimError::Unsupported(
                "the Fast backend needs a periodic box".into(),
            ));
        };
        if *bx != self.bx {
            return Err(super::error::BimError::Unsupported(
                "the scene's box differs from the one the fast operators were planned for".into(),
            ));
        }
        validate_scene(scene, &self.geometry)?;
        for (k, need) in needs_double_layer(scene).into_iter().enumerate() {
            if need && !self.double_layer[k] {
                return Err(super::error::BimError::Unsupported(format!(
                    "object {k} now needs its double layer (lambda != 1, or a net bubble flux), which was not planned; build a new FastSolver"
                )));
            }
        }
        // The first-kind wall rows are preconditioned with each wall's dense free-space self block.
        let near = NearField::from_tolerance(options.tolerance)?;
        solve_with(scene, &self.geometry, &self.fast, options, |k| {
            super::fast::wall_self_block(&self.geometry, &self.bx, &near, k, options.max_lu_block)
        })
    }
}

/// The diagonal block of object vertices `r` in a dense `n3 x n3` row-major matrix (`3 r.len()` square,
/// row-major): the wall preconditioner's self block of the first-kind single layer.
pub(crate) fn object_block(matrix: &[f64], n3: usize, r: std::ops::Range<usize>) -> Vec<f64> {
    let m = 3 * r.len();
    let mut block = vec![0.0; m * m];
    for i in 0..m {
        let row = 3 * r.start + i;
        block[i * m..(i + 1) * m]
            .copy_from_slice(&matrix[row * n3 + 3 * r.start..row * n3 + 3 * r.end]);
    }
    block
}
