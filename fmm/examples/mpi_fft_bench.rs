//! Times the distributed FFT (forward and inverse) on the ranks it is started on, for grids 64^3 to
//! 256^3, and prints a table with the time split into local work and exchange and the bytes moved per
//! transform. Times are the slowest rank's, the median over repetitions after one warm-up.
//!
//! Run: `mpirun --bind-to none -np 2 -x RAYON_NUM_THREADS=1 target/release/examples/mpi_fft_bench`
//! (built by `cargo build -p hemobim-fmm --release --features mpi --example mpi_fft_bench`); optional
//! arguments are the grid edges, e.g. `64 128 256`. On one rank the single-node
//! `ewald::fft3d::Fft3d` is timed as well.

use std::process::ExitCode;
use std::time::{Duration, Instant};

use hemobim_fmm::PeriodicBox;
use hemobim_fmm::comm::{Comm, MpiComm};
use hemobim_fmm::dist::{DistError, DistFft3d};
use hemobim_fmm::ewald::fft3d::Fft3d;
use hemobim_fmm::ewald::spread::GridGeometry;
use rustfft::num_complex::Complex64;

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// The slowest rank's value.
fn slowest(comm: &MpiComm, x: f64) -> f64 {
    let mut b = [x];
    comm.all_reduce_max(&mut b);
    b[0]
}

fn secs(d: Duration) -> f64 {
    d.as_secs_f64()
}

fn bench_grid(comm: &MpiComm, n: usize) -> Result<(), DistError> {
    let m = [n; 3];
    let points = n * n * n;
    let reps = (8_000_000 / points).clamp(3, 50);
    let mut fft = DistFft3d::new(comm, m)?;
    let xr = fft.local_x();
    let plane = n * n;
    let fill = |real: &mut [f64]| {
        for (i, v) in real.iter_mut().enumerate() {
            let g = xr.start * plane + i;
            *v = ((g * 7919) % 1000) as f64 * 1e-3 - 0.5;
        }
    };
    let mut real = vec![0.0; fft.real_len()];
    let mut spec = vec![Complex64::default(); fft.spectrum_len()];
    let (mut tf, mut ti, mut lf, mut xf, mut li, mut xi) =
        (vec![], vec![], vec![], vec![], vec![], vec![]);
    for rep in 0..=reps {
        fill(&mut real);
        comm.barrier();
        let t = Instant::now();
        fft.forward(comm, &mut real, &mut spec)?;
        let f = slowest(comm, secs(t.elapsed()));
        let ft = fft.last_timings();
        let (fl, fx) = (
            slowest(comm, secs(ft.local)),
            slowest(comm, secs(ft.exchange)),
        );
        comm.barrier();
        let t = Instant::now();
        fft.inverse(comm, &mut spec, &mut real)?;
        let i = slowest(comm, secs(t.elapsed()));
        let it = fft.last_timings();
        let (il, ix) = (
            slowest(comm, secs(it.local)),
            slowest(comm, secs(it.exchange)),
        );
        if rep > 0 {
            tf.push(f);
            ti.push(i);
            lf.push(fl);
            xf.push(fx);
            li.push(il);
            xi.push(ix);
        }
    }
    let mut sent = [fft.bytes_sent() as f64];
    comm.all_reduce_max(&mut sent);
    let serial = if comm.size() == 1 {
        Some(time_single_node(m, reps))
    } else {
        None
    };
    if comm.rank() == 0 {
        let ms = |v: &mut Vec<f64>| 1e3 * median(v);
        let s = serial.map_or("-".to_string(), |(f, i)| {
            format!("{:.1}/{:.1}", 1e3 * f, 1e3 * i)
        });
        println!(
            "{:>6} {:>5} {:>7} {:>9} {:>9.1} {:>9.1} {:>9.1} {:>9.1} {:>9.1} {:>9.1} {:>12.3} {:>12.3} {:>13}",
            format!("{n}^3"),
            comm.size(),
            rayon::current_num_threads(),
            reps,
            ms(&mut tf),
            ms(&mut lf),
            ms(&mut xf),
            ms(&mut ti),
            ms(&mut li),
            ms(&mut xi),
            fft.bytes_moved() as f64 / 1e6,
            sent[0] / 1e6,
            s
        );
    }
    Ok(())
}

/// Median forward and inverse time of the single-node FFT of an `m` grid.
fn time_single_node(m: [usize; 3], reps: usize) -> (f64, f64) {
    let bx = PeriodicBox::new([1.0, 1.0, 1.0]).expect("unit box");
    let geo = GridGeometry::new(&bx, m, 4);
    let fft = Fft3d::new(m);
    let mut real = vec![0.25; geo.len()];
    let mut a = vec![Complex64::default(); fft.complex_len()];
    let mut b = vec![Complex64::default(); fft.complex_len()];
    let (mut tf, mut ti) = (vec![], vec![]);
    for rep in 0..=reps {
        let t = Instant::now();
        fft.forward(&geo, &mut real, &mut a, &mut b);
        let f = secs(t.elapsed());
        let t = Instant::now();
        fft.inverse(&geo, &mut b, &mut a, &mut real);
        let i = secs(t.elapsed());
        if rep > 0 {
            tf.push(f);
            ti.push(i);
        }
    }
    (median(&mut tf), median(&mut ti))
}

fn run(comm: &MpiComm) -> Result<(), DistError> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let grids: Result<Vec<usize>, String> = if args.is_empty() {
        Ok(vec![64, 96, 128, 192, 256])
    } else {
        args.iter()
            .map(|a| {
                a.parse::<usize>()
                    .ok()
                    .filter(|&n| n >= 1)
                    .ok_or_else(|| format!("grid edge `{a}`: expected an integer >= 1"))
            })
            .collect()
    };
    comm.agree(grids.as_ref().map(|_| ()).map_err(Clone::clone))?;
    if comm.rank() == 0 {
        println!(
            "distributed r2c FFT: times in ms (slowest rank, median), bytes per transform in MB"
        );
        println!(
            "{:>6} {:>5} {:>7} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9} {:>12} {:>12} {:>13}",
            "grid",
            "ranks",
            "threads",
            "reps",
            "fwd",
            "fwd loc",
            "fwd xchg",
            "inv",
            "inv loc",
            "inv xchg",
            "moved MB",
            "sent/rank MB",
            "1-node f/i"
        );
    }
    for n in grids.unwrap_or_default() {
        bench_grid(comm, n)?;
    }
    Ok(())
}

fn main() -> ExitCode {
    let comm = match MpiComm::init() {
        Ok(c) => c,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    let code = match run(&comm) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            if !matches!(&e, DistError::Comm(c) if !c.is_reporter()) {
                eprintln!("error: {e}");
            }
            ExitCode::from(2)
        }
    };
    drop(comm);
    code
}
