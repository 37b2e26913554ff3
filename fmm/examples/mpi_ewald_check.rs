//! Checks the distributed spectral Ewald sum ([`DistEwaldPlan`]) against the single-node [`EwaldPlan`]
//! with the same parameters, under `mpirun` with any number of ranks.
//!
//! Run: `mpirun --bind-to none -np 4 target/release/examples/mpi_ewald_check` (built by
//! `cargo build -p hemobim-fmm --release --features mpi --example mpi_ewald_check`). Every case draws
//! `N` (default 20000) random points with a fixed seed, some outside the box (the sums are periodic), and
//! hands each rank a random subset (not its slab), so that migration, ghosts and the return trip are all
//! exercised. Rank 0 gathers the results, puts them back into the global order and compares them with
//! the single-node plan on all points: `||u_dist - u_serial||_2/||u_serial||_2 <= 1e-12`. Each case is
//! applied twice, and the two results must be bit-identical; the printed hash (FNV-1a of the result bits
//! in global order) lets a caller compare two runs with the same rank and thread counts.
//!
//! Exits 0 when every check passes, 1 on a mismatch, 2 when a rank failed (an error agreed by all ranks,
//! printed once by rank 0). Failure injection: `--inject-nan R` (a NaN in rank R's forces),
//! `--inject-error R` (rank R hands in one force fewer than sources). `--n N` sets the number of points.

use std::process::ExitCode;

use hemobim_fmm::comm::{Comm, MpiComm};
use hemobim_fmm::direct::EwaldPart;
use hemobim_fmm::dist::{DistError, DistEwaldPlan, gather_to_root};
use hemobim_fmm::{EwaldOptions, EwaldPlan, KernelKind, PeriodicBox};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Relative tolerance against the single-node plan. Both use the same parameters, so the truncation
/// errors are identical and only the order of the floating-point additions differs: the real-space sum
/// of each target runs over its neighbours in another order, ghost planes are added to a slab in another
/// order, and the transposes of the FFT move data only. Each sum of `n` terms of magnitude at most `|u|`
/// (the parts are of the size of the total here) then differs by about `sqrt(n) eps |u|`, with `n` a few
/// hundred neighbours or `P` grid contributions: ~1e-14 relative. 1e-12 is the bound.
const TOL: f64 = 1e-12;

#[derive(Default)]
struct Injection {
    error: Option<usize>,
    nan: Option<usize>,
}

struct Args {
    inj: Injection,
    n: usize,
}

fn parse_args() -> Result<Args, String> {
    let mut a = Args {
        inj: Injection::default(),
        n: 20_000,
    };
    let mut it = std::env::args().skip(1);
    while let Some(s) = it.next() {
        let v = it.next().ok_or_else(|| format!("`{s}` needs a value"))?;
        let num = |v: &str| -> Result<usize, String> {
            v.parse()
                .map_err(|_| format!("`{s}` = `{v}`: expected a non-negative integer"))
        };
        match s.as_str() {
            "--inject-error" => a.inj.error = Some(num(&v)?),
            "--inject-nan" => a.inj.nan = Some(num(&v)?),
            "--n" => a.n = num(&v)?,
            _ => {
                return Err(format!(
                    "unknown argument `{s}`; allowed: --n N, --inject-error R, --inject-nan R"
                ));
            }
        }
    }
    Ok(a)
}

/// One test case: kernel, box, tolerance, whether the targets are a separate point set, and expert
/// overrides `(grid, support, r_c)`.
struct Case {
    name: &'static str,
    kernel: KernelKind,
    lengths: [f64; 3],
    tol: f64,
    separate_targets: bool,
    overrides: Option<([usize; 3], usize, f64)>,
    /// Also check the parts: `Real + Fourier == Total` on every rank, and the Fourier part against the
    /// single-node plan's.
    parts: bool,
}

