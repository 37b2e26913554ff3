//! Scaling benchmark of the distributed spectral Ewald sum ([`DistEwaldPlan`]).
//!
//! Run (2 ranks of 1 thread, with the 1-rank run in the same invocation):
//! `RAYON_NUM_THREADS=1 mpirun --bind-to none -np 2 target/release/examples/mpi_ewald_bench --n 1000000
//! --tol 1e-6 --reps 3` (built by `cargo build -p hemobim-fmm --release --features mpi --example
//! mpi_ewald_bench`).
//!
//! Each repetition first runs the whole problem on rank 0 alone (a one-rank plan on a [`SerialComm`],
//! the same code path as one MPI rank) while the other ranks wait in a barrier, then on all ranks, so the
//! 1-rank and P-rank times come from the same invocation and the same machine load. `--weak` makes `--n`
//! the number of points per rank (the 1-rank run then has `n` points and the P-rank run `P n`). Points are
//! uniform random in the unit cube (fixed seed) and handed to the ranks in contiguous index blocks, which
//! for random points is a random assignment: migration moves a fraction `1 - 1/P` of them.
//!
//! Printed per repetition: the time per apply (the slowest rank's, plan excluded), the phase split of the
//! slowest rank, and the bytes sent per rank by phase (the largest over ranks); at the end the compute
//! rates used by the model in `fmm/SCALING.md`.

use std::process::ExitCode;
use std::time::Instant;

use hemobim_fmm::comm::{Comm, MpiComm, SerialComm};
use hemobim_fmm::dist::{CommVolume, DistError, DistEwaldPlan, DistTimings, process_cpu_seconds};
use hemobim_fmm::{EwaldOptions, EwaldPlan, KernelKind, PeriodicBox};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

struct Args {
    n: usize,
    tol: f64,
    reps: usize,
    kernel: KernelKind,
    weak: bool,
    compare: bool,
}

fn parse_args() -> Result<Args, String> {
    let mut a = Args {
        n: 1_000_000,
        tol: 1e-6,
        reps: 3,
        kernel: KernelKind::Stokeslet,
        weak: false,
        compare: true,
    };
    let mut it = std::env::args().skip(1);
    while let Some(s) = it.next() {
        match s.as_str() {
            "--weak" => {
                a.weak = true;
                continue;
            }
            "--no-compare" => {
                a.compare = false;
                continue;
            }
            _ => {}
        }
        let v = it.next().ok_or_else(|| format!("`{s}` needs a value"))?;
        let bad = |what: &str| format!("`{s}` = `{v}`: expected {what}");
        match s.as_str() {
            "--n" => {
                a.n = v
                    .parse::<f64>()
                    .ok()
                    .filter(|x| *x >= 1.0 && x.fract() == 0.0)
                    .ok_or_else(|| bad("a positive integer"))? as usize
            }
            "--tol" => a.tol = v.parse().map_err(|_| bad("a tolerance such as 1e-6"))?,
            "--reps" => a.reps = v.parse().map_err(|_| bad("a positive integer"))?,
            "--kernel" => {
                a.kernel = match v.as_str() {
                    "stokeslet" => KernelKind::Stokeslet,
                    "stresslet" => KernelKind::Stresslet,
                    _ => return Err(bad("stokeslet or stresslet")),
                }
            }
            _ => {
                return Err(format!(
                    "unknown argument `{s}`; allowed: --n N, --tol EPS, --reps R, --kernel K, --weak, \
                     --no-compare"
                ));
            }
        }
    }
    Ok(a)
}

struct Points {
    x: Vec<[f64; 3]>,
    f: Vec<[f64; 3]>,
    nrm: Vec<[f64; 3]>,
}

fn points(n: usize, seed: u64) -> Points {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut v = |lo: f64, hi: f64| -> Vec<[f64; 3]> {
        (0..n)
            .map(|_| std::array::from_fn(|_| rng.gen_range(lo..hi)))
            .collect()
    };
    let x = v(0.0, 1.0);
    let f = v(-1.0, 1.0);
    let nrm = v(-1.0, 1.0)
        .into_iter()
        .map(|p| {
            let s = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt().max(1e-3);
            p.map(|c| c / s)
        })
        .collect();
    Points { x, f, nrm }
}

