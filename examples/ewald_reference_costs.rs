//! Measures the two costs that [`hemobim::bim::EwaldReference::balanced_xi`] balances: one real-space image
//! of both layers' lattice sums ([`hemobim::bim::RealSpaceGreen`], at one (target, point) pair), and one
//! (mode, point) term of a k-space sum (hemobim-fmm's classical Ewald with [`EwaldPart::Fourier`], single and
//! double layer averaged).
//!
//! `cargo run --release --example ewald_reference_costs`: prints both in nanoseconds and their ratio, the
//! constant `REAL_TO_MODE_COST` of `src/bim/ewald_reference.rs`.

use hemobim::bim::{GreensFunction, RealSpaceGreen};
use hemobim_fmm::PeriodicBox;
use hemobim_fmm::direct::{ClassicalParams, EwaldPart, ewald_stokeslet_with, ewald_stresslet_with};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use std::f64::consts::PI;
use std::time::Instant;

fn main() {
    let bx = PeriodicBox::new([4.2, 2.6, 2.4]).unwrap();
    let v = bx.volume();
    let threads = rayon::current_num_threads() as f64;
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let pts: Vec<[f64; 3]> = (0..20000)
        .map(|_| std::array::from_fn(|d| rng.gen_range(0.0..bx.lengths[d])))
        .collect();
    let n = [0.6, -0.48, 0.64];

    // Real space: random displacements in the box, so the mean number of images within r_c is
    // (4/3) pi r_c^3/V.
    let xi = 1.5;
    let p = ClassicalParams::from_xi(&bx, xi);
    let g = RealSpaceGreen::new(bx, p.xi, p.r_c).unwrap();
    let pairs = 400_000usize;
    let t = Instant::now();
    let acc: f64 = (0..pairs)
        .into_par_iter()
        .map(|i| {
            let a = pts[i % pts.len()];
            let b = pts[(i * 7 + 3) % pts.len()];
            let r = [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
            let s = g.stokeslet(r);
            let tn = g.stresslet_n(r, n);
            s[0][1] + tn[1][2]
        })
        .sum();
    let cpu = t.elapsed().as_secs_f64() * threads;
    let images = 4.0 / 3.0 * PI * p.r_c.powi(3) / v;
    let real_ns = cpu / (pairs as f64 * images) * 1e9;
    println!(
        "real space: xi {xi}, r_c {:.2}, {images:.1} images per pair, {real_ns:.1} ns per image (CPU), checksum {acc:.3e}",
        p.r_c
    );

    // k space: n_s sources, n_t targets, both layers.
    let (ns, nt) = (9000usize, 1300usize);
    let src = &pts[..ns];
    let tgt = &pts[ns..ns + nt];
    let f: Vec<[f64; 3]> = (0..ns)
        .map(|i| [(i as f64).sin(), 0.3, (i as f64 * 0.1).cos()])
        .collect();
    let normals = vec![n; ns];
    let modes = 0.5 * 4.0 / 3.0 * PI * p.k_max.unwrap().powi(3) * v / (8.0 * PI.powi(3));
    let t = Instant::now();
    let a = ewald_stokeslet_with(&bx, &p, EwaldPart::Fourier, src, &f, tgt).unwrap();
    let cpu_s = t.elapsed().as_secs_f64() * threads;
    let t = Instant::now();
    let b = ewald_stresslet_with(&bx, &p, EwaldPart::Fourier, src, &f, &normals, tgt).unwrap();
    let cpu_d = t.elapsed().as_secs_f64() * threads;
    let per = |c: f64| c / (modes * (ns + nt) as f64) * 1e9;
    println!(
        "k space: {modes:.0} half-space modes, {ns} sources, {nt} targets: single {:.2} ns, double {:.2} ns per (mode, point) (CPU), checksum {:.3e}",
        per(cpu_s),
        per(cpu_d),
        a[0][0] + b[0][0]
    );
    println!(
        "ratio real image / mode term: {:.1}",
        real_ns / (0.5 * (per(cpu_s) + per(cpu_d)))
    );
}