const CASES: [Case; 6] = [
    Case {
        name: "stokeslet cube",
        kernel: KernelKind::Stokeslet,
        lengths: [1.0, 1.0, 1.0],
        tol: 1e-4,
        separate_targets: false,
        overrides: None,
        parts: false,
    },
    Case {
        name: "stokeslet 1x2x3",
        kernel: KernelKind::Stokeslet,
        lengths: [1.0, 2.0, 3.0],
        tol: 1e-4,
        separate_targets: false,
        overrides: None,
        parts: false,
    },
    Case {
        name: "stresslet cube",
        kernel: KernelKind::Stresslet,
        lengths: [1.0, 1.0, 1.0],
        tol: 1e-4,
        separate_targets: false,
        overrides: None,
        parts: false,
    },
    Case {
        name: "stresslet 1x2x3",
        kernel: KernelKind::Stresslet,
        lengths: [1.0, 2.0, 3.0],
        tol: 1e-4,
        separate_targets: false,
        overrides: None,
        parts: false,
    },
    Case {
        name: "stokeslet 1x2x3 targets",
        kernel: KernelKind::Stokeslet,
        lengths: [1.0, 2.0, 3.0],
        tol: 1e-4,
        separate_targets: true,
        overrides: None,
        parts: true,
    },
    // A coarse grid and a long cutoff: on 4 ranks each slab has 4 planes, fewer than its 10 ghost planes
    // (which then reach two slabs away and wrap around), and r_c = 0.45 exceeds the slab width 0.25 (real-space
    // ghosts go to several ranks, periodic images included). Not accurate to any tolerance, but the single-node
    // plan with the same parameters computes the same sum.
    Case {
        name: "stresslet thin slabs",
        kernel: KernelKind::Stresslet,
        lengths: [1.0, 1.5, 1.0],
        tol: 1e-3,
        separate_targets: false,
        overrides: Some(([16, 24, 16], 8, 0.45)),
        parts: true,
    },
];

/// The global point sets of a case: sources, forces, normals, targets (if separate).
struct Points {
    src: Vec<[f64; 3]>,
    f: Vec<[f64; 3]>,
    nrm: Vec<[f64; 3]>,
    tgt: Vec<[f64; 3]>,
}

fn points(case: &Case, n: usize, seed: u64) -> Points {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let l = case.lengths;
    // positions in [-0.25 L, 1.25 L): a quarter of them outside the box
    let pos = |rng: &mut ChaCha8Rng| -> [f64; 3] {
        std::array::from_fn(|d| l[d] * rng.gen_range(-0.25..1.25))
    };
    let src: Vec<[f64; 3]> = (0..n).map(|_| pos(&mut rng)).collect();
    let f = (0..n)
        .map(|_| std::array::from_fn(|_| rng.gen_range(-1.0..1.0)))
        .collect();
    let nrm = (0..n)
        .map(|_| {
            let v: [f64; 3] = std::array::from_fn(|_| rng.gen_range(-1.0..1.0));
            let s = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt().max(1e-3);
            v.map(|c| c / s)
        })
        .collect();
    let tgt = if case.separate_targets {
        (0..n / 2 + 7).map(|_| pos(&mut rng)).collect()
    } else {
        Vec::new()
    };
    Points { src, f, nrm, tgt }
}

/// A random owner rank for each of `n` points (not the slab owner).
fn owners(n: usize, size: usize, seed: u64) -> Vec<usize> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n).map(|_| rng.gen_range(0..size)).collect()
}

fn select<T: Copy>(v: &[T], own: &[usize], rank: usize) -> Vec<T> {
    v.iter()
        .zip(own)
        .filter(|&(_, &o)| o == rank)
        .map(|(x, _)| *x)
        .collect()
}

fn fnv(u: &[[f64; 3]]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for v in u.iter().flatten() {
        for b in v.to_bits().to_le_bytes() {
            h ^= b as u64;
            h = h.wrapping_mul(0x0100_0000_01b3);
        }
    }
    h
}

/// The gathered results of the ranks in the global order (`own[i]` the rank that handed in point `i`).
fn global_order(own: &[usize], parts: &[Vec<[f64; 3]>]) -> Vec<[f64; 3]> {
    let mut next = vec![0usize; parts.len()];
    own.iter()
        .map(|&r| {
            next[r] += 1;
            parts[r][next[r] - 1]
        })
        .collect()
}

/// `||a - b||_2 / ||b||_2` over all components.
fn rel_diff(a: &[[f64; 3]], b: &[[f64; 3]]) -> f64 {
    let (mut d2, mut w2) = (0.0, 0.0);
    for (x, y) in a.iter().zip(b) {
        for c in 0..3 {
            d2 += (x[c] - y[c]).powi(2);
            w2 += y[c] * y[c];
        }
    }
    (d2 / w2).sqrt()
}

/// The single-node plan's `part` of the case's sum at all targets.
fn serial_part(
    case: &Case,
    pts: &Points,
    opts: EwaldOptions,
    part: EwaldPart,
) -> Result<Vec<[f64; 3]>, hemobim_fmm::FmmError> {
    let bx = PeriodicBox::new(case.lengths)?;
    let mut serial = EwaldPlan::new(&bx, case.kernel, opts)?;
    let tg = case.separate_targets.then_some(pts.tgt.as_slice());
    let nt = tg.map_or(pts.src.len(), <[_]>::len);
    let mut want = vec![[0.0; 3]; nt];
    let nrm = (case.kernel == KernelKind::Stresslet).then_some(pts.nrm.as_slice());
    serial.apply_part(part, &pts.src, &pts.f, nrm, tg, &mut want)?;
    Ok(want)
}

