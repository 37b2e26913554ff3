//! Checks the MPI communicator and the distributed FFT against the single-node code, on every rank.
//!
//! Run: `mpirun --bind-to none -np 4 target/release/examples/mpi_fft_check` (built by
//! `cargo build -p hemobim-fmm --release --features mpi --example mpi_fft_check`). Exits 0 when every
//! check passes, 1 on a mismatch, 2 when a rank failed (an error agreed by all ranks, printed once by
//! rank 0). Failure injection for the tests: `--inject-error R` (rank R hands the FFT a buffer one entry
//! short), `--inject-nan R` (a NaN in rank R's slab), `--inject-panic R` (rank R panics: all ranks abort).

use std::process::ExitCode;

use hemobim_fmm::PeriodicBox;
use hemobim_fmm::comm::{Comm, MpiComm};
use hemobim_fmm::dist::{DistError, DistFft3d};
use hemobim_fmm::ewald::fft3d::Fft3d;
use hemobim_fmm::ewald::spread::GridGeometry;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rustfft::num_complex::Complex64;

/// Grids of awkward sizes: odd and even M3, M1 and M2 not divisible by 2 or 4, and grids with fewer
/// planes than ranks (ranks that own nothing).
const GRIDS: [[usize; 3]; 7] = [
    [6, 10, 9],
    [5, 7, 8],
    [3, 4, 5],
    [16, 12, 10],
    [1, 1, 1],
    [2, 3, 1],
    [9, 11, 13],
];

/// Relative tolerance against the single-node FFT. Both run the same rustfft/realfft plans on the same
/// lines (only data moves differ), so they agree to round-off of one transform, O(eps log2 N) ~ 1e-15
/// relative to the largest entry; anything above 1e-13 is a layout or exchange bug, not round-off.
const TOL: f64 = 1e-13;

#[derive(Default)]
struct Injection {
    error: Option<usize>,
    nan: Option<usize>,
    panic: Option<usize>,
}

fn parse_args() -> Result<Injection, String> {
    let mut inj = Injection::default();
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let slot = match a.as_str() {
            "--inject-error" => &mut inj.error,
            "--inject-nan" => &mut inj.nan,
            "--inject-panic" => &mut inj.panic,
            _ => {
                return Err(format!(
                    "unknown argument `{a}`; allowed: --inject-error R, --inject-nan R, --inject-panic R"
                ));
            }
        };
        let v = args.next().ok_or_else(|| format!("`{a}` needs a rank"))?;
        *slot = Some(
            v.parse()
                .map_err(|_| format!("`{a}` = `{v}`: expected a rank number"))?,
        );
    }
    Ok(inj)
}

fn random_grid(m: [usize; 3], seed: u64) -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..m[0] * m[1] * m[2])
        .map(|_| rng.gen_range(-1.0..1.0))
        .collect()
}

/// Padded-grid index of grid point `(x, y, z)` in the single-node layout.
fn padded_index(g: &GridGeometry, x: usize, y: usize, z: usize) -> usize {
    ((x + g.off) * g.mp[1] + y + g.off) * g.mp[2] + z + g.off
}

/// Largest errors of one grid on this rank: forward and inverse, relative to the largest entry, and
/// whether all entries were bit-identical.
struct GridErrors {
    forward: f64,
    inverse: f64,
    identical: bool,
}

