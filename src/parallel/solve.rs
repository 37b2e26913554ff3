//! [`DistSolver`]: eq. (3.5) solved over the ranks of a communicator, the distributed sibling of
//! [`crate::bim::FastSolver`] (module docs of [`super`]).
//!
//! The rows of eq. (3.5) are those of [`crate::bim::system::System`], not a copy: the system is built on a
//! [`Replay`] operator whose single and double layer were computed collectively by [`DistFast`] just before
//! [`System::apply`] (or [`System::rhs`]) reads them. `System` computes every row from the replicated
//! density; only the owned rows are kept.

use std::f64::consts::PI;
use std::sync::Mutex;

use hemobim_fmm::PeriodicBox;
use hemobim_fmm::comm::Comm;

use super::gmres::ObjectInnerProduct;
use super::{DistFast, Ownership, ParallelError, Result, agreed, all_gather_vertices};
use crate::bim::fast::wall_self_block;
use crate::bim::flow::plus;
use crate::bim::gmres::gmres_with;
use crate::bim::system::{
    GMRES_RESIDUAL_FRACTION, NetFlux, System, needs_double_layer, single_layer_in_gmres,
    sink_velocity, validate_scene,
};
use crate::bim::{
    Domain, Geometry, GmresOptions, LayerOperator, NearField, ObjectKind, Scene, Solution,
    SolvePath, SolverOptions,
};
use crate::mesh::vec3::{add, scale};

/// A layer operator that hands back results computed before the call: `System` asks for a layer with
/// given weights, and gets the stored result if it was stored for exactly those weights (otherwise NaN,
/// which GMRES reports as a non-finite residual; it would be a bug of this module).
struct Replay {
    n: usize,
    single: Mutex<(Vec<f64>, Vec<[f64; 3]>)>,
    double: Mutex<(Vec<f64>, Vec<[f64; 3]>)>,
}

impl Replay {
    fn new(n: usize) -> Self {
        Self {
            n,
            single: Mutex::new((Vec::new(), vec![[0.0; 3]; n])),
            double: Mutex::new((Vec::new(), vec![[0.0; 3]; n])),
        }
    }

    /// Stores `values` (owned rows `range`, zero elsewhere) as the layer for `weights`.
    fn store(
        &self,
        double: bool,
        weights: &[f64],
        range: std::ops::Range<usize>,
        values: &[[f64; 3]],
    ) {
        let slot = if double { &self.double } else { &self.single };
        let mut s = slot.lock().unwrap_or_else(|e| e.into_inner());
        s.0 = weights.to_vec();
        s.1.fill([0.0; 3]);
        s.1[range].copy_from_slice(values);
    }

    fn replay(&self, double: bool, weights: &[f64], out: &mut [[f64; 3]]) {
        let slot = if double { &self.double } else { &self.single };
        let s = slot.lock().unwrap_or_else(|e| e.into_inner());
        if s.0 == weights && out.len() == s.1.len() {
            out.copy_from_slice(&s.1);
        } else {
            tracing::error!(
                double,
                "parallel: a layer was asked for with weights that were not computed"
            );
            out.fill([f64::NAN; 3]);
        }
    }
}

impl LayerOperator for Replay {
    fn n_vertices(&self) -> usize {
        self.n
    }

    fn single_layer(&self, _f: &[[f64; 3]], weights: &[f64], out: &mut [[f64; 3]]) {
        self.replay(false, weights, out);
    }

    fn double_layer(&self, _u: &[[f64; 3]], weights: &[f64], out: &mut [[f64; 3]]) {
        self.replay(true, weights, out);
    }
}

/// The distributed fast solver (periodic box only): replicated geometry, [`DistFast`] operators.
pub struct DistSolver {
    /// The scene's surfaces (replicated).
    pub geometry: Geometry,
    /// The objects and vertices of each rank.
    pub ownership: Ownership,
    /// This rank's part of the operators.
    pub fast: DistFast,
    double_layer: Vec<bool>,
    bx: PeriodicBox,
}

