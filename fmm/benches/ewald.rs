//! Criterion benchmark of one spectral Ewald apply (plan excluded), both kernels, N = 1e4 and 1e5,
//! tolerance 1e-6, uniform points. The full table (sizes to 1e6, threads, point sets, FMM3D) is
//! `hemobim_fmm::bench::run`, printed by `hemobim bench ewald` or `cargo run --release -p hemobim-fmm
//! --example bench_table`.

use criterion::{Criterion, criterion_group, criterion_main};
use hemobim_fmm::bench::{PointSet, point_set};
use hemobim_fmm::{EwaldOptions, EwaldPlan, KernelKind, PeriodicBox};

fn apply(c: &mut Criterion) {
    let bx = PeriodicBox::cube(1.0).unwrap();
    let mut g = c.benchmark_group("spectral_ewald_apply");
    g.sample_size(10);
    for n in [10_000usize, 100_000] {
        let (x, f, nr) = point_set(PointSet::Uniform, n, 1);
        for kind in [KernelKind::Stokeslet, KernelKind::Stresslet] {
            let mut plan = EwaldPlan::new(&bx, kind, EwaldOptions::new(1e-6, n)).unwrap();
            let mut out = vec![[0.0; 3]; n];
            g.bench_function(format!("{kind}/n{n}/tol1e-6"), |b| {
                b.iter(|| match kind {
                    KernelKind::Stokeslet => plan.apply_stokeslet(&x, &f, None, &mut out).unwrap(),
                    KernelKind::Stresslet => plan.apply_stresslet(&x, &f, &nr, None, &mut out).unwrap(),
                })
            });
        }
    }
    g.finish();
}

criterion_group!(benches, apply);
criterion_main!(benches);
