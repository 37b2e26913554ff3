//! Short runs (a few steps each, seconds in release) of the physics paths of `hemobim run` beyond the
//! free-space capsule: bubbles with a prescribed or gas-pressure drive, vesicles, rigid particles, a
//! periodic channel with walls, and the extensional and quadratic background flows. Each test holds the run
//! to an exact statement about the physics (a prescribed volume, a rigid motion, a symmetry, an energy that
//! viscous flow can only dissipate), with the tolerance from the time integrator's or solver's error.

use std::collections::HashMap;
use std::f64::consts::PI;
use std::path::Path;

use hemobim::config::parse_scene;
use hemobim::scene::run::RunSummary;

mod run_common;
use run_common::{mesh_volume, run_and_read};

fn run(name: &str, text: &str) -> (RunSummary, Vec<HashMap<String, f64>>) {
    let scene = parse_scene(text, Path::new("<run_physics test>"), Path::new(".")).unwrap();
    run_and_read(&format!("run_physics_{name}"), &scene)
}

const BUBBLE: &str = r#"
tolerance = 1e-5
[domain]
kind = "free_space"
[time]
integrator = "rk2"
safety = 0.5
t_end_s = T_END
volume_correction = false
[output]
folder = "unused"
frame_every = 100
[[objects]]
name = "bubble"
type = "bubble"
shape = { kind = "sphere", radius = 2.0 }
mesh = { level LEVEL }
position = [0.0, 0.0, 0.0]
SHELL
DRIVE
"#;

/// The relative deviation `(V(t) - V_exact(t))/(eps V0)` at the end of a quarter period of a prescribed
/// volume drive, with the volume correction off, at mesh `level`.
fn bubble_volume_error(level: u32) -> f64 {
    let f = 1.0e6;
    let t_end = 0.25 / f;
    let eps = 0.1;
    let text = BUBBLE
        .replace("T_END", &format!("{t_end:e}"))
        .replace("LEVEL", &format!("= {level}"))
        .replace(
            "SHELL",
            "membrane = { shell = \"constant\", surface_tension_n_per_m = 1e-6 }",
        )
        .replace(
            "DRIVE",
            &format!(
                "drive = {{ kind = \"prescribed\", amplitude = {eps}, frequency_hz = {f:e} }}"
            ),
        );
    let (summary, rows) = run(&format!("bubble_prescribed_{level}"), &text);
    let v0 = rows[0]["bubble_volume"];
    let faces = hemobim::mesh::icosphere(level, 1.0).unwrap().faces;
    let v = mesh_volume(&summary.positions[0], &faces);
    assert!(summary.steps >= 8, "{} steps", summary.steps);
    let exact = v0 * (1.0 + eps * (2.0 * PI * f * t_end).sin());
    (v - exact) / (eps * v0)
}

/// With the volume correction off, the bubble's volume is what the boundary integral system's flux
/// condition (the Wielandt term of eq. (3.5)) gives. The continuous equation fixes `oint u . n = Q`
/// exactly; discretely the flux of the double layer's `n` mode, which the deflation relies on, carries the
/// O(h^2) discretisation error of the operator, so `V(t)` follows the prescribed `V0 (1 + eps sin(2 pi f t))`
/// only to O(h^2) (measured: 15 %, 4 % and 1.2 % of the amplitude at levels 1, 2 and 3). Heun's error on
/// the quadrature of `Q` is below `4e-3` of the amplitude (8 or more steps per quarter period). The test
/// holds the deviation to second-order convergence: halving h must cut it by at least 2 (4 expected).
/// (With `volume_correction = true` the run restores the prescribed `V(t)` after every step.)
#[test]
fn bubble_volume_follows_the_prescribed_drive_to_second_order() {
    let e1 = bubble_volume_error(1);
    let e2 = bubble_volume_error(2);
    assert!(e2.abs() < 0.5 * e1.abs(), "levels 1, 2: {e1:e}, {e2:e}");
    assert!(e2.abs() < 0.1, "level 2: {e2:e}");
}

/// The gas-pressure law: a positive acoustic pressure `p0 + p_a sin(2 pi f t)` at the start compresses the
/// bubble (the gas pressure must rise to balance it), so its volume falls below the rest volume.
#[test]
fn gas_pressure_bubble_is_compressed_by_positive_acoustic_pressure() {
    let f = 1.0e6;
    let text = BUBBLE
        .replace("T_END", &format!("{:e}", 0.1 / f))
        .replace("LEVEL", "= 1")
        .replace("SHELL", "membrane = { shell = \"marmottant\" }")
        .replace(
        "DRIVE",
        &format!(
            "drive = {{ kind = \"gas_pressure\", pressure_amplitude_pa = 5e4, frequency_hz = {f:e} }}"
        ),
    );
    let (summary, rows) = run("bubble_gas", &text);
    let last = rows.last().unwrap();
    assert!(summary.steps >= 3);
    assert!(
        last["bubble_volume"] < rows[0]["bubble_volume"],
        "{} -> {}",
        rows[0]["bubble_volume"],
        last["bubble_volume"]
    );
}

