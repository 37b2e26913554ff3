//! Probe: the real-space part alone at N points (uniform, unit cube, tolerance 1e-6), with the number of
//! candidate and accepted pairs. `cargo run --release -p hemobim-fmm --example real_probe -- N [threads]`
use hemobim_fmm::bench::{PointSet, point_set};
use hemobim_fmm::direct::EwaldPart;
use hemobim_fmm::{EwaldOptions, EwaldPlan, KernelKind, PeriodicBox};

/// User + system CPU seconds of this process so far (from `/proc/self/stat`, 10 ms ticks).
fn cpu_seconds() -> f64 {
    let s = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let rest = s.rsplit(')').next().unwrap_or("");
    let f: Vec<f64> = rest
        .split_whitespace()
        .map(|v| v.parse().unwrap_or(0.0))
        .collect();
    (f.get(11).copied().unwrap_or(0.0) + f.get(12).copied().unwrap_or(0.0)) / 100.0
}

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let n: usize = a.get(1).map_or(100_000, |s| s.parse().unwrap());
    let threads: usize = a.get(2).map_or(1, |s| s.parse().unwrap());
    let kind = if a.get(3).is_some_and(|s| s == "stresslet") {
        KernelKind::Stresslet
    } else {
        KernelKind::Stokeslet
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    let bx = PeriodicBox::cube(1.0).unwrap();
    let (x, f, nr) = point_set(PointSet::Uniform, n, 1);
    let mut plan = EwaldPlan::new(&bx, kind, EwaldOptions::new(1e-6, n)).unwrap();
    let mut out = vec![[0.0; 3]; n];
    let normals = (kind == KernelKind::Stresslet).then_some(&nr[..]);
    pool.install(|| {
        for _ in 0..3 {
            let c = cpu_seconds();
            plan.apply_part(EwaldPart::Real, &x, &f, normals, None, &mut out)
                .unwrap();
            println!(
                "real {:.4}s wall, {:.2}s cpu",
                plan.timings().real_space,
                cpu_seconds() - c
            );
        }
    });
    let mut acc = 0usize;
    for p in x.iter().take(1000) {
        plan.neighbours().for_each_neighbour(*p, |_, _, _| acc += 1);
    }
    let t = plan.timings().real_space;
    println!(
        "xi {} rc {} layout {:?}: {:.1} pairs per target, {:.1} ns per pair",
        plan.xi(),
        plan.r_c(),
        plan.neighbours().layout(),
        acc as f64 / 1000.0,
        t / (n as f64 * acc as f64 / 1000.0) * 1e9 * threads as f64
    );
}
