//! Contact repulsion in the run loop (`time.contact = true`): two capsules that a compressional flow pushes
//! together stay apart by about the contact range, and no intersection error stops the run.
//!
//! The flow `u = rate (x, -y/2, -z/2)` brings two spheres of radius 1 um at `y = +-1.25 um` (gap 0.5 um)
//! towards each other along `y`; their centres would meet after about `2 ln(1.25)/rate = 0.45/rate` without
//! interaction, and the run lasts `3/rate`. The repulsion `phi(d) = eps (r_c/d - 1)^2` diverges as the gap
//! closes, so the smallest vertex-surface distance must end inside the range (they were pushed together:
//! below `1.5 r_c`; its force balances the flow's) and well away from zero (above `0.2 r_c`).

use std::path::Path;

use hemobim::config::parse_scene;
use hemobim::mechanics::contact::ContactRepulsion;
use hemobim::mechanics::spatial::mean_edge_length;
use hemobim::mesh::TriMesh;
use hemobim::scene::run::{RunOptions, run_scene};

mod run_common;

const SCENE: &str = r#"
tolerance = 1e-3
[domain]
kind = "free_space"
[flow]
kind = "extensional"
extension_rate_per_s = 100.0
[time]
integrator = "rk2"
t_end_s = 3.0e-2
contact = true
[output]
folder = "unused"
frame_every = 100000
observables_every = 10
checkpoint_every = 100000
[[objects]]
name = "upper"
type = "capsule"
shape = { kind = "sphere", radius = 1.0 }
mesh = { level = 1 }
position = [0.0, 1.25, 0.0]
viscosity_ratio = 1.0
membrane = { law = "neo_hookean", shear_modulus_n_per_m = 2e-6 }
[[objects]]
name = "lower"
type = "capsule"
shape = { kind = "sphere", radius = 1.0 }
mesh = { level = 1 }
position = [0.0, -1.25, 0.0]
viscosity_ratio = 1.0
membrane = { law = "neo_hookean", shear_modulus_n_per_m = 2e-6 }
"#;

#[test]
fn capsules_pushed_together_stay_apart_by_about_the_range() {
    let scene = parse_scene(SCENE, Path::new("<contact test>"), Path::new(".")).unwrap();
    let initial: Vec<&TriMesh> = scene.objects.iter().map(|o| &o.mesh).collect();
    // The run's range: the default 0.5 mean edge lengths of the initial meshes.
    let r_c = 0.5 * mean_edge_length(&initial, None);
    let out = std::env::temp_dir().join(format!("hemobim_run_contact_{}", std::process::id()));
    let summary = run_scene(
        &scene,
        &RunOptions {
            out: Some(out.clone()),
            resume: None,
            start_from: None,
            progress: false,
        },
    )
    .expect("the run with contact repulsion ends without an intersection");
    let meshes: Vec<TriMesh> = summary
        .positions
        .iter()
        .zip(&scene.objects)
        .map(|(x, o)| TriMesh::new(x.clone(), o.mesh.faces.clone()))
        .collect();
    // The smallest vertex-triangle distance between the two surfaces, from a probe law of long range.
    let probe = ContactRepulsion::new(1.0, 10.0).unwrap();
    let gap = probe
        .forces(&[&meshes[0], &meshes[1]], &[])
        .unwrap()
        .min_distance;
    let rows = run_common::observables_rows(&out.join("observables.csv"));
    let _ = std::fs::remove_dir_all(&out);
    assert!(
        gap > 0.2 * r_c && gap < 1.5 * r_c,
        "smallest gap {gap} um, contact range {r_c} um"
    );
    // The observables report the repulsion: none at the start (gap 0.5 um, several ranges), pairs in range
    // at the end with a positive energy, and the smallest gap between them, which the probe above measures
    // over every vertex-triangle pair (so the reported gap, over pairs within r_c, equals it when in range).
    let (first, last) = (&rows[0], rows.last().unwrap());
    assert_eq!(first["contact_pairs"], 0.0);
    assert_eq!(first["contact_energy"], 0.0);
    assert!(
        (first["contact_min_gap"] - r_c).abs() < 1e-12 * r_c,
        "{first:?}"
    );
    assert!(
        last["contact_pairs"] > 0.0 && last["contact_energy"] > 0.0,
        "{last:?}"
    );
    let reported = last["contact_min_gap"];
    assert!(
        reported <= r_c && reported > 0.2 * r_c,
        "reported gap {reported}, range {r_c}"
    );
}
