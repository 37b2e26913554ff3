//! Probe: several parameter choices of one kernel at N points (uniform, unit cube) applied in turn for
//! a number of rounds, so that all see the same load; prints the least wall time of each with its
//! phase timings and the achieved RMS relative error at 20 targets against the classical Ewald sum.
//! `cargo run --release -p hemobim-fmm --example config_probe -- N TOL KERNEL THREADS ROUNDS XI[:GRID[:P]],..`
//! (`auto` for the automatic choice).
use hemobim_fmm::bench::{PointSet, point_set};
use hemobim_fmm::{EwaldOptions, EwaldPlan, KernelKind, PeriodicBox, direct};

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let n = a[1].parse::<f64>().unwrap() as usize;
    let tol: f64 = a[2].parse().unwrap();
    let kind = if a[3] == "stresslet" {
        KernelKind::Stresslet
    } else {
        KernelKind::Stokeslet
    };
    let threads: usize = a[4].parse().unwrap();
    let rounds: usize = a[5].parse().unwrap();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    let bx = PeriodicBox::cube(1.0).unwrap();
    let (x, f, nr) = point_set(PointSet::Uniform, n, 1);
    let normals = (kind == KernelKind::Stresslet).then_some(&nr[..]);
    let nt = 20;
    let reference = match kind {
        KernelKind::Stokeslet => direct::ewald_stokeslet(&bx, &x, &f, &x[..nt]).unwrap(),
        KernelKind::Stresslet => direct::ewald_stresslet(&bx, &x, &f, &nr, &x[..nt]).unwrap(),
    };
    pool.install(|| {
        let mut plans: Vec<EwaldPlan> = a[6]
            .split(',')
            .map(|c| {
                let mut o = EwaldOptions::new(tol, n);
                if c != "auto" {
                    let v: Vec<&str> = c.split(':').collect();
                    o.xi = Some(v[0].parse().unwrap());
                    o.grid = v.get(1).map(|s| [s.parse().unwrap(); 3]);
                    o.support = v.get(2).map(|s| s.parse().unwrap());
                }
                EwaldPlan::new(&bx, kind, o).unwrap()
            })
            .collect();
        let mut out = vec![[0.0; 3]; n];
        let mut best = vec![None::<hemobim_fmm::PhaseTimings>; plans.len()];
        let mut err = vec![0.0; plans.len()];
        for _ in 0..rounds {
            for (i, p) in plans.iter_mut().enumerate() {
                out.iter_mut().for_each(|o| *o = [0.0; 3]);
                match normals {
                    None => p.apply_stokeslet(&x, &f, None, &mut out).unwrap(),
                    Some(nr) => p.apply_stresslet(&x, &f, nr, None, &mut out).unwrap(),
                }
                let t = p.timings();
                if best[i].is_none_or(|b| t.total < b.total) {
                    best[i] = Some(t);
                }
                err[i] = direct::rms_relative_error(&out[..nt], &reference);
            }
        }
        for (i, p) in plans.iter().enumerate() {
            let q = p.params();
            let t = best[i].unwrap();
            println!(
                "xi {:.1} r_c {:.5} grid {:?} P {} predicted {:.2e} achieved {:.2e}: apply {:.3} s (real {:.3}, \
                 weights {:.3}, spread {:.3}, fft {:.3}, kspace {:.3}, gather {:.3})",
                q.xi,
                q.r_c,
                q.grid[0],
                q.support,
                q.predicted.total,
                err[i],
                t.total,
                t.real_space,
                t.weights,
                t.spreading,
                t.fft,
                t.kspace,
                t.gathering
            );
        }
    });
}
