//! Where the 2e-7 floor of Fast against the pointwise Dense reference at tolerances 1e-8 comes from
//! (issue 5): the operators of two level-1 spheres at tolerances 1e-6 to 1e-10, Fast against Dense with the
//! same quadrature policy, and the Dense reference against itself with a tighter quadrature policy.
//! `cargo run --release --example fast_floor`.

use hemobim::bim::{Dense, Fast, Geometry, LayerOperator, NearField, PointwisePeriodic};
use hemobim::mesh::icosphere;
use hemobim_fmm::PeriodicBox;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn rms_rel(a: &[[f64; 3]], b: &[[f64; 3]]) -> f64 {
    let (mut num, mut den) = (0.0, 0.0);
    for (x, y) in a.iter().zip(b) {
        for d in 0..3 {
            num += (x[d] - y[d]).powi(2);
            den += y[d] * y[d];
        }
    }
    (num / den).sqrt()
}

fn main() {
    let level: u32 = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(1);
    let bx = PeriodicBox::new([3.2, 3.0, 3.4]).unwrap();
    let a = icosphere(level, 0.7).unwrap();
    let mut b = icosphere(level, 0.7).unwrap();
    for v in &mut b.vertices {
        v[0] += 1.55;
        v[2] += 0.2;
    }
    let g = Geometry::new(&[&a, &b]).unwrap();
    let green = PointwisePeriodic::new(bx).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let f: Vec<[f64; 3]> = (0..g.n_vertices())
        .map(|_| std::array::from_fn(|_| rng.gen_range(-1.0..1.0)))
        .collect();
    let ex: Vec<[f64; 3]> = vec![[1.0, 0.0, 0.0]; g.n_vertices()];
    let w = [1.0, 0.6];
    let n = f.len();
    let tight = NearField::from_tolerance(1e-12).unwrap();
    let dense_tight = Dense::assemble(&g, &green, &tight, &[true, true]).unwrap();
    // The other surface's share of the double-layer identity at the targets of object 0: the raw double
    // layer of u = e_x on object 1 only (weights [0, 1]: no singularity subtraction at those targets),
    // against the exact periodic identity 8 pi V_1/V_box (x component).
    {
        let tol = 1e-10;
        let near = NearField::from_tolerance(tol).unwrap();
        let fast = Fast::new(&g, bx, &near, tol, &[true, true]).unwrap();
        let exact = 8.0 * std::f64::consts::PI * g.volumes[1] / bx.volume();
        let w01 = [0.0, 1.0];
        let mut od = vec![[0.0; 3]; n];
        let mut of = vec![[0.0; 3]; n];
        dense_tight.double_layer(&ex, &w01, &mut od);
        fast.double_layer(&ex, &w01, &mut of);
        let r = g.ranges[0].clone();
        let (mut ed, mut ef, mut edf) = (0.0f64, 0.0f64, 0.0f64);
        for t in r {
            ed = ed.max(
                (od[t][0] - exact)
                    .abs()
                    .max(od[t][1].abs())
                    .max(od[t][2].abs()),
            );
            ef = ef.max(
                (of[t][0] - exact)
                    .abs()
                    .max(of[t][1].abs())
                    .max(of[t][2].abs()),
            );
            edf = edf.max(
                (0..3)
                    .map(|d| (od[t][d] - of[t][d]).abs())
                    .fold(0.0, f64::max),
            );
        }
        println!(
            "other surface's identity 8 pi V_1/V = {exact:.6e}: max |dense - exact| {ed:.2e}, \
             max |fast - exact| {ef:.2e}, max |dense - fast| {edf:.2e}"
        );
    }
    println!(
        "tol      fast_sl  fast_dl  fast_dl_const  dense_sl_quad  dense_dl_quad  fast_tightquad_sl fast_tightquad_dl"
    );
    for tol in [1e-6, 1e-7, 1e-8, 1e-9, 1e-10] {
        let near = NearField::from_tolerance(tol).unwrap();
        let dense = Dense::assemble(&g, &green, &near, &[true, true]).unwrap();
        let fast = Fast::new(&g, bx, &near, tol, &[true, true]).unwrap();
        let fast_t = Fast::new(&g, bx, &tight, tol, &[true, true]).unwrap();
        let mut o: Vec<Vec<[f64; 3]>> = vec![vec![[0.0; 3]; n]; 4];
        let mut e = Vec::new();
        let (o0, rest) = o.split_at_mut(1);
        dense.single_layer(&f, &w, &mut o0[0]);
        fast.single_layer(&f, &w, &mut rest[0]);
        e.push(rms_rel(&rest[0], &o0[0]));
        dense.double_layer(&f, &w, &mut o0[0]);
        fast.double_layer(&f, &w, &mut rest[0]);
        e.push(rms_rel(&rest[0], &o0[0]));
        dense.double_layer(&ex, &w, &mut o0[0]);
        fast.double_layer(&ex, &w, &mut rest[0]);
        e.push(rms_rel(&rest[0], &o0[0]));
        dense.single_layer(&f, &w, &mut o0[0]);
        dense_tight.single_layer(&f, &w, &mut rest[0]);
        e.push(rms_rel(&o0[0], &rest[0]));
        dense.double_layer(&f, &w, &mut o0[0]);
        dense_tight.double_layer(&f, &w, &mut rest[0]);
        e.push(rms_rel(&o0[0], &rest[0]));
        dense_tight.single_layer(&f, &w, &mut o0[0]);
        fast_t.single_layer(&f, &w, &mut rest[0]);
        e.push(rms_rel(&rest[0], &o0[0]));
        dense_tight.double_layer(&f, &w, &mut o0[0]);
        fast_t.double_layer(&f, &w, &mut rest[0]);
        e.push(rms_rel(&rest[0], &o0[0]));
        print!("{tol:.0e}");
        for x in e {
            print!("  {x:.2e}");
        }
        println!();
    }
}
