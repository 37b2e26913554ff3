//! Per-apply time of `apply_stokeslet` against `prepare` once + `apply_prepared` (the saving for a
//! GMRES solve whose points stay fixed), uniform random points in the unit cube:
//! `cargo run --release -p hemobim-fmm --example prepared_bench -- NSOURCES NTARGETS|same TOL REPEATS [stresslet]`.

use std::time::Instant;

use hemobim_fmm::{EwaldOptions, EwaldPlan, KernelKind, PeriodicBox};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let ns: usize = a
        .get(1)
        .map_or(100_000, |s| s.parse::<f64>().unwrap() as usize);
    let nt: Option<usize> = a
        .get(2)
        .filter(|s| s.as_str() != "same")
        .map(|s| s.parse::<f64>().unwrap() as usize);
    let tol: f64 = a.get(3).map_or(1e-6, |s| s.parse().unwrap());
    let reps: usize = a.get(4).map_or(3, |s| s.parse().unwrap());
    let kind = if a.get(5).map(String::as_str) == Some("stresslet") {
        KernelKind::Stresslet
    } else {
        KernelKind::Stokeslet
    };
    let bx = PeriodicBox::new([1.0; 3]).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let mut pts = |n: usize| -> Vec<[f64; 3]> {
        (0..n)
            .map(|_| std::array::from_fn(|_| rng.gen_range(0.0..1.0)))
            .collect()
    };
    let src = pts(ns);
    let tg = nt.map(&mut pts);
    let f = pts(ns);
    let nrm = pts(ns);
    let normals = (kind == KernelKind::Stresslet).then_some(&nrm[..]);
    let targets = tg.as_deref();
    let nout = nt.unwrap_or(ns);
    let mut plan = EwaldPlan::new(&bx, kind, EwaldOptions::new(tol, ns)).unwrap();
    let p = plan.params().clone();
    println!(
        "{kind:?} N_s {ns} N_t {nout} tol {tol:e} grid {:?} P {} xi {:.2} r_c {:.4} threads {}",
        p.grid,
        p.support,
        p.xi,
        p.r_c,
        rayon::current_num_threads()
    );
    let mut out = vec![[0.0; 3]; nout];
    let cpu = || -> f64 {
        // process CPU time (user + system) from /proc/self/stat, in seconds
        let s = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
        let v: Vec<&str> = s
            .rsplit(')')
            .next()
            .unwrap_or("")
            .split_whitespace()
            .collect();
        let tick = 100.0;
        v.get(11).and_then(|x| x.parse::<f64>().ok()).unwrap_or(0.0) / tick
            + v.get(12).and_then(|x| x.parse::<f64>().ok()).unwrap_or(0.0) / tick
    };
    for _ in 0..reps {
        let (t, c) = (Instant::now(), cpu());
        plan.apply_part(
            hemobim_fmm::direct::EwaldPart::Total,
            &src,
            &f,
            normals,
            targets,
            &mut out,
        )
        .unwrap();
        let tm = plan.timings();
        println!(
            "apply          {:.4} s (cpu {:.3} s)  real {:.4} weights {:.4} spread {:.4} fft {:.4} gather {:.4}",
            t.elapsed().as_secs_f64(),
            cpu() - c,
            tm.real_space,
            tm.weights,
            tm.spreading,
            tm.fft,
            tm.gathering
        );
    }
    let t = Instant::now();
    let prep = plan.prepare(&src, targets).unwrap();
    println!(
        "prepare        {:.4} s (cells {:.4}, weights {:.4}), {} MiB",
        t.elapsed().as_secs_f64(),
        plan.timings().real_space,
        plan.timings().weights,
        prep.memory_bytes() >> 20
    );
    for _ in 0..reps {
        let (t, c) = (Instant::now(), cpu());
        plan.apply_prepared(&prep, &f, normals, &mut out).unwrap();
        let tm = plan.timings();
        println!(
            "apply_prepared {:.4} s (cpu {:.3} s)  real {:.4} weights {:.4} spread {:.4} fft {:.4} gather {:.4}",
            t.elapsed().as_secs_f64(),
            cpu() - c,
            tm.real_space,
            tm.weights,
            tm.spreading,
            tm.fft,
            tm.gathering
        );
    }
}
