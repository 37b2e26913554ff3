//! Probe: the stresslet against the Stokeslet at N points (uniform, unit cube), the two plans made once
//! and applied alternately, so that both see the same load; prints each apply's wall time and the ratio
//! of the fastest applies, with their phase timings.
//! `cargo run --release -p hemobim-fmm --example ratio_probe -- [N] [TOL] [threads] [rounds]`; the
//! environment variables `XI_K`, `GRID_K` (one size for the three dimensions) and `P_K`, with `K` =
//! `STOKESLET` or `STRESSLET`, override the parameters of each plan.
use hemobim_fmm::bench::{PointSet, point_set};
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
    let n: usize = a
        .get(1)
        .map_or(1_000_000, |s| s.parse::<f64>().unwrap() as usize);
    let tol: f64 = a.get(2).map_or(1e-6, |s| s.parse().unwrap());
    let threads: usize = a.get(3).map_or(2, |s| s.parse().unwrap());
    let rounds: usize = a.get(4).map_or(5, |s| s.parse().unwrap());
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    let bx = PeriodicBox::cube(1.0).unwrap();
    let (x, f, nr) = point_set(PointSet::Uniform, n, 1);
    let mut out = vec![[0.0; 3]; n];
    pool.install(|| {
        let opts = |k: &str| {
            let var = |v: &str| std::env::var(format!("{v}_{k}")).ok();
            let mut o = EwaldOptions::new(tol, n);
            o.xi = var("XI").map(|s| s.parse().unwrap());
            o.grid = var("GRID").map(|s| [s.parse().unwrap(); 3]);
            o.support = var("P").map(|s| s.parse().unwrap());
            o
        };
        let mut ps = EwaldPlan::new(&bx, KernelKind::Stokeslet, opts("STOKESLET")).unwrap();
        let mut pt = EwaldPlan::new(&bx, KernelKind::Stresslet, opts("STRESSLET")).unwrap();
        for p in [&ps, &pt] {
            let q = p.params();
            println!(
                "{}: xi {:.2} r_c {:.5} grid {:?} P {} predicted {:.2e}",
                p.kernel(),
                q.xi,
                q.r_c,
                q.grid,
                q.support,
                q.predicted.total
            );
        }
        let mut best = [None::<hemobim_fmm::PhaseTimings>; 2];
        let mut cpu_min = [f64::INFINITY; 2];
        for r in 0..rounds {
            let c0 = cpu_seconds();
            ps.apply_stokeslet(&x, &f, None, &mut out).unwrap();
            let ts = ps.timings();
            let c1 = cpu_seconds();
            pt.apply_stresslet(&x, &f, &nr, None, &mut out).unwrap();
            let tt = pt.timings();
            let c2 = cpu_seconds();
            let cpu = [c1 - c0, c2 - c1];
            println!(
                "round {r}: stokeslet {:.3} s ({:.2} s CPU), stresslet {:.3} s ({:.2} s CPU), ratio {:.3} \
                 (CPU {:.3})",
                ts.total,
                cpu[0],
                tt.total,
                cpu[1],
                tt.total / ts.total,
                cpu[1] / cpu[0]
            );
            for (m, c) in cpu_min.iter_mut().zip(cpu) {
                *m = m.min(c);
            }
            for (b, t) in best.iter_mut().zip([ts, tt]) {
                if b.is_none_or(|v| t.total < v.total) {
                    *b = Some(t);
                }
            }
        }
        let [s, t] = best.map(|b| b.unwrap());
        println!("best stokeslet {s:?}");
        println!("best stresslet {t:?}");
        println!(
            "ratio of the best applies {:.3}, of the least CPU times {:.3}",
            t.total / s.total,
            cpu_min[1] / cpu_min[0]
        );
    });
}
