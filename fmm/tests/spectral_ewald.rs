//! Spectral Ewald against the classical Ewald sum: accuracy at requested tolerances, the k-space part
//! against the direct k-space sum over the same modes, and independence of xi.

use hemobim_fmm::direct::{self, ClassicalParams, EwaldPart};
use hemobim_fmm::{EwaldOptions, EwaldPlan, KernelKind, PeriodicBox};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

struct Case {
    bx: PeriodicBox,
    src: Vec<[f64; 3]>,
    f: Vec<[f64; 3]>,
    n: Vec<[f64; 3]>,
}

fn case(l: [f64; 3], n: usize, seed: u64) -> Case {
    let bx = PeriodicBox::new(l).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let src = (0..n).map(|_| std::array::from_fn(|d| rng.gen_range(0.0..l[d]))).collect();
    let f = (0..n).map(|_| std::array::from_fn(|_| rng.gen_range(-1.0..1.0))).collect();
    let nn = (0..n)
        .map(|_| {
            let v: [f64; 3] = std::array::from_fn(|_| rng.gen_range(-1.0..1.0));
            let s = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            v.map(|x| x / s)
        })
        .collect();
    Case { bx, src, f, n: nn }
}

/// Achieved RMS relative error of the plan at the first `nt` sources (as targets among all sources).
fn achieved(c: &Case, kind: KernelKind, tol: f64, nt: usize) -> (f64, f64) {
    let opts = EwaldOptions::new(tol, c.src.len());
    let mut plan = EwaldPlan::new(&c.bx, kind, opts).unwrap();
    let mut out = vec![[0.0; 3]; c.src.len()];
    let tg = &c.src[..nt];
    let reference = match kind {
        KernelKind::Stokeslet => {
            plan.apply_stokeslet(&c.src, &c.f, None, &mut out).unwrap();
            direct::ewald_stokeslet(&c.bx, &c.src, &c.f, tg).unwrap()
        }
        KernelKind::Stresslet => {
            plan.apply_stresslet(&c.src, &c.f, &c.n, None, &mut out).unwrap();
            direct::ewald_stresslet(&c.bx, &c.src, &c.f, &c.n, tg).unwrap()
        }
    };
    (direct::rms_relative_error(&out[..nt], &reference), plan.params().predicted.total)
}

#[test]
fn explore() {
    for (l, kind) in [([1.0, 1.0, 1.0], KernelKind::Stokeslet), ([1.0, 2.0, 3.0], KernelKind::Stokeslet), ([1.0, 1.0, 1.0], KernelKind::Stresslet), ([1.0, 2.0, 3.0], KernelKind::Stresslet)] {
        let c = case(l, 10_000, 7);
        for tol in [1e-3, 1e-6, 1e-9, 1e-12] {
            let t = std::time::Instant::now();
            let (e, p) = achieved(&c, kind, tol, 200);
            println!("{kind} {l:?} tol {tol:e}: achieved {e:.3e} predicted {p:.3e} ({:.2}s)", t.elapsed().as_secs_f64());
        }
    }
}
