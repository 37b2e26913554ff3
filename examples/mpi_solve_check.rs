//! One solve of eq. (3.5) by the distributed solver ([`hemobim::parallel::DistSolver`]) under `mpirun`, or
//! by the serial [`hemobim::bim::FastSolver`] with `--serial`, for `tests/mpi_run.rs`: a lattice of RBCs of
//! viscosity ratio 5 in a periodic cube with a traction jump `n (z - z_c)`; rank 0 writes the velocities as
//! the hex bits of each `f64`, one vertex a line, to the file given.
//!
//! ```text
//! mpirun -np 2 --bind-to none target/release/examples/mpi_solve_check OUT [--serial] [--nan-on-rank R]
//!        [--bad-viscosity-on-rank R] [--cells N]
//! ```
//!
//! `--nan-on-rank R` puts a NaN into one traction on rank R only, `--bad-viscosity-on-rank R` a negative
//! viscosity: every rank must stop with one message naming rank R. Exit code 1 on a failure (printed by rank
//! 0), 2 on bad arguments.

use std::io::Write;

use hemobim::bim::bench::rbc_lattice;
use hemobim::bim::{
    BackgroundFlow, Domain, FastSolver, Geometry, Object, ObjectKind, Scene, SolverOptions,
};
use hemobim::parallel::DistSolver;
use hemobim_fmm::comm::{Comm, MpiComm};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let Some(out) = args.first().cloned() else {
        eprintln!(
            "usage: mpi_solve_check OUT [--serial] [--nan-on-rank R] [--bad-viscosity-on-rank R] [--cells N]"
        );
        std::process::exit(2);
    };
    let flag = |name: &str| args.iter().any(|a| a == name);
    let value = |name: &str| -> Option<usize> {
        let i = args.iter().position(|a| a == name)?;
        args.get(i + 1)?.parse().ok()
    };
    let cells = value("--cells").unwrap_or(3);
    let (meshes, bx) = rbc_lattice(cells, 2, 0.2).expect("lattice");
    let mut objects: Vec<Object<'_>> = meshes
        .iter()
        .map(|m| {
            let zc = m.vertices.iter().map(|v| v[2]).sum::<f64>() / m.vertices.len() as f64;
            let g = Geometry::new(&[m]).expect("geometry");
            let df = m
                .vertices
                .iter()
                .zip(&g.vertex_normals)
                .map(|(v, nv)| nv.map(|c| c * (v[2] - zc)))
                .collect();
            Object {
                mesh: m,
                kind: ObjectKind::Capsule {
                    viscosity_ratio: 5.0,
                },
                traction_jump: df,
            }
        })
        .collect();
    // Exact GMRES products on both sides: the distributed solver has no relaxed (inexact) products.
    let opts = SolverOptions {
        tolerance: 1e-6,
        relaxation: false,
        ..Default::default()
    };
    let mut viscosity = 1.0;
    let velocity = if flag("--serial") {
        let scene = Scene {
            objects,
            viscosity,
            background: BackgroundFlow::None,
            domain: Domain::Periodic {
                bx,
                mean_velocity: [0.0; 3],
            },
        };
        let solver = FastSolver::new(&scene, &opts).expect("serial plan");
        solver.solve(&scene, &opts).expect("serial solve").velocity
    } else {
        let comm = MpiComm::init().expect("MPI");
        let rank = comm.rank();
        if value("--nan-on-rank") == Some(rank) {
            let last = objects.len() - 1;
            objects[last].traction_jump[3][1] = f64::NAN;
        }
        if value("--bad-viscosity-on-rank") == Some(rank) {
            viscosity = -1.0;
        }
        let scene = Scene {
            objects,
            viscosity,
            background: BackgroundFlow::None,
            domain: Domain::Periodic {
                bx,
                mean_velocity: [0.0; 3],
            },
        };
        let result =
            DistSolver::new(&comm, &scene, &opts).and_then(|mut s| s.solve(&comm, &scene, &opts));
        match result {
            Ok(sol) => {
                if rank != 0 {
                    return;
                }
                sol.velocity
            }
            Err(e) => {
                if e.is_reporter() {
                    eprintln!("mpi_solve_check: {e}");
                }
                drop(comm);
                std::process::exit(1);
            }
        }
    };
    let mut f = std::io::BufWriter::new(std::fs::File::create(&out).expect("output file"));
    for v in velocity.iter().flatten() {
        writeln!(
            f,
            "{:016x} {:016x} {:016x}",
            v[0].to_bits(),
            v[1].to_bits(),
            v[2].to_bits()
        )
        .expect("write");
    }
}