fn check_grid(
    comm: &MpiComm,
    m: [usize; 3],
    seed: u64,
    inj: &Injection,
) -> Result<GridErrors, DistError> {
    let rank = comm.rank();
    let g = random_grid(m, seed);
    // Single-node reference on the whole grid (every rank computes it).
    let bx = PeriodicBox::new([1.0, 1.0, 1.0]).expect("unit box");
    let geo = GridGeometry::new(&bx, m, 4);
    let serial = Fft3d::new(m);
    let mut padded = vec![0.0; geo.len()];
    for x in 0..m[0] {
        for y in 0..m[1] {
            for z in 0..m[2] {
                padded[padded_index(&geo, x, y, z)] = g[(x * m[1] + y) * m[2] + z];
            }
        }
    }
    let mut a = vec![Complex64::default(); serial.complex_len()];
    let mut b = vec![Complex64::default(); serial.complex_len()];
    serial.forward(&geo, &mut padded, &mut a, &mut b);
    let b_ref = b.clone();
    serial.inverse(&geo, &mut b, &mut a, &mut padded);

    let mut fft = DistFft3d::new(comm, m)?;
    let xr = fft.local_x();
    let plane = m[1] * m[2];
    let mut real = g[xr.start * plane..xr.end * plane].to_vec();
    if inj.error == Some(rank) {
        real.pop();
    }
    if inj.nan == Some(rank) && !real.is_empty() {
        let i = real.len() / 2;
        real[i] = f64::NAN;
    }
    if inj.panic == Some(rank) {
        panic!("injected panic on rank {rank}");
    }
    let mut spec = vec![Complex64::default(); fft.spectrum_len()];
    fft.forward(comm, &mut real, &mut spec)?;

    let line = fft.mzc() * m[0];
    let yr = fft.local_y();
    let want = &b_ref[yr.start * line..yr.end * line];
    let scale = b_ref.iter().map(|v| v.norm()).fold(0.0, f64::max);
    let mut identical = spec
        .iter()
        .zip(want)
        .all(|(u, v)| u.re.to_bits() == v.re.to_bits() && u.im.to_bits() == v.im.to_bits());
    let forward = spec
        .iter()
        .zip(want)
        .map(|(u, v)| (u - v).norm())
        .fold(0.0, f64::max)
        / scale;

    fft.inverse(comm, &mut spec, &mut real)?;
    let mut inverse: f64 = 0.0;
    let rscale = padded.iter().map(|v| v.abs()).fold(0.0, f64::max);
    for (xl, x) in xr.enumerate() {
        for y in 0..m[1] {
            for z in 0..m[2] {
                let (u, v) = (
                    real[(xl * m[1] + y) * m[2] + z],
                    padded[padded_index(&geo, x, y, z)],
                );
                identical &= u.to_bits() == v.to_bits();
                inverse = inverse.max((u - v).abs() / rscale);
            }
        }
    }
    Ok(GridErrors {
        forward,
        inverse,
        identical,
    })
}

/// Checks of the collectives with exactly known answers. Returns the number of failed checks on this
/// rank.
fn check_comm(comm: &MpiComm) -> Result<usize, DistError> {
    let (rank, size) = (comm.rank(), comm.size());
    let mut failed = 0;
    let mut expect = |ok: bool, what: &str| {
        if !ok {
            eprintln!("rank {rank}: comm check failed: {what}");
            failed += 1;
        }
    };
    // Sum in rank order: rank r contributes (r + 1, 1e16 (-1)^r, 0.1 r). Reference: the same additions
    // done locally in rank order, which the contract says the collective performs bit for bit.
    let contrib = |r: usize| {
        [
            (r + 1) as f64,
            if r.is_multiple_of(2) { 1e16 } else { -1e16 },
            0.1 * r as f64,
        ]
    };
    let mut v = contrib(rank);
    comm.all_reduce_sum(&mut v);
    let mut want = contrib(0);
    for r in 1..size {
        for (w, c) in want.iter_mut().zip(contrib(r)) {
            *w += c;
        }
    }
    expect(
        v.map(f64::to_bits) == want.map(f64::to_bits),
        "all_reduce_sum in rank order",
    );
    expect(
        v[0] == (size * (size + 1) / 2) as f64,
        "all_reduce_sum of 1..=size",
    );
    let mut mx = [
        rank as f64,
        -(rank as f64),
        if rank == size - 1 { f64::NAN } else { 0.0 },
    ];
    comm.all_reduce_max(&mut mx);
    expect(
        mx[0] == (size - 1) as f64 && mx[1] == 0.0 && mx[2].is_nan(),
        "all_reduce_max (NaN propagates)",
    );
    // All-to-all-v: rank r sends s + 1 entries to rank s, all equal to 1000 r + s.
    let send: Vec<f64> = (0..size)
        .flat_map(|s| std::iter::repeat_n((1000 * rank + s) as f64, s + 1))
        .collect();
    let sc: Vec<usize> = (0..size).map(|s| s + 1).collect();
    let rc = vec![rank + 1; size];
    let mut recv = vec![0.0; size * (rank + 1)];
    comm.all_to_all_v_f64(&send, &sc, &mut recv, &rc)?;
    let ok = (0..size).all(|r| {
        recv[r * (rank + 1)..(r + 1) * (rank + 1)]
            .iter()
            .all(|&x| x == (1000 * r + rank) as f64)
    });
    expect(ok, "all_to_all_v_f64 blocks");
    // Broadcasts from the last rank.
    let root = size - 1;
    let mut bytes = if rank == root {
        b"scene file text".to_vec()
    } else {
        Vec::new()
    };
    comm.broadcast_bytes(root, &mut bytes)?;
    expect(bytes == b"scene file text", "broadcast_bytes");
    let mut f = if rank == root {
        [1.25, -2.5]
    } else {
        [0.0, 0.0]
    };
    comm.broadcast_f64(root, &mut f)?;
    expect(f == [1.25, -2.5], "broadcast_f64");
    // Gather of rank-dependent lengths to rank 0.
    let local: Vec<f64> = (0..rank).map(|i| (rank * 10 + i) as f64).collect();
    let gathered = comm.gather_f64(&local)?;
    match (rank, gathered) {
        (0, Some(all)) => {
            let ok = all.len() == size
                && (0..size)
                    .all(|r| all[r] == (0..r).map(|i| (r * 10 + i) as f64).collect::<Vec<_>>());
            expect(ok, "gather_f64 to rank 0");
        }
        (0, None) => expect(false, "gather_f64 returned nothing on rank 0"),
        (_, g) => expect(g.is_none(), "gather_f64 returned data off rank 0"),
    }
    comm.agree(Ok(()))?;
    Ok(failed)
}