/// One apply of `plan` on this rank's block of `pts`; returns the wall time.
fn apply<C: Comm + ?Sized>(
    comm: &C,
    plan: &mut DistEwaldPlan,
    pts: &Points,
    block: std::ops::Range<usize>,
    out: &mut [[f64; 3]],
) -> Result<f64, DistError> {
    comm.barrier();
    let t = Instant::now();
    let (x, f, n) = (
        &pts.x[block.clone()],
        &pts.f[block.clone()],
        &pts.nrm[block],
    );
    match plan.kernel() {
        KernelKind::Stokeslet => plan.apply_stokeslet(comm, x, f, None, out)?,
        KernelKind::Stresslet => plan.apply_stresslet(comm, x, f, n, None, out)?,
    }
    Ok(t.elapsed().as_secs_f64())
}

/// One apply of the single-node plan on all `n` points; returns `(wall, process CPU)` seconds.
fn apply_node(
    plan: &mut EwaldPlan,
    pts: &Points,
    n: usize,
    out: &mut [[f64; 3]],
) -> Result<(f64, f64), DistError> {
    let (t, c) = (Instant::now(), process_cpu_seconds());
    match plan.kernel() {
        KernelKind::Stokeslet => plan.apply_stokeslet(&pts.x[..n], &pts.f[..n], None, out)?,
        KernelKind::Stresslet => {
            plan.apply_stresslet(&pts.x[..n], &pts.f[..n], &pts.nrm[..n], None, out)?
        }
    }
    Ok((t.elapsed().as_secs_f64(), process_cpu_seconds() - c))
}

fn timings_vec(t: &DistTimings) -> [f64; 13] {
    [
        t.total,
        t.checks,
        t.migrate,
        t.ghosts,
        t.real_space,
        t.weights,
        t.spreading,
        t.halo,
        t.fft_local,
        t.fft_exchange,
        t.kspace,
        t.gathering,
        t.return_results,
    ]
}

fn volume_vec(v: &CommVolume) -> [f64; 7] {
    [
        v.migrate as f64,
        v.ghosts as f64,
        v.fold as f64,
        v.fft as f64,
        v.unfold as f64,
        v.return_results as f64,
        v.total() as f64,
    ]
}

fn print_split(label: &str, t: &[f64; 13]) {
    println!(
        "  {label:<8} total {:>7.3}  checks {:.3} migrate {:.3} ghosts {:.3} real {:.3} weights {:.3} \
         spread {:.3} halo {:.3} fft {:.3}+{:.3}x kspace {:.3} gather {:.3} return {:.3}",
        t[0], t[1], t[2], t[3], t[4], t[5], t[6], t[7], t[8], t[9], t[10], t[11], t[12]
    );
}

