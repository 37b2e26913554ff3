//! Prints the benchmark table of `hemobim_fmm::bench::run` (a stand-in for `hemobim bench ewald`).
//! `cargo run --release -p hemobim-fmm --example bench_table -- [N,N,..] [TOL,TOL,..] [kernels] [threads]
//! [sets] [csv-path]`, e.g. `-- 100000,1000000 1e-6 stokeslet,stresslet 1,2 uniform,spheres out.csv`.

use hemobim_fmm::KernelKind;
use hemobim_fmm::bench::{BenchConfig, BenchRow, PointSet, run};

fn list<T>(s: Option<&String>, f: impl Fn(&str) -> T) -> Option<Vec<T>> {
    s.map(|s| s.split(',').map(&f).collect())
}

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let mut cfg = BenchConfig::default();
    if let Some(v) = list(a.get(1), |s| s.parse::<f64>().unwrap() as usize) {
        cfg.sizes = v;
    }
    if let Some(v) = list(a.get(2), |s| s.parse().unwrap()) {
        cfg.tolerances = v;
    }
    if let Some(v) = list(a.get(3), |s| if s == "stresslet" { KernelKind::Stresslet } else { KernelKind::Stokeslet }) {
        cfg.kernels = v;
    }
    if let Some(v) = list(a.get(4), |s| s.parse().unwrap()) {
        cfg.threads = v;
    }
    if let Some(v) = list(a.get(5), |s| if s == "spheres" { PointSet::Spheres { vertices: 642 } } else { PointSet::Uniform }) {
        cfg.point_sets = v;
    }
    let csv = a.get(6).cloned();
    if let Ok(v) = std::env::var("DIRECT_MAX_N") {
        cfg.direct_max_n = v.parse().unwrap();
    }
    if let Ok(v) = std::env::var("CHECK_MAX_N") {
        cfg.check_max_n = v.parse().unwrap();
    }
    if std::env::var("NO_FMM3D").is_ok() {
        cfg.fmm3d_script = None;
    }
    println!(
        "{:<10} {:<10} {:>8} {:>6} {:>3} {:>14} {:>2} {:>8} {:>8} {:>7} {:>7} {:>7} {:>7} {:>7} {:>9} {:>9} {:>8} {:>8}",
        "kernel", "points", "N", "tol", "thr", "grid", "P", "plan", "apply", "real", "spread", "fft", "gather",
        "weights", "achieved", "peakMiB", "direct", "fmm3d"
    );
    let mut lines = vec![BenchRow::CSV_HEADER.to_string()];
    run(&cfg, |r| {
        let o = |v: Option<f64>, p: usize| v.map_or("-".to_string(), |x| format!("{x:.p$}"));
        println!(
            "{:<10} {:<10} {:>8} {:>6.0e} {:>3} {:>14} {:>2} {:>8.3} {:>8.3} {:>7.3} {:>7.3} {:>7.3} {:>7.3} {:>7.3} {:>9} {:>9} {:>8} {:>8}",
            r.kernel.to_string(),
            r.points.to_string(),
            r.n,
            r.tolerance,
            r.threads,
            format!("{}x{}x{}", r.grid[0], r.grid[1], r.grid[2]),
            r.support,
            r.plan_s,
            r.apply_s,
            r.real_s,
            r.spread_s,
            r.fft_s,
            r.gather_s,
            r.weights_s,
            r.achieved_error.map_or("-".into(), |e| format!("{e:.1e}")),
            r.peak_rss_bytes.map_or("-".into(), |b| format!("{}", b >> 20)),
            o(r.direct_s, 2),
            o(r.fmm3d_s, 3),
        );
        lines.push(r.csv_line());
    })
    .unwrap();
    if let Some(p) = csv {
        std::fs::write(p, lines.join("\n") + "\n").unwrap();
    }
}
