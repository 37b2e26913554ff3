//! Probe: throughput of the real-space pair kernels (independent pairs), ns per pair.
use hemobim_fmm::kernels::{stokeslet, stresslet};

fn main() {
    let n = 20_000_000;
    let xs: Vec<[f64; 3]> = (0..1000)
        .map(|i| [0.001 + 0.0001 * i as f64, 0.01, 0.02])
        .collect();
    let t = std::time::Instant::now();
    let mut s = [0.0; 3];
    for i in 0..n {
        let v = stokeslet::real_space_apply(xs[i % 1000], 40.0, [1.0, 2.0, 3.0]);
        s[0] += v[0];
        s[1] += v[1];
        s[2] += v[2];
    }
    println!(
        "stokeslet {:.1} ns {s:?}",
        t.elapsed().as_secs_f64() / n as f64 * 1e9
    );
    let t = std::time::Instant::now();
    for i in 0..n {
        let v = stresslet::real_space_apply(xs[i % 1000], 40.0, [1.0, 2.0, 3.0], [0.0, 0.6, 0.8]);
        s[0] += v[0];
    }
    println!(
        "stresslet {:.1} ns {s:?}",
        t.elapsed().as_secs_f64() / n as f64 * 1e9
    );
    let t = std::time::Instant::now();
    let mut e = 0.0;
    for i in 0..n {
        e += hemobim_fmm::kernels::special::erfcx(xs[i % 1000][0] * 40.0);
    }
    println!(
        "erfcx {:.1} ns {e}",
        t.elapsed().as_secs_f64() / n as f64 * 1e9
    );
}