fn run(comm: &MpiComm, a: &Args) -> Result<(), DistError> {
    let (rank, size) = (comm.rank(), comm.size());
    let bx = PeriodicBox::cube(1.0)?;
    let n_one = a.n;
    let n_all = if a.weak { a.n * size } else { a.n };
    let pts = points(n_all, 42);
    let mut plan = DistEwaldPlan::new(comm, &bx, a.kernel, EwaldOptions::new(a.tol, n_all))?;
    let blocks = hemobim_fmm::dist::SlabPartition::new(n_all, size);
    let block = blocks.range(rank);
    let mut out = vec![[0.0; 3]; block.len()];
    let serial = SerialComm::new();
    let do_one = a.compare && size > 1 && rank == 0;
    let mut one = if do_one {
        Some(DistEwaldPlan::new(
            &serial,
            &bx,
            a.kernel,
            EwaldOptions::new(a.tol, n_one),
        )?)
    } else {
        None
    };
    let mut out_one = vec![[0.0; 3]; if do_one { n_one } else { 0 }];
    // the single-node plan on rank 0, same points: the other baseline of "1 rank x 1 thread"
    let mut node = if do_one {
        Some(EwaldPlan::new(
            &bx,
            a.kernel,
            EwaldOptions::new(a.tol, n_one),
        )?)
    } else {
        None
    };
    if rank == 0 {
        let p = plan.params();
        println!(
            "mpi_ewald_bench: {:?}, N {n_all} ({}), tol {:e}, {size} ranks x {} threads",
            a.kernel,
            if a.weak {
                "weak: N per rank fixed"
            } else {
                "strong"
            },
            a.tol,
            rayon::current_num_threads()
        );
        println!(
            "  params: xi {:.3} r_c {:.4} grid {:?} P {} beta {:.2}; memory of rank 0's grids {:.0} MB",
            p.xi,
            p.r_c,
            p.grid,
            p.support,
            p.beta,
            plan.memory_bytes() as f64 / 1e6
        );
        if let Some(o) = &one {
            let q = o.params();
            println!(
                "  1-rank reference: N {n_one}, grid {:?} P {} r_c {:.4}",
                q.grid, q.support, q.r_c
            );
        }
    }
    // warm-up (first-call allocations)
    if let Some(o) = one.as_mut() {
        apply(&serial, o, &pts, 0..n_one, &mut out_one)?;
    }
    if let Some(s) = node.as_mut() {
        apply_node(s, &pts, n_one, &mut out_one)?;
    }
    apply(comm, &mut plan, &pts, block.clone(), &mut out)?;
    let mut best = (f64::INFINITY, f64::INFINITY);
    let mut best_node = (f64::INFINITY, f64::INFINITY);
    let mut best_cpu = (f64::INFINITY, f64::INFINITY);
    let mut last_one_cpu = [0.0; 13];
    let mut last_all_cpu = [0.0; 13];
    let mut node_split = [0.0; 7];
    let mut last_one = [0.0; 13];
    let mut last_all = [0.0; 13];
    let mut vol = [0.0; 7];
    for rep in 0..a.reps {
        comm.barrier();
        let t1 = match one.as_mut() {
            Some(o) => {
                let t = apply(&serial, o, &pts, 0..n_one, &mut out_one)?;
                last_one = timings_vec(&o.timings());
                last_one_cpu = timings_vec(&o.cpu_timings());
                t
            }
            None => f64::NAN,
        };
        let (tn, cn) = match node.as_mut() {
            Some(s) => {
                let r = apply_node(s, &pts, n_one, &mut out_one)?;
                let t = s.timings();
                node_split = [
                    t.total,
                    t.real_space,
                    t.weights,
                    t.spreading,
                    t.fft,
                    t.kspace,
                    t.gathering,
                ];
                r
            }
            None => (f64::NAN, f64::NAN),
        };
        let mut tp = [apply(comm, &mut plan, &pts, block.clone(), &mut out)?];
        comm.all_reduce_max(&mut tp);
        let mut split = timings_vec(&plan.timings());
        comm.all_reduce_max(&mut split);
        last_all = split;
        let mut cpu = timings_vec(&plan.cpu_timings());
        comm.all_reduce_max(&mut cpu);
        last_all_cpu = cpu;
        vol = volume_vec(&plan.comm_volume());
        comm.all_reduce_max(&mut vol);
        if rank == 0 {
            best = (best.0.min(t1), best.1.min(tp[0]));
            best_node = (best_node.0.min(tn), best_node.1.min(cn));
            let c1 = last_one_cpu[0];
            best_cpu = (best_cpu.0.min(c1), best_cpu.1.min(cpu[0]));
            if one.is_some() {
                let base = t1.min(tn);
                let base_cpu = c1.min(cn);
                println!(
                    "rep {rep}: wall: EwaldPlan {tn:.3} s, 1 rank {t1:.3} s, {size} ranks {:.3} s, ratio \
                     {:.2}; CPU: EwaldPlan {cn:.3} s, 1 rank {c1:.3} s, {size} ranks {:.3} s (max over \
                     ranks), ratio {:.2}",
                    tp[0],
                    base / tp[0],
                    cpu[0],
                    base_cpu / cpu[0]
                );
            } else {
                println!(
                    "rep {rep}: {size} ranks {:.3} s wall, {:.3} s CPU (max over ranks)",
                    tp[0], cpu[0]
                );
            }
        }
    }
    if rank == 0 {
        if one.is_some() {
            let t = &node_split;
            println!(
                "  EwaldPlan wall: total {:.3} real {:.3} weights {:.3} spread {:.3} fft {:.3} kspace {:.3} \
                 gather {:.3}",
                t[0], t[1], t[2], t[3], t[4], t[5], t[6]
            );
            print_split("1 rank", &last_one);
            print_split("1 r CPU", &last_one_cpu);
        }
        print_split(&format!("{size} ranks"), &last_all);
        print_split(&format!("{size} r CPU"), &last_all_cpu);
        println!(
            "  bytes sent per rank (max over ranks): migrate {:.3e} ghosts {:.3e} fold {:.3e} fft {:.3e} \
             unfold {:.3e} return {:.3e} total {:.3e}",
            vol[0], vol[1], vol[2], vol[3], vol[4], vol[5], vol[6]
        );
        if one.is_some() {
            println!(
                "best of {}: wall: EwaldPlan {:.3} s, 1 rank {:.3} s, {size} ranks {:.3} s, speedup {:.2} \
                 (against the faster 1-rank code); CPU: EwaldPlan {:.3} s, 1 rank {:.3} s, {size} ranks \
                 {:.3} s (slowest rank), ratio {:.2}",
                a.reps,
                best_node.0,
                best.0,
                best.1,
                best.0.min(best_node.0) / best.1,
                best_node.1,
                best_cpu.0,
                best_cpu.1,
                best_cpu.0.min(best_node.1) / best_cpu.1
            );
        } else {
            println!("best of {}: {size} ranks {:.3} s", a.reps, best.1);
        }
        // Compute rates for the model (fmm/SCALING.md), from the 1-rank run when there is one.
        let (t, nn, p) = match &one {
            Some(o) => (&last_one, n_one as f64, o.params().clone()),
            None => (&last_all, n_all as f64, plan.params().clone()),
        };
        let threads = rayon::current_num_threads() as f64;
        let ncomp = match a.kernel {
            KernelKind::Stokeslet => 3.0,
            KernelKind::Stresslet => 6.0,
        };
        // pairs within r_c of uniform points: N (N/V) (4/3) pi r_c^3
        let pairs = nn * nn * 4.0 / 3.0 * std::f64::consts::PI * p.r_c.powi(3);
        let pp = (p.support as f64).powi(3);
        let mg = (p.grid[0] * p.grid[1] * p.grid[2]) as f64;
        let ranks_used = if one.is_some() { 1.0 } else { size as f64 };
        let core_s = |x: f64| x * threads * ranks_used;
        println!(
            "rates (core-seconds): real space {:.2e} s/pair ({pairs:.2e} pairs); spreading {:.2e} s per \
             point-component-window point; gathering {:.2e} s per point-component-window point; \
             FFT {:.2e} s per grid point per transform ({} transforms of {mg:.2e} points)",
            core_s(t[4]) / pairs,
            core_s(t[6]) / (nn * ncomp * pp),
            core_s(t[11]) / (nn * 3.0 * pp),
            core_s(t[8]) / (mg * (ncomp + 3.0)),
            ncomp + 3.0
        );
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
    let parsed = parse_args();
    let code = match comm.agree(parsed.as_ref().map(|_| ()).map_err(Clone::clone)) {
        Err(e) => {
            if e.is_reporter() {
                eprintln!("error: {e}");
            }
            ExitCode::from(2)
        }
        Ok(()) => match parsed
            .map_err(DistError::Inconsistent)
            .and_then(|a| run(&comm, &a))
        {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                let report = match &e {
                    DistError::Comm(c) => c.is_reporter(),
                    _ => true,
                };
                if report {
                    eprintln!("error: {e}");
                }
                ExitCode::from(2)
            }
        },
    };
    drop(comm);
    code
}