fn run(comm: &MpiComm, inj: &Injection) -> Result<bool, DistError> {
    let (rank, size) = (comm.rank(), comm.size());
    let threads = rayon::current_num_threads();
    let mut fails = [check_comm(comm)? as f64];
    comm.all_reduce_sum(&mut fails);
    if rank == 0 {
        println!("mpi_fft_check: {size} ranks, {threads} threads per rank");
        println!(
            "collectives: {}",
            if fails[0] == 0.0 { "ok" } else { "FAILED" }
        );
        println!(
            "{:>14} {:>12} {:>12} {:>10} {:>14}",
            "grid", "fwd rel err", "inv rel err", "bitwise", "bytes moved"
        );
    }
    let mut ok = fails[0] == 0.0;
    for (i, &m) in GRIDS.iter().enumerate() {
        let e = check_grid(comm, m, 100 + i as u64, inj)?;
        let mut errs = [e.forward, e.inverse, if e.identical { 0.0 } else { 1.0 }];
        comm.all_reduce_max(&mut errs);
        let bytes = DistFft3d::new(comm, m)?.bytes_moved();
        let pass = errs[0] <= TOL && errs[1] <= TOL;
        ok &= pass;
        if rank == 0 {
            let grid = format!("{}x{}x{}", m[0], m[1], m[2]);
            let bits = if errs[2] == 0.0 {
                "identical"
            } else {
                "differ"
            };
            println!(
                "{grid:>14} {:>12.2e} {:>12.2e} {bits:>10} {bytes:>14}{}",
                errs[0],
                errs[1],
                if pass { "" } else { "  FAILED" }
            );
        }
    }
    if rank == 0 {
        println!("{}", if ok { "all checks passed" } else { "MISMATCH" });
    }
    Ok(ok)
}

fn main() -> ExitCode {
    let comm = match MpiComm::init() {
        Ok(c) => c,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    // Argument errors are the same on every rank (same command line); agree anyway.
    let parsed = parse_args();
    let code = match comm.agree(parsed.as_ref().map(|_| ()).map_err(Clone::clone)) {
        Err(e) => {
            if e.is_reporter() {
                eprintln!("error: {e}");
            }
            ExitCode::from(2)
        }
        Ok(()) => match run(&comm, &parsed.unwrap_or_default()) {
            Ok(true) => ExitCode::SUCCESS,
            Ok(false) => ExitCode::from(1),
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
    // Finalise MPI on every rank before exiting.
    drop(comm);
    code
}