/// A vesicle relaxing from an ellipsoid at rest: bending plus the area and volume penalties is the energy of
/// the membrane, and Stokes flow can only dissipate it, so it decreases. The penalties keep the area within
/// `|sigma_bending|/k_A ~ 1e-3` of its initial value (strong by default, `k_A = 1e3 kappa_B/R^2`).
#[test]
fn vesicle_energy_decreases_with_area_held() {
    let text = r#"
tolerance = 1e-4
[domain]
kind = "free_space"
[time]
integrator = "rk2"
safety = 0.5
steps = 8
[output]
folder = "unused"
frame_every = 100
[[objects]]
name = "ves"
type = "vesicle"
shape = { kind = "ellipsoid", semi_axes = [3.0, 2.2, 1.8] }
mesh = { level = 2 }
position = [0.0, 0.0, 0.0]
"#;
    let (_, rows) = run("vesicle", text);
    let energy = |r: &HashMap<String, f64>| r["ves_bending_energy"] + r["ves_elastic_energy"];
    let (e0, e1) = (energy(&rows[0]), energy(rows.last().unwrap()));
    assert!(e1 < e0, "energy {e0} -> {e1}");
    let drift = rows.last().unwrap()["ves_area_drift"];
    assert!(drift.abs() < 1e-2, "area drift {drift}");
}

/// A rigid particle with prescribed translation and rotation moves rigidly: after `t` its vertices are the
/// initial ones rotated by `Omega t` about the centroid and shifted by `U t`. RK4 integrates the rotation
/// with a relative error per step `(Omega dt)^5/120` (here `Omega dt = 0.05`, 10 steps: `3e-9`).
#[test]
fn rigid_particle_moves_rigidly() {
    let (u, w): (f64, f64) = (1e-3, 5e3); // m/s along x, rad/s about z
    let dt = 1e-5;
    let text = format!(
        r#"
tolerance = 1e-4
[domain]
kind = "free_space"
[time]
integrator = "rk4"
dt_s = {dt:e}
steps = 10
[output]
folder = "unused"
frame_every = 100
[[objects]]
name = "rigid"
type = "rigid"
shape = {{ kind = "sphere", radius = 2.0 }}
mesh = {{ level = 1 }}
position = [0.0, 0.0, 0.0]
motion = {{ kind = "prescribed", velocity_m_per_s = [{u:e}, 0.0, 0.0], angular_velocity_rad_per_s = [0.0, 0.0, {w:e}] }}
"#
    );
    let (summary, _) = run("rigid", &text);
    let initial = hemobim::mesh::icosphere(1, 2.0).unwrap().vertices;
    let t = 10.0 * dt;
    let (c, s) = ((w * t).cos(), (w * t).sin());
    let shift = u * t * 1e6; // um
    let mut err: f64 = 0.0;
    for (p, q) in summary.positions[0].iter().zip(&initial) {
        let expect = [c * q[0] - s * q[1] + shift, s * q[0] + c * q[1], q[2]];
        for d in 0..3 {
            err = err.max((p[d] - expect[d]).abs());
        }
    }
    assert!(err < 1e-7 * 2.0, "max vertex error {err} um");
}

/// An RBC in a periodic channel of walls with an imposed mean velocity along x: it is carried downstream,
/// and the scene's mirror symmetry about the channel's centre planes (cell and duct centred, the cell's axis
/// along x) keeps it on the axis to the solver tolerance.
#[test]
fn rbc_in_a_periodic_channel_moves_downstream_on_axis() {
    let text = r#"
tolerance = 1e-3
[domain]
kind = "periodic"
lengths = [16.0, 12.0, 12.0]
[flow]
kind = "mean_velocity"
velocity_m_per_s = [1e-3, 0.0, 0.0]
[time]
integrator = "euler"
safety = 0.5
steps = 2
[output]
folder = "unused"
frame_every = 100
[[walls]]
name = "duct"
kind = "channel"
axis = "x"
size = [10.0, 10.0]
centre = [6.0, 6.0]
edge_length = 2.0
[[objects]]
name = "rbc"
type = "rbc"
shape = { kind = "discocyte", radius = 3.0 }
mesh = { level = 1 }
position = [8.0, 6.0, 6.0]
orientation = { axis = [0.0, 1.0, 0.0], angle_deg = 90.0 }
viscosity_ratio = 1.0
membrane = { area_ratio = 10.0 }
"#;
    let (_, rows) = run("channel", text);
    let (a, b) = (&rows[0], rows.last().unwrap());
    assert!(b["rbc_centroid_x"] > a["rbc_centroid_x"] + 1e-3);
    let dx = b["rbc_centroid_x"] - a["rbc_centroid_x"];
    for k in ["rbc_centroid_y", "rbc_centroid_z"] {
        assert!((b[k] - a[k]).abs() < 1e-3 * dx, "{k}: {} -> {}", a[k], b[k]);
    }
}