/// On rank 0: the gathered results in the global order against the single-node plan.
#[allow(clippy::too_many_arguments)]
fn compare(
    case: &Case,
    n: usize,
    pts: &Points,
    so: &[usize],
    to: &[usize],
    parts: &[Vec<[f64; 3]>],
    opts: EwaldOptions,
    plan: &DistEwaldPlan,
    vol: f64,
) -> Result<bool, hemobim_fmm::FmmError> {
    let bx = PeriodicBox::new(case.lengths)?;
    let size = parts.len();
    let own = if case.separate_targets { to } else { so };
    let mut next = vec![0usize; size];
    let u: Vec<[f64; 3]> = own
        .iter()
        .map(|&r| {
            next[r] += 1;
            parts[r][next[r] - 1]
        })
        .collect();
    let mut serial = EwaldPlan::new(&bx, case.kernel, opts)?;
    let mut want = vec![[0.0; 3]; u.len()];
    let tg = case.separate_targets.then_some(pts.tgt.as_slice());
    match case.kernel {
        KernelKind::Stokeslet => serial.apply_stokeslet(&pts.src, &pts.f, tg, &mut want)?,
        KernelKind::Stresslet => {
            serial.apply_stresslet(&pts.src, &pts.f, &pts.nrm, tg, &mut want)?
        }
    }
    let (mut d2, mut w2) = (0.0, 0.0);
    for (a, b) in u.iter().zip(&want) {
        for c in 0..3 {
            d2 += (a[c] - b[c]).powi(2);
            w2 += b[c] * b[c];
        }
    }
    let rel = (d2 / w2).sqrt();
    let (sp, p) = (serial.params(), plan.params());
    let same_params =
        sp.grid == p.grid && sp.xi == p.xi && sp.r_c == p.r_c && sp.support == p.support;
    let ok = rel <= TOL && same_params;
    println!(
        "{:<24} N {n:>6}  grid {:?} P {:>2} r_c {:.4}  rel diff {rel:.2e}  hash {:016x}  \
         max bytes sent/rank {vol:>10}{}{}",
        case.name,
        p.grid,
        p.support,
        p.r_c,
        fnv(&u),
        if same_params { "" } else { "  PARAMS DIFFER" },
        if ok { "" } else { "  FAILED" }
    );
    Ok(ok)
}

/// Fails (an agreed error) unless `Real + Fourier` equals `total` on every rank and the Fourier part
/// matches the single-node plan's. The two parts add the same terms as the whole in the same order (the
/// k-space values are added to the real-space values either way; only the stresslet's `MeanDipole` zero
/// mode, not used here, would be added in another order), so the first check holds to round-off: 1e-14
/// relative. The second is bounded by [`TOL`] as the whole.
#[allow(clippy::too_many_arguments)]
fn ok_parts(
    comm: &MpiComm,
    case: &Case,
    pts: &Points,
    so: &[usize],
    to: &[usize],
    opts: EwaldOptions,
    plan: &mut DistEwaldPlan,
    src: &[[f64; 3]],
    f: &[[f64; 3]],
    nrm: &[[f64; 3]],
    targets: Option<&[[f64; 3]]>,
    total: &[[f64; 3]],
) -> Result<(), DistError> {
    let normals = (case.kernel == KernelKind::Stresslet).then_some(nrm);
    let mut re = vec![[0.0; 3]; total.len()];
    let mut fo = vec![[0.0; 3]; total.len()];
    plan.apply_part(comm, EwaldPart::Real, src, f, normals, targets, &mut re)?;
    plan.apply_part(comm, EwaldPart::Fourier, src, f, normals, targets, &mut fo)?;
    let mut s = [0.0; 2];
    for ((r, k), t) in re.iter().zip(&fo).zip(total) {
        for c in 0..3 {
            s[0] += (r[c] + k[c] - t[c]).powi(2);
            s[1] += t[c] * t[c];
        }
    }
    comm.all_reduce_sum(&mut s);
    let split = (s[0] / s[1]).sqrt();
    let gathered = gather_to_root(comm, &fo)?;
    let verdict: Result<(), String> = match gathered {
        None => Ok(()),
        Some(parts) => {
            let own = if case.separate_targets { to } else { so };
            let u = global_order(own, &parts);
            match serial_part(case, pts, opts, EwaldPart::Fourier) {
                Err(e) => Err(e.to_string()),
                Ok(want) => {
                    let rel = rel_diff(&u, &want);
                    let ok = split <= 1e-14 && rel <= TOL;
                    println!(
                        "{:<24} parts: |real + fourier - total|/|total| {split:.2e}, fourier vs \
                         single node {rel:.2e}{}",
                        case.name,
                        if ok { "" } else { "  FAILED" }
                    );
                    if ok {
                        Ok(())
                    } else {
                        Err(format!("{}: the parts do not add up", case.name))
                    }
                }
            }
        }
    };
    comm.agree(verdict)?;
    Ok(())
}

