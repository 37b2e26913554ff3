//! Probe: one spectral Ewald apply at a given size, printing the parameters and the phase timings.
//! `cargo run --release -p hemobim-fmm --example se_probe -- N TOL [stokeslet|stresslet] [threads]`

use hemobim_fmm::{EwaldOptions, EwaldPlan, KernelKind, PeriodicBox};
use rand::{Rng, SeedableRng};

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let n: usize = a.get(1).map_or(100_000, |s| s.parse().unwrap());
    let tol: f64 = a.get(2).map_or(1e-6, |s| s.parse().unwrap());
    let kind = if a.get(3).is_some_and(|s| s == "stresslet") {
        KernelKind::Stresslet
    } else {
        KernelKind::Stokeslet
    };
    let threads: usize = a.get(4).map_or(2, |s| s.parse().unwrap());
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    let bx = PeriodicBox::cube(1.0).unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let x: Vec<[f64; 3]> = (0..n)
        .map(|_| std::array::from_fn(|_| rng.gen_range(0.0..1.0)))
        .collect();
    let f: Vec<[f64; 3]> = (0..n)
        .map(|_| std::array::from_fn(|_| rng.gen_range(-1.0..1.0)))
        .collect();
    let t = std::time::Instant::now();
    let mut opts = EwaldOptions::new(tol, n);
    opts.xi = std::env::var("XI").ok().map(|s| s.parse().unwrap());
    let mut plan = EwaldPlan::new(&bx, kind, opts).unwrap();
    println!("plan {:.3}s {:?}", t.elapsed().as_secs_f64(), plan.params());
    let mut out = vec![[0.0; 3]; n];
    pool.install(|| {
        for _ in 0..2 {
            match kind {
                KernelKind::Stokeslet => plan.apply_stokeslet(&x, &f, None, &mut out).unwrap(),
                KernelKind::Stresslet => plan.apply_stresslet(&x, &f, &f, None, &mut out).unwrap(),
            }
            println!("{:?}", plan.timings());
        }
    });
}
