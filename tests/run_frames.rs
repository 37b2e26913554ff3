//! The per-vertex energy fields of `hemobim run` frames (`elastic_energy_j`, `bending_energy_j` in J): each
//! sums over the vertices to the object's energy in the observables CSV, which the mechanics tests hold to
//! the analytic energies. A capsule (Skalak + bending) in shear, three steps; and `hemobim check`'s plan
//! for a periodic scene.

use std::path::Path;

use hemobim::config::{load_scene, parse_scene};
use hemobim::scene::mesh_motion::MeshMotion;
use hemobim::scene::run::{Backend, RunOptions, RunPlan, run_scene};

const CAPSULE: &str = r#"
tolerance = 1e-4
[domain]
kind = "free_space"
[flow]
kind = "shear"
shear_rate_per_s = 500.0
[time]
integrator = "rk2"
safety = 0.5
steps = 3
[output]
folder = "unused"
frame_every = 1
[[objects]]
name = "cap"
type = "capsule"
shape = { kind = "sphere", radius = 2.0 }
mesh = { level = 1 }
position = [0.0, 0.0, 0.0]
membrane = { law = "skalak", shear_modulus_n_per_m = 5e-6, area_ratio = 10.0, bending_modulus_j = 2e-19 }
"#;

/// The values of the ascii `DataArray` named `name` in a .vtp file.
fn field(vtp: &str, name: &str) -> Vec<f64> {
    let start = vtp.find(&format!("Name=\"{name}\"")).unwrap();
    let body = &vtp[start..];
    let open = body.find('>').unwrap() + 1;
    let close = body.find("</DataArray>").unwrap();
    body[open..close]
        .split_whitespace()
        .map(|v| v.parse().unwrap())
        .collect()
}

#[test]
fn per_vertex_energies_sum_to_the_observables() {
    let scene = parse_scene(CAPSULE, Path::new("<run_frames>"), Path::new(".")).unwrap();
    let out = Path::new(env!("CARGO_TARGET_TMPDIR")).join("run_frames_capsule");
    let _ = std::fs::remove_dir_all(&out);
    run_scene(
        &scene,
        &RunOptions {
            out: Some(out.clone()),
            resume: None,
            start_from: None,
            progress: false,
        },
    )
    .unwrap();
    let csv = std::fs::read_to_string(out.join("observables.csv")).unwrap();
    let mut lines = csv.lines().filter(|l| !l.starts_with('#'));
    let header: Vec<&str> = lines
        .next()
        .unwrap()
        .split(',')
        .map(|h| h.split(' ').next().unwrap())
        .collect();
    let last: Vec<f64> = lines
        .next_back()
        .unwrap()
        .split(',')
        .map(|v| v.parse().unwrap())
        .collect();
    let col = |name: &str| last[header.iter().position(|h| *h == name).unwrap()];
    let vtp = std::fs::read_to_string(out.join("frames/cap_00003.vtp")).unwrap();
    for (f, c) in [
        ("elastic_energy_j", "cap_elastic_energy"),
        ("bending_energy_j", "cap_bending_energy"),
    ] {
        let w = field(&vtp, f);
        assert_eq!(w.len(), 42);
        assert!(w.iter().all(|x| x.is_finite() && *x >= 0.0), "{f}: {w:?}");
        let total: f64 = w.iter().sum();
        // The same sum in another order, written with 17 significant digits: round-off only.
        assert!(
            (total - col(c)).abs() <= 1e-12 * col(c).abs(),
            "{f}: sum {total} against {c} = {}",
            col(c)
        );
        assert!(total > 0.0, "{f} is zero after three steps of shear");
    }
}

#[test]
fn check_plan_of_a_periodic_channel_is_the_fast_backend_with_gmres() {
    let scene = load_scene(Path::new("configs/margination.toml")).unwrap();
    let plan = RunPlan::of(&scene).unwrap();
    assert_eq!(plan.backend, Backend::PeriodicFast);
    assert!(!plan.explicit, "walls and bubbles need GMRES");
    assert!(plan.flow.contains("mean velocity"), "{}", plan.flow);
    for (o, m) in scene.objects.iter().zip(&plan.mesh_motion) {
        let expected = match o.physics.as_ref().map(|p| p.type_name()) {
            Some("bubble" | "drop" | "vesicle") => MeshMotion::NormalRelaxed,
            _ => MeshMotion::Material,
        };
        assert_eq!(*m, expected, "{}", o.name);
    }
}
