//! Probe of the free-space plan's error against the direct sum when one parameter is changed.
use hemobim_fmm::direct::free_space_stokeslet;
use hemobim_fmm::freespace::{FreeSpaceOptions, FreeSpacePlan};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn main() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let n = 3000;
    let src: Vec<[f64; 3]> = (0..n)
        .map(|_| std::array::from_fn(|_| rng.gen_range(-0.5..0.5)))
        .collect();
    let tg: Vec<[f64; 3]> = (0..400)
        .map(|_| std::array::from_fn(|_| rng.gen_range(-0.5..0.5)))
        .collect();
    let f: Vec<[f64; 3]> = (0..n)
        .map(|_| std::array::from_fn(|_| rng.gen_range(-1.0..1.0)))
        .collect();
    let r = free_space_stokeslet(&src, &f, &tg).unwrap();
    let tol: f64 = std::env::args().nth(1).map_or(1e-6, |s| s.parse().unwrap());
    let xi: f64 = std::env::args().nth(2).map_or(10.0, |s| s.parse().unwrap());
    let mut o = FreeSpaceOptions::new(tol);
    o.xi = Some(xi);
    let base = FreeSpacePlan::parameters(&src, &tg, &o).unwrap();
    println!("{base:?}");
    for (name, mm, ms, mg, mr) in [
        ("base", 1.0, 0, 1.0, 1.0),
        ("margin x1.5", 1.5, 0, 1.0, 1.0),
        ("support +3", 1.0, 3, 1.0, 1.0),
        ("grid x1.4", 1.0, 0, 1.4, 1.0),
        ("rc x1.3", 1.0, 0, 1.0, 1.3),
    ] {
        let mut p = base.clone();
        let diag = p.truncation_radius - p.margin;
        p.margin *= mm;
        p.truncation_radius = diag + p.margin;
        for d in 0..3 {
            let l = p.hi[d] - p.lo[d];
            p.fft_box[d] = l + p.truncation_radius + p.margin;
            p.grid[d] = hemobim_fmm::ewald::params::fast_size(
                (p.grid[d] as f64 * mg * mm.max(1.0)) as usize,
            );
        }
        p.support += ms;
        p.r_c *= mr;
        for d in 0..3 {
            p.real_box[d] = p.hi[d] - p.lo[d] + p.r_c * 1.0001;
        }
        let mut plan = FreeSpacePlan::with_parameters(&src, &tg, o.clone(), p).unwrap();
        let mut u = vec![[0.0; 3]; tg.len()];
        plan.apply_stokeslet(&f, &mut u).unwrap();
        let (mut e, mut nn) = (0.0, 0.0);
        for (a, b) in u.iter().zip(&r) {
            for d in 0..3 {
                e += (a[d] - b[d]).powi(2);
                nn += b[d] * b[d];
            }
        }
        println!("{name}: {:.3e}", (e / nn).sqrt());
    }
}
