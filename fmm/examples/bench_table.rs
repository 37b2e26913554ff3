//! Prints the benchmark table of `hemobim_fmm::bench::run` (a stand-in for `hemobim bench ewald`).
//! `cargo run --release -p hemobim-fmm --example bench_table -- [N,N,..] [TOL,TOL,..] [kernels] [threads]
//! [sets] [csv-path]` (the plot goes next to the CSV, `.svg`), e.g. `-- 100000,1000000 1e-6 stokeslet,stresslet 1,2 uniform,spheres out.csv`.

use hemobim_fmm::KernelKind;
use hemobim_fmm::bench::{BenchConfig, BenchRow, PointSet, run, svg_plot};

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
    if let Some(v) = list(a.get(3), |s| {
        if s == "stresslet" {
            KernelKind::Stresslet
        } else {
            KernelKind::Stokeslet
        }
    }) {
        cfg.kernels = v;
    }
    if let Some(v) = list(a.get(4), |s| s.parse().unwrap()) {
        cfg.threads = v;
    }
    if let Some(v) = list(a.get(5), |s| {
        if s == "spheres" {
            PointSet::Spheres { vertices: 642 }
        } else {
            PointSet::Uniform
        }
    }) {
        cfg.point_sets = v;
    }
    let csv = a.get(6).cloned();
    if let Ok(v) = std::env::var("DIRECT_MAX_N") {
        cfg.direct_max_n = v.parse().unwrap();
    }
    if let Ok(v) = std::env::var("CHECK_MAX_N") {
        cfg.check_max_n = v.parse().unwrap();
    }
    if let Ok(v) = std::env::var("REPEATS") {
        cfg.repeats = v.parse().unwrap();
    }
    if std::env::var("NO_FMM3D").is_ok() {
        cfg.fmm3d_script = None;
    }
    println!("{}", BenchRow::table_header());
    let mut lines = vec![BenchRow::CSV_HEADER.to_string()];
    let rows = run(&cfg, |r| {
        println!("{}", r.table_line());
        lines.push(r.csv_line());
    })
    .unwrap();
    if let Some(p) = csv {
        std::fs::write(&p, lines.join("\n") + "\n").unwrap();
        let svg = std::path::Path::new(&p).with_extension("svg");
        std::fs::write(svg, svg_plot(&rows)).unwrap();
    }
}
