//! The `Fast` backend against the `Dense` reference in a periodic box.
//!
//! Both use the same quadrature (the fast sums' sources are the regular rule's points, near triangles are
//! corrected with the same accurate rules), so they differ only by the fast layer's truncation (RMS
//! relative error `tol` by hemobim-fmm's parameter choice) and the dense reference's own kernel accuracy
//! (table interpolation `tol`, or the pointwise lattice sums at ~1e-13). The acceptance is 10 tol.

use hemobim::bim::{
    BackgroundFlow, Dense, DenseSolver, Domain, Fast, FastSolver, Geometry, LayerOperator,
    NearField, Object, ObjectKind, Periodic, PointwisePeriodic, Scene, SolverOptions,
};
use hemobim::mesh::TriMesh;
use hemobim::mesh::icosphere;
use hemobim_fmm::PeriodicBox;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn rms_rel(a: &[[f64; 3]], b: &[[f64; 3]]) -> f64 {
    let mut num = 0.0;
    let mut den = 0.0;
    for (x, y) in a.iter().zip(b) {
        for d in 0..3 {
            num += (x[d] - y[d]).powi(2);
            den += y[d] * y[d];
        }
    }
    (num / den).sqrt()
}

/// Two spheres of radius 0.7 with a gap of 0.15, the second shifted across the box boundary.
fn pair(level: u32) -> (TriMesh, TriMesh) {
    let a = icosphere(level, 0.7).unwrap();
    let mut b = icosphere(level, 0.7).unwrap();
    for v in &mut b.vertices {
        v[0] += 1.55;
        v[2] += 0.2;
    }
    (a, b)
}

fn compare_operators<G: hemobim::bim::GreensFunction>(
    level: u32,
    tol: f64,
    green: &G,
    bx: PeriodicBox,
) -> (f64, f64) {
    let (a, b) = pair(level);
    let g = Geometry::new(&[&a, &b]).unwrap();
    let near = NearField::from_tolerance(tol).unwrap();
    let dense = Dense::assemble(&g, green, &near, &[true, true]).unwrap();
    let fast = Fast::new(&g, bx, &near, tol, &[true, true]).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let f: Vec<[f64; 3]> = (0..g.n_vertices())
        .map(|_| std::array::from_fn(|_| rng.gen_range(-1.0..1.0)))
        .collect();
    let w = [1.0, 0.6];
    let mut o1 = vec![[0.0; 3]; f.len()];
    let mut o2 = vec![[0.0; 3]; f.len()];
    dense.single_layer(&f, &w, &mut o1);
    fast.single_layer(&f, &w, &mut o2);
    let e_folded = rms_rel(&o2, &o1);
    // The single layer with its real space summed by the plan instead of folded into the rows (what
    // FastSolver builds for scenes without walls): the same sum, so the same bound.
    let unfolded = Fast::with_options(&g, bx, &near, tol, &[true, true], true, false).unwrap();
    unfolded.single_layer(&f, &w, &mut o2);
    let e_unfolded = rms_rel(&o2, &o1);
    eprintln!("single layer: folded {e_folded:.2e}, unfolded {e_unfolded:.2e}");
    let e_sl = e_folded.max(e_unfolded);
    dense.double_layer(&f, &w, &mut o1);
    fast.double_layer(&f, &w, &mut o2);
    let e_dl = rms_rel(&o2, &o1);
    (e_sl, e_dl)
}

#[test]
fn fast_operators_match_dense_at_1e_4() {
    let tol = 1e-4;
    let bx = PeriodicBox::new([3.2, 3.0, 3.4]).unwrap();
    let (a, _) = pair(2);
    let margin = Geometry::new(&[&a]).unwrap().faces[0]
        .iter()
        .map(|f| f.radius)
        .fold(0.0, f64::max);
    let green = Periodic::new(bx, tol, 2.0 * margin, true).unwrap();
    let (e_sl, e_dl) = compare_operators(2, tol, &green, bx);
    eprintln!("tol {tol}: single layer {e_sl:.2e}, double layer {e_dl:.2e}");
    assert!(e_sl < 10.0 * tol && e_dl < 10.0 * tol, "{e_sl} {e_dl}");
}

#[test]
fn fast_operators_match_pointwise_dense_at_1e_7() {
    // Level 1 keeps the pointwise reference (hundreds of lattice terms per kernel call) to seconds.
    let tol = 1e-7;
    let bx = PeriodicBox::new([3.2, 3.0, 3.4]).unwrap();
    let green = PointwisePeriodic::new(bx).unwrap();
    let (e_sl, e_dl) = compare_operators(1, tol, &green, bx);
    eprintln!("tol {tol}: single layer {e_sl:.2e}, double layer {e_dl:.2e}");
    assert!(e_sl < 10.0 * tol && e_dl < 10.0 * tol, "{e_sl} {e_dl}");
}

#[test]
fn two_drops_lambda_5_fast_solve_matches_dense() {
    // Two drops (lambda = 5) near each other under opposite sedimentation-like traction jumps.
    let tol = 1e-4;
    let bx = PeriodicBox::new([3.2, 3.0, 3.4]).unwrap();
    let (a, b) = pair(2);
    let df = |m: &TriMesh, s: f64, c: [f64; 3]| -> Vec<[f64; 3]> {
        m.vertices
            .iter()
            .map(|x| {
                let r = [x[0] - c[0], x[1] - c[1], x[2] - c[2]];
                let l = (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]).sqrt();
                let n = [r[0] / l, r[1] / l, r[2] / l];
                [s * r[2] * n[0], s * r[2] * n[1], s * r[2] * n[2]]
            })
            .collect()
    };
    let scene = Scene {
        objects: vec![
            Object {
                mesh: &a,
                kind: ObjectKind::Capsule {
                    viscosity_ratio: 5.0,
                },
                traction_jump: df(&a, 1.0, [0.0; 3]),
            },
            Object {
                mesh: &b,
                kind: ObjectKind::Capsule {
                    viscosity_ratio: 5.0,
                },
                traction_jump: df(&b, -1.0, [1.55, 0.0, 0.2]),
            },
        ],
        viscosity: 1.0,
        background: BackgroundFlow::None,
        domain: Domain::Periodic {
            bx,
            mean_velocity: [0.05, 0.0, 0.0],
        },
    };
    let o = SolverOptions {
        tolerance: tol,
        ..Default::default()
    };
    let d = DenseSolver::new(&scene, &o)
        .unwrap()
        .solve(&scene, &o)
        .unwrap();
    let f = FastSolver::new(&scene, &o)
        .unwrap()
        .solve(&scene, &o)
        .unwrap();
    let flat = |v: &Vec<Vec<[f64; 3]>>| v.iter().flatten().copied().collect::<Vec<_>>();
    let e = rms_rel(&flat(&f.velocity), &flat(&d.velocity));
    eprintln!(
        "two drops: Fast vs Dense {e:.2e}, iterations {:?} / {:?}",
        f.gmres.as_ref().map(|r| r.iterations),
        d.gmres.as_ref().map(|r| r.iterations)
    );
    assert!(e < 10.0 * tol, "{e}");
}
