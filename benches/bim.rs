//! Criterion benchmarks of the boundary integral operators, plus the `hemobim bench bim` table.
//!
//! `cargo bench --bench bim` times one Fast apply (single + double layer) and one Dense apply for two red
//! blood cells of 642 vertices (lambda = 5, hematocrit 15 %, tolerance 1e-6), then prints the benchmark
//! table of `hemobim::bim::bench::run` for the cell counts in `BIM_BENCH_CELLS` (comma-separated, default
//! "2"). Timings are noisy on a shared machine.

// criterion_group! generates undocumented items.
#![allow(missing_docs)]

use criterion::{Criterion, criterion_group, criterion_main};
use hemobim::bim::bench::{BenchConfig, format_rows, rbc_lattice, run};
use hemobim::bim::{Dense, Fast, FreeSpace, Geometry, LayerOperator, NearField};

fn operators(c: &mut Criterion) {
    let tol = 1e-6;
    let (meshes, bx) = rbc_lattice(2, 3, 0.15).expect("lattice");
    let refs: Vec<_> = meshes.iter().collect();
    let g = Geometry::new(&refs).expect("geometry");
    let near = NearField::from_tolerance(tol).expect("tolerance");
    let fast = Fast::new(&g, bx, &near, tol, &[true, true]).expect("fast");
    let dense = Dense::assemble(&g, &FreeSpace, &near, &[true, true]).expect("dense");
    let x: Vec<[f64; 3]> = (0..g.n_vertices())
        .map(|i| [1.0, (i % 5) as f64, -0.5])
        .collect();
    let mut out = vec![[0.0; 3]; x.len()];
    let w = [1.0, 1.0];
    let mut group = c.benchmark_group("bim_2_rbc_642");
    group.sample_size(10);
    group.bench_function("fast_apply_sl_dl", |b| {
        b.iter(|| {
            fast.single_layer(&x, &w, &mut out);
            fast.double_layer(&x, &w, &mut out);
        })
    });
    group.bench_function("dense_apply_sl_dl", |b| {
        b.iter(|| {
            dense.single_layer(&x, &w, &mut out);
            dense.double_layer(&x, &w, &mut out);
        })
    });
    group.finish();
}

fn table(_: &mut Criterion) {
    let cells: Vec<usize> = std::env::var("BIM_BENCH_CELLS")
        .ok()
        .map(|s| s.split(',').filter_map(|c| c.trim().parse().ok()).collect())
        .unwrap_or_else(|| vec![2]);
    let config = BenchConfig {
        cells,
        ..Default::default()
    };
    // One row per cell count at level 3, lambda 5, tolerance 1e-6 (the defaults).
    match run(&config) {
        Ok(rows) => println!("{}", format_rows(&rows)),
        Err(e) => eprintln!("bim bench failed: {e}"),
    }
}

criterion_group!(benches, operators, table);
criterion_main!(benches);
