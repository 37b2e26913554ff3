//! Scratch probe: one entry of the stable-step map (law, integrator, level).
use hemobim::scene::integrate::Method;
use hemobim::validate::{MapLaw, stable_step};
fn main() {
    let a: Vec<String> = std::env::args().collect();
    let law = match a[1].as_str() {
        "bending" => MapLaw::Bending,
        "neo_hookean" => MapLaw::NeoHookean,
        "skalak" => MapLaw::Skalak,
        _ => MapLaw::Tension,
    };
    let method = match a[2].as_str() {
        "euler" => Method::Euler,
        "rk4" => Method::Rk4,
        _ => Method::Heun,
    };
    let level: u32 = a[3].parse().unwrap();
    let t = std::time::Instant::now();
    let e = stable_step(law, method, level, 20, 4).unwrap();
    println!(
        "{} {} level {} h {:.4} stable {:.4e} unstable {:.4e} mode {:.4e} ratio {:.3} adaptive {:.4e} ({:.0} s)",
        a[1],
        a[2],
        level,
        e.h,
        e.dt_stable,
        e.dt_unstable,
        e.dt_mode,
        e.dt_stable / e.dt_mode,
        e.dt_adaptive,
        t.elapsed().as_secs_f64()
    );
}