fn capsule_in(flow: &str, name: &str) -> Vec<HashMap<String, f64>> {
    let text = format!(
        r#"
tolerance = 1e-4
[domain]
kind = "free_space"
[flow]
{flow}
[time]
integrator = "rk2"
safety = 0.5
steps = 4
[output]
folder = "unused"
frame_every = 100
[[objects]]
name = "cap"
type = "capsule"
shape = {{ kind = "sphere", radius = 2.0 }}
mesh = {{ level = 2 }}
position = [0.0, 0.0, 0.0]
membrane = {{ shear_modulus_n_per_m = 4e-6 }}
"#
    );
    run(name, &text).1
}

/// Uniaxial extension `u = rate (x, -y/2, -z/2)` about a capsule at the origin: the icosphere and the flow
/// are symmetric under the three coordinate reflections, so the centroid stays at the origin (round-off),
/// and the capsule stretches along x.
#[test]
fn capsule_in_extensional_flow_stretches_in_place() {
    let rows = capsule_in(
        "kind = \"extensional\"\nextension_rate_per_s = 200.0",
        "extensional",
    );
    let (a, b) = (&rows[0], rows.last().unwrap());
    for k in ["cap_centroid_x", "cap_centroid_y", "cap_centroid_z"] {
        assert!(b[k].abs() < 1e-9, "{k} = {}", b[k]);
    }
    assert!(b["cap_semi_axis_max"] > a["cap_semi_axis_max"]);
    assert!(b["cap_taylor_d_3d"] > a["cap_taylor_d_3d"]);
}

/// Quadratic flow `u = U (1 - rho^2/R^2) e_x` with the capsule on the axis: it is carried along +x slower
/// than the centreline velocity (the flow is slower off the axis) and stays on the axis by symmetry.
#[test]
fn capsule_in_quadratic_flow_is_carried_along_the_axis() {
    let rows = capsule_in(
        "kind = \"quadratic\"\ncentreline_velocity_m_per_s = 1e-3\nradius_um = 8.0",
        "quadratic",
    );
    let (a, b) = (&rows[0], rows.last().unwrap());
    let dt = b["time"] - a["time"];
    let v = (b["cap_centroid_x"] - a["cap_centroid_x"]) * 1e-6 / dt;
    assert!(v > 0.0 && v < 1e-3, "centroid velocity {v} m/s");
    for k in ["cap_centroid_y", "cap_centroid_z"] {
        assert!(b[k].abs() < 1e-9, "{k} = {}", b[k]);
    }
}

/// The intrinsic viscosity of a rigid sphere in simple shear, rotating with the fluid at `Omega = -gamma/2
/// e_z` (its force- and torque-free motion), is Einstein's 5/2: the stresslet is `(20/3) pi mu a^3 E` with
/// `E_xy = gamma/2` (Batchelor 1970), divided by `mu gamma (4/3) pi a^3`. The flat-triangle discretisation
/// converges at second order in h, so the error must at least halve from level 2 to level 3 (4x expected),
/// and level 3 must be within 3 % (measured: +4.1 % at level 2, +1.0 % at level 3).
#[test]
fn rigid_sphere_in_shear_has_einstein_intrinsic_viscosity() {
    let gamma: f64 = 100.0;
    let intrinsic = |level: u32| -> f64 {
        let text = format!(
            r#"
tolerance = 1e-5
[domain]
kind = "free_space"
[flow]
kind = "shear"
shear_rate_per_s = {gamma:e}
[time]
integrator = "euler"
dt_s = 1e-6
steps = 1
[output]
folder = "unused"
frame_every = 100
[[objects]]
name = "sphere"
type = "rigid"
shape = {{ kind = "sphere", radius = 2.0 }}
mesh = {{ level = {level} }}
position = [0.0, 0.0, 0.0]
motion = {{ kind = "prescribed", angular_velocity_rad_per_s = [0.0, 0.0, {w:e}] }}
"#,
            w = -0.5 * gamma
        );
        run(&format!("einstein_{level}"), &text).1[0]["intrinsic_viscosity"]
    };
    let (e2, e3) = (intrinsic(2) - 2.5, intrinsic(3) - 2.5);
    assert!(
        e3.abs() < 0.5 * e2.abs(),
        "errors at levels 2, 3: {e2:e}, {e3:e}"
    );
    assert!(
        e3.abs() < 0.03 * 2.5,
        "errors at levels 2, 3: {e2:e}, {e3:e}"
    );
}