/// The weights `System::new` gives its layer calls: `(double layer, wall single layer, known single layer)`.
fn system_weights(kinds: &[&ObjectKind]) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let dl = kinds
        .iter()
        .map(|k| {
            if k.is_wall() {
                0.0
            } else {
                1.0 - k.lambda_bar()
            }
        })
        .collect();
    let wall = kinds
        .iter()
        .map(|k| if k.is_wall() { 1.0 } else { 0.0 })
        .collect();
    let known = kinds
        .iter()
        .map(|k| if k.is_wall() { 0.0 } else { 1.0 })
        .collect();
    (dl, wall, known)
}

impl DistSolver {
    /// Validates `scene` (periodic box; the same scene on every rank) and plans the distributed operators
    /// to `options.tolerance` (a collective). A scene that fails on any rank stops every rank with the
    /// same error.
    pub fn new(comm: &dyn Comm, scene: &Scene<'_>, options: &SolverOptions) -> Result<Self> {
        agreed(comm, options.validate())?;
        let bx = match &scene.domain {
            Domain::Periodic { bx, .. } => Ok(*bx),
            Domain::FreeSpace => Err(ParallelError::Invalid {
                field: "domain",
                value: "free space".into(),
                allowed: "a periodic box: the distributed solver's far field is the distributed spectral \
                          Ewald sum; run free-space scenes on one rank"
                    .into(),
            }),
        };
        let bx = agreed(comm, bx)?;
        let meshes: Vec<_> = scene.objects.iter().map(|o| o.mesh).collect();
        let geometry = agreed(comm, Geometry::new(&meshes))?;
        agreed(comm, validate_scene(scene, &geometry))?;
        let counts: Vec<usize> = geometry.ranges.iter().map(|r| r.len()).collect();
        let ownership = Ownership::balanced(&counts, comm.size());
        let near = agreed(comm, NearField::from_tolerance(options.tolerance))?;
        let double_layer = needs_double_layer(scene);
        let t = std::time::Instant::now();
        let fast = DistFast::new(
            comm,
            &geometry,
            bx,
            &near,
            options.tolerance,
            &double_layer,
            &ownership,
            single_layer_in_gmres(scene),
        )?;
        tracing::info!(
            rank = comm.rank(),
            ranks = comm.size(),
            objects = ?ownership.objects(comm.rank()),
            vertices = ownership.vertices(comm.rank()).len(),
            sources = fast.n_sources(),
            seconds = t.elapsed().as_secs_f64(),
            "parallel: distributed fast operators planned"
        );
        Ok(Self {
            geometry,
            ownership,
            fast,
            double_layer,
            bx,
        })
    }

