//! One entry of the stable-step map (`hemobim validate stable_step_map`, module
//! `hemobim::validate::stability_map`): the largest stable fixed step of a force law with an integrator at
//! an icosphere level, by bisection (20 steps per trial, 4 bisections), beside the mode-analysis limit and
//! the step `hemobim run` takes.
//!
//! `cargo run --release --example stable_step_probe -- LAW INTEGRATOR LEVEL` with LAW one of `bending`,
//! `neo_hookean`, `skalak`, `tension` and INTEGRATOR one of `euler`, `rk2` (Heun), `rk4`. Level 3 takes
//! about a minute, level 4 (dense solves at 2562 vertices) more than a quarter of an hour.

use hemobim::scene::integrate::Method;
use hemobim::validate::{MapLaw, stable_step};

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let usage = "usage: stable_step_probe bending|neo_hookean|skalak|tension euler|rk2|rk4 LEVEL";
    if a.len() != 4 {
        eprintln!("{usage}");
        std::process::exit(2);
    }
    let law = match a[1].as_str() {
        "bending" => MapLaw::Bending,
        "neo_hookean" => MapLaw::NeoHookean,
        "skalak" => MapLaw::Skalak,
        "tension" => MapLaw::Tension,
        other => {
            eprintln!("unknown law {other:?}; {usage}");
            std::process::exit(2);
        }
    };
    let method = match a[2].as_str() {
        "euler" => Method::Euler,
        "rk2" => Method::Heun,
        "rk4" => Method::Rk4,
        other => {
            eprintln!("unknown integrator {other:?}; {usage}");
            std::process::exit(2);
        }
    };
    let Ok(level) = a[3].parse::<u32>() else {
        eprintln!("LEVEL must be a non-negative integer; {usage}");
        std::process::exit(2);
    };
    let t = std::time::Instant::now();
    match stable_step(law, method, level, 20, 4) {
        Ok(e) => println!(
            "{} {} level {} h {:.4} stable {:.4e} unstable {:.4e} mode {:.4e} ratio {:.3} adaptive {:.4e} \
             ({:.0} s)",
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
        ),
        Err(e) => {
            eprintln!("{e}");
            std::process::exit(1);
        }
    }
}
