//! One single-layer evaluation of the free-space run operator (`scene::free_space::FreeSpaceDirect`) on
//! a sphere capsule of radius 1 at mesh levels 3, 4, 5, with the direct and the fast far field: setup and
//! apply, wall and CPU seconds (CPU from `/proc/self/stat`), and the RMS relative difference of the two;
//! then the fast operator of the capsule moved a little with the first one's plan re-bound to it
//! (`FreeSpaceDirect::with_cached_plan`, row `Reused`), as in the next evaluation of a run.
//!
//! `cargo run --release --example free_space_far_field [-- TOLERANCE [LEVELS...]]` (default 1e-3, the
//! capsule runs' quadrature tolerance, levels 3 4 5); `FS_TRACE=1` logs the plan's choice and phases.

use std::time::Instant;

use hemobim::bim::{Geometry, LayerOperator, NearField};
use hemobim::mesh::icosphere;
use hemobim::scene::free_space::{FarField, FreeSpaceDirect};

/// User plus system CPU seconds of this process (Linux `/proc/self/stat`, clock ticks of 1/100 s).
fn cpu_seconds() -> f64 {
    let s = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let rest = s.rsplit(')').next().unwrap_or("");
    let f: Vec<&str> = rest.split_whitespace().collect();
    let tick = |i: usize| f.get(i).and_then(|v| v.parse::<f64>().ok()).unwrap_or(0.0);
    (tick(11) + tick(12)) / 100.0
}

fn main() {
    if std::env::var_os("FS_TRACE").is_some() {
        tracing_subscriber::fmt()
            .with_max_level(tracing::Level::TRACE)
            .with_writer(std::io::stderr)
            .init();
    }
    let args: Vec<String> = std::env::args().skip(1).collect();
    let tol: f64 = args
        .first()
        .map_or(1e-3, |s| s.parse().expect("a tolerance"));
    let levels: Vec<u32> = if args.len() > 1 {
        args[1..]
            .iter()
            .map(|s| s.parse().expect("a level"))
            .collect()
    } else {
        vec![3, 4, 5]
    };
    let near = NearField::from_tolerance(tol).expect("tolerance in [1e-12, 1e-2]");
    println!(
        "tolerance {tol:e}, threads {}",
        rayon::current_num_threads()
    );
    println!("level vertices far    setup_wall setup_cpu apply_wall apply_cpu rms_rel_vs_direct");
    for level in levels {
        let mesh = icosphere(level, 1.0).expect("icosphere");
        let geometry = Geometry::new(&[&mesh]).expect("geometry");
        let n = geometry.n_vertices();
        let f: Vec<[f64; 3]> = geometry
            .positions
            .iter()
            .map(|p| [p[0] + 0.3 * p[1] * p[2], p[1] * p[1], 1.0 - p[2]])
            .collect();
        let mut results = Vec::new();
        for far in [FarField::Direct, FarField::Fast] {
            let (w0, c0) = (Instant::now(), cpu_seconds());
            let op = FreeSpaceDirect::with_far_field(&geometry, &near, &[false], far);
            let (ws, cs) = (w0.elapsed().as_secs_f64(), cpu_seconds() - c0);
            let mut out = vec![[0.0; 3]; n];
            let (w1, c1) = (Instant::now(), cpu_seconds());
            op.single_layer(&f, &[1.0], &mut out);
            let (wa, ca) = (w1.elapsed().as_secs_f64(), cpu_seconds() - c1);
            results.push(out);
            let e = if results.len() == 2 {
                let (mut e, mut s) = (0.0, 0.0);
                for (a, b) in results[1].iter().zip(&results[0]) {
                    for d in 0..3 {
                        e += (a[d] - b[d]).powi(2);
                        s += b[d] * b[d];
                    }
                }
                format!("{:.2e}", (e / s).sqrt())
            } else {
                "-".into()
            };
            println!(
                "{level:5} {n:8} {:6} {ws:10.3} {cs:9.2} {wa:10.3} {ca:9.2} {e}",
                format!("{:?}", op.far_field())
            );
            if far == FarField::Fast {
                // the next evaluation of a run: the capsule deformed a little (x 0.1 % shorter, the
                // planning box unchanged), the plan re-bound to it
                let mut moved = mesh.clone();
                for p in moved.vertices.iter_mut() {
                    p[0] *= 0.999;
                }
                let g2 = Geometry::new(&[&moved]).expect("geometry");
                let (w0, c0) = (Instant::now(), cpu_seconds());
                let op2 = FreeSpaceDirect::with_cached_plan(
                    &g2,
                    &near,
                    &[false],
                    FarField::Fast,
                    op.into_plan(),
                );
                let (ws, cs) = (w0.elapsed().as_secs_f64(), cpu_seconds() - c0);
                let mut out = vec![[0.0; 3]; n];
                let (w1, c1) = (Instant::now(), cpu_seconds());
                op2.single_layer(&f, &[1.0], &mut out);
                let (wa, ca) = (w1.elapsed().as_secs_f64(), cpu_seconds() - c1);
                println!(
                    "{level:5} {n:8} {:6} {ws:10.3} {cs:9.2} {wa:10.3} {ca:9.2} (moved capsule)",
                    if op2.fast_plan_reused() {
                        "Reused"
                    } else {
                        "Fast"
                    }
                );
            }
        }
    }
}