    /// Solves eq. (3.5) for `scene` (the meshes and box of planning; a collective). The returned
    /// [`Solution`] is the whole one, on every rank (the owned parts all-gathered).
    pub fn solve(
        &mut self,
        comm: &dyn Comm,
        scene: &Scene<'_>,
        options: &SolverOptions,
    ) -> Result<Solution> {
        agreed(comm, options.validate())?;
        let same_box = match &scene.domain {
            Domain::Periodic { bx, .. } if *bx == self.bx => Ok(()),
            _ => Err(ParallelError::Invalid {
                field: "domain",
                value: format!("{:?}", scene.domain),
                allowed: format!(
                    "the periodic box {:?} the operators were planned for",
                    self.bx.lengths
                ),
            }),
        };
        agreed(comm, same_box)?;
        agreed(comm, validate_scene(scene, &self.geometry))?;
        let planned = needs_double_layer(scene)
            .iter()
            .zip(&self.double_layer)
            .position(|(need, have)| *need && !*have);
        agreed(
            comm,
            match planned {
                None => Ok(()),
                Some(k) => Err(ParallelError::Invalid {
                    field: "objects",
                    value: format!("object {k} needs its double layer"),
                    allowed: "the double layers planned at DistSolver::new; build a new DistSolver"
                        .into(),
                }),
            },
        )?;
        let g = &self.geometry;
        let n = g.n_vertices();
        let rank = comm.rank();
        let own = self.ownership.vertices(rank);
        let kinds: Vec<&ObjectKind> = scene.objects.iter().map(|o| &o.kind).collect();
        let (dl_w, wall_w, known_w) = system_weights(&kinds);
        let replay = Replay::new(n);
        let system = System::new(&replay, g, &kinds, scene.viscosity, scene.box_volume())
            .with_periodic_seams(&self.bx);
        let mut traction = vec![[0.0; 3]; n];
        for (k, obj) in scene.objects.iter().enumerate() {
            if !obj.kind.is_wall() {
                traction[g.ranges[k].clone()].copy_from_slice(&obj.traction_jump);
            }
        }
        let mut background: Vec<[f64; 3]> = g
            .positions
            .iter()
            .map(|&x| scene.imposed_velocity(g, x))
            .collect();
        let flux = NetFlux::new(scene, g);
        let mut owned_out = vec![[0.0; 3]; own.len()];
        if flux.sink != 0.0 {
            // sink_velocity asks for the double layer of x - c_q with unit weights.
            let mut density = vec![[0.0; 3]; n];
            for k in 0..g.n_objects() {
                let c = g.centroid(k);
                for v in g.ranges[k].clone() {
                    density[v] = crate::mesh::vec3::sub(g.positions[v], c);
                }
            }
            let ones = vec![1.0; g.n_objects()];
            self.fast
                .double_layer(comm, &density, &ones, &mut owned_out)?;
            replay.store(true, &ones, own.clone(), &owned_out);
            let e = sink_velocity(&replay, g, flux.sink);
            for v in own.clone() {
                background[v] = add(background[v], e[v]);
            }
        }
        let any_wall = kinds.iter().any(|k| k.is_wall());
        let bubbles = kinds.iter().any(|k| matches!(k, ObjectKind::Bubble { .. }));
        let any_dl = dl_w.iter().any(|w| *w != 0.0);
        let gather = |comm: &dyn Comm, owned: &[[f64; 3]]| -> Result<Vec<[f64; 3]>> {
            let mut full = vec![[0.0; 3]; n];
            all_gather_vertices(comm, &self.ownership, owned, &mut full)?;
            Ok(full)
        };
        let split = |x: &[[f64; 3]]| {
            let mut vel = Vec::new();
            let mut tr = Vec::new();
            for (k, obj) in scene.objects.iter().enumerate() {
                let r = g.ranges[k].clone();
                match &obj.kind {
                    ObjectKind::Wall { velocity } => {
                        vel.push(velocity.clone());
                        tr.push(x[r].to_vec());
                    }
                    _ => {
                        vel.push(x[r].to_vec());
                        tr.push(obj.traction_jump.clone());
                    }
                }
            }
            (vel, tr)
        };
        if !any_wall && !bubbles && !any_dl {
            let ones = vec![1.0; g.n_objects()];
            self.fast
                .single_layer(comm, &traction, &ones, &mut owned_out)?;
            for (i, u) in owned_out.iter_mut().enumerate() {
                *u = plus(
                    background[own.start + i],
                    scale(*u, -1.0 / (8.0 * PI * scene.viscosity)),
                );
            }
            let u = gather(comm, &owned_out)?;
            let (velocity, traction_jump) = split(&u);
            return Ok(Solution {
                velocity,
                traction_jump,
                path: SolvePath::Explicit,
                gmres: None,
            });
        }
        // Right-hand side: System::rhs reads the single layer of the known tractions.
        self.fast
            .single_layer(comm, &traction, &known_w, &mut owned_out)?;
        replay.store(false, &known_w, own.clone(), &owned_out);
        let mut b = vec![[0.0; 3]; n];
        system.rhs(scene, &traction, &background, &mut b);
        // The wall preconditioner blocks of the owned walls (identity elsewhere).
        let near = agreed(comm, NearField::from_tolerance(options.tolerance))?;
        let owned_objects = self.ownership.objects(rank);
        let precond = system.preconditioner(
            |k| {
                if owned_objects.contains(&k) {
                    wall_self_block(g, &self.bx, &near, k, options.max_lu_block)
                } else {
                    None
                }
            },
            options.max_lu_block,
        );
        let mut x: Vec<[f64; 3]> = b[own.clone()].to_vec();
        for k in owned_objects.clone() {
            if kinds[k].is_wall() {
                let r = g.ranges[k].clone();
                x[r.start - own.start..r.end - own.start].fill([0.0; 3]);
            }
        }
        let blocks = owned_objects
            .clone()
            .map(|k| {
                let r = g.ranges[k].clone();
                3 * (r.start - own.start)..3 * (r.end - own.start)
            })
            .collect();
        let per_rank = (0..comm.size())
            .map(|r| self.ownership.objects(r).len())
            .collect();
        let mut ip = ObjectInnerProduct::new(comm, blocks, per_rank);
        let gopts = GmresOptions {
            tolerance: (GMRES_RESIDUAL_FRACTION * options.tolerance).max(1e-13),
            restart: options.restart,
            max_iterations: options.max_iterations,
        };
        let flat_b: Vec<f64> = b[own.clone()].as_flattened().to_vec();
        let mut y: Vec<f64> = x.as_flattened().to_vec();
        let mut full = vec![[0.0; 3]; n];
        let mut y_full = vec![[0.0; 3]; n];
        let mut scratch = vec![[0.0; 3]; n];
        let mut p_in = vec![0.0; 3 * n];
        let mut p_out = vec![0.0; 3 * n];
        let fast = &mut self.fast;
        let ownership = &self.ownership;
        let o3 = 3 * own.start..3 * own.end;
        let mut applies = 0usize;
        let report = gmres_with(
            &mut ip,
            |v, out, _exact| {
                let (owned, _) = v.as_chunks::<3>();
                all_gather_vertices(comm, ownership, owned, &mut full)?;
                applies += 1;
                if any_dl {
                    fast.double_layer(comm, &full, &dl_w, &mut owned_out)?;
                    replay.store(true, &dl_w, own.clone(), &owned_out);
                }
                if any_wall {
                    fast.single_layer(comm, &full, &wall_w, &mut owned_out)?;
                    replay.store(false, &wall_w, own.clone(), &owned_out);
                }
                system.apply(&full, &mut y_full, &mut scratch);
                out.copy_from_slice(y_full[own.clone()].as_flattened());
                Ok(())
            },
            |v, out| {
                p_in[o3.clone()].copy_from_slice(v);
                precond.apply(&p_in, &mut p_out);
                out.copy_from_slice(&p_out[o3.clone()]);
                Ok(())
            },
            &flat_b,
            &mut y,
            &gopts,
            None,
        )?;
        let (owned, _) = y.as_chunks::<3>();
        let x = gather(comm, owned)?;
        // Bytes this rank sent: the fast sums (all applies since planning), the density all-gathers (one per
        // apply plus the solution), and the inner products (n_objects values to every other rank each).
        let ewald = self.fast.take_comm_volume();
        let others = comm.size() - 1;
        let gathers = 24 * own.len() * others * (applies + 1);
        let inner = 8 * owned_objects.len() * others * ip.reductions();
        tracing::info!(
            iterations = report.iterations,
            residual = report.residual,
            reductions = ip.reductions(),
            ewald_bytes = ewald.total(),
            gather_bytes = gathers,
            inner_product_bytes = inner,
            "parallel: GMRES converged"
        );
        let (velocity, traction_jump) = split(&x);
        Ok(Solution {
            velocity,
            traction_jump,
            path: SolvePath::Gmres {
                first_kind: any_wall,
                flux_terms: bubbles,
            },
            gmres: Some(report),
        })
    }
}