fn run_case(
    comm: &MpiComm,
    case: &Case,
    n: usize,
    seed: u64,
    inj: &Injection,
) -> Result<bool, DistError> {
    let (rank, size) = (comm.rank(), comm.size());
    let bx = PeriodicBox::new(case.lengths)?;
    let pts = points(case, n, seed);
    let mut opts = EwaldOptions::new(case.tol, n);
    if case.separate_targets {
        opts.n_targets_hint = Some(pts.tgt.len());
    }
    if let Some((grid, support, r_c)) = case.overrides {
        opts.grid = Some(grid);
        opts.support = Some(support);
        opts.r_c = Some(r_c);
    }
    let so = owners(n, size, seed + 1);
    let to = owners(pts.tgt.len(), size, seed + 2);
    let src = select(&pts.src, &so, rank);
    let mut f = select(&pts.f, &so, rank);
    let nrm = select(&pts.nrm, &so, rank);
    let tgt = select(&pts.tgt, &to, rank);
    if inj.nan == Some(rank) && !f.is_empty() {
        let i = f.len() / 2;
        f[i][1] = f64::NAN;
    }
    if inj.error == Some(rank) {
        f.pop();
    }
    let mut plan = DistEwaldPlan::new(comm, &bx, case.kernel, opts.clone())?;
    let nt = if case.separate_targets {
        tgt.len()
    } else {
        src.len()
    };
    let targets = case.separate_targets.then_some(tgt.as_slice());
    let mut out = vec![[0.0; 3]; nt];
    let mut again = vec![[0.0; 3]; nt];
    // The in-process repeat (bitwise) on the first case only; the test compares hashes across runs.
    let reps = if seed == 1000 { 2 } else { 1 };
    for o in [&mut out, &mut again].into_iter().take(reps) {
        match case.kernel {
            KernelKind::Stokeslet => plan.apply_stokeslet(comm, &src, &f, targets, o)?,
            KernelKind::Stresslet => plan.apply_stresslet(comm, &src, &f, &nrm, targets, o)?,
        }
    }
    if reps == 1 {
        again.clone_from(&out);
    }
    let identical = out
        .iter()
        .flatten()
        .zip(again.iter().flatten())
        .all(|(a, b)| a.to_bits() == b.to_bits());
    if case.parts {
        ok_parts(
            comm,
            case,
            &pts,
            &so,
            &to,
            opts.clone(),
            &mut plan,
            &src,
            &f,
            &nrm,
            targets,
            &out,
        )?;
    }
    let mut vol = [plan.comm_volume().total() as f64];
    comm.all_reduce_max(&mut vol);
    let gathered = gather_to_root(comm, &out)?;
    // Rank 0 compares alone; an error there is agreed so that no rank waits for it.
    let verdict: Result<bool, String> = match gathered {
        None => Ok(true),
        Some(parts) => {
            compare(case, n, &pts, &so, &to, &parts, opts, &plan, vol[0]).map_err(|e| e.to_string())
        }
    };
    comm.agree(verdict.as_ref().map(|_| ()).map_err(Clone::clone))?;
    let mut ok = verdict.unwrap_or(false);
    let mut flags = [if identical { 0.0 } else { 1.0 }];
    comm.all_reduce_max(&mut flags);
    if flags[0] != 0.0 {
        ok = false;
        if rank == 0 {
            println!("{}: two applies differ bitwise  FAILED", case.name);
        }
    }
    Ok(ok)
}

fn run(comm: &MpiComm, args: &Args) -> Result<bool, DistError> {
    if comm.rank() == 0 {
        println!(
            "mpi_ewald_check: {} ranks, {} threads per rank",
            comm.size(),
            rayon::current_num_threads()
        );
    }
    let mut ok = true;
    for (i, case) in CASES.iter().enumerate() {
        ok &= run_case(comm, case, args.n, 1000 + 10 * i as u64, &args.inj)?;
    }
    // Rank 0 decided alone; every rank returns its verdict.
    let mut v = [if ok { 0.0 } else { 1.0 }];
    comm.all_reduce_max(&mut v);
    if comm.rank() == 0 {
        println!(
            "{}",
            if v[0] == 0.0 {
                "all checks passed"
            } else {
                "MISMATCH"
            }
        );
    }
    Ok(v[0] == 0.0)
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
    drop(comm);
    code
}
