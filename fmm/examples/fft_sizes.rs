//! Probe: the wall time of the single-node 3-D FFT stages per grid size (a cube of `M` points per side):
//! the z and y transforms of one component, the fused x pass of one input to one output (identity map)
//! and the inverse z and y transforms, each the least of `REPEATS` runs, and their sum in nanoseconds
//! per point and per `log2` of the points, the figure the cost model's `COST_FFT` stands for.
//! `cargo run --release -p hemobim-fmm --example fft_sizes -- [threads] [M,M,..]`
use std::time::Instant;

use hemobim_fmm::PeriodicBox;
use hemobim_fmm::ewald::fft3d::Fft3d;
use hemobim_fmm::ewald::spread::GridGeometry;
use rustfft::num_complex::Complex64;

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let threads: usize = a.get(1).map_or(2, |s| s.parse().unwrap());
    let sizes: Vec<usize> = a
        .get(2)
        .map_or(vec![240, 250, 256, 270, 288, 300, 320], |s| {
            s.split(',').map(|v| v.parse().unwrap()).collect()
        });
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    let bx = PeriodicBox::cube(1.0).unwrap();
    pool.install(|| {
        for m in sizes {
            let g = GridGeometry::new(&bx, [m; 3], 8);
            let fft = Fft3d::new([m; 3]);
            let mut real = vec![0.0; g.len()];
            for (i, v) in real.iter_mut().enumerate() {
                *v = ((i * 7919) % 1000) as f64 * 1e-3;
            }
            let mut b = vec![Complex64::default(); fft.complex_len()];
            let mut best = [f64::INFINITY; 3];
            for _ in 0..3 {
                let t = Instant::now();
                fft.forward_zy(&g, &mut real, &mut b);
                let t1 = t.elapsed().as_secs_f64();
                let t = Instant::now();
                let mut zy: Vec<&mut [Complex64]> = vec![&mut b[..]];
                fft.x_fused(&mut zy, 1, |_, ins, outs| outs.copy_from_slice(ins));
                let t2 = t.elapsed().as_secs_f64();
                let t = Instant::now();
                fft.inverse_zy(&g, &mut b, &mut real);
                let t3 = t.elapsed().as_secs_f64();
                for (x, v) in best.iter_mut().zip([t1, t2, t3]) {
                    *x = x.min(v);
                }
            }
            let pts = (m * m * m) as f64;
            let tot: f64 = best.iter().sum();
            println!(
                "M {m}: zy {:.4} s, x fused {:.4} s, inverse zy {:.4} s; {:.3} ns per point-log2 ({} threads)",
                best[0],
                best[1],
                best[2],
                tot / (pts * pts.log2()) * 1e9 * threads as f64,
                threads
            );
        }
    });
}
