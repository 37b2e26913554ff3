//! Unit tests of the scene schema and validation. The bad-scene files under `tests/bad_scenes/` are held
//! to their messages by `tests/cli_bad_scenes.rs` through the binary; here the library paths are tested.

use std::path::Path;

use super::{ConfigError, Domain, parse_scene};
use crate::mesh::vec3::{dot, sub};

const TWO_SPHERES: &str = r#"
[domain]
kind = "periodic"
lengths = [20.0, 10.0, 10.0]

[[objects]]
shape = { kind = "sphere", radius = 2.0 }
mesh = { level = 2 }
position = [5.0, 5.0, 5.0]

[[objects]]
name = "second"
shape = { kind = "sphere", radius = 2.0 }
mesh = { level = 2 }
position = [15.0, 5.0, 5.0]
"#;

fn parse(text: &str) -> Result<super::SceneConfig, ConfigError> {
    parse_scene(text, Path::new("test.toml"), Path::new("."))
}

fn err(text: &str) -> String {
    parse(text)
        .expect_err("scene should be refused")
        .to_string()
}

#[test]
fn a_good_scene_is_read_in_internal_units() {
    // With L0 = 2 um, a 20 um box is 10 long and a 2 um radius is 1: the icosphere vertices lie at distance
    // exactly 1 (to round-off) from the dimensionless centroid.
    let text = format!("[units]\nlength_um = 2.0\n{TWO_SPHERES}");
    let scene = parse(&text).unwrap();
    assert_eq!(
        scene.domain,
        Domain::Periodic {
            lengths: [10.0, 5.0, 5.0]
        }
    );
    assert_eq!(scene.objects.len(), 2);
    assert_eq!(scene.objects[0].name, "object0");
    assert_eq!(scene.objects[1].name, "second");
    let o = &scene.objects[1];
    assert_eq!(o.position, [7.5, 2.5, 2.5]);
    assert_eq!(o.mesh.n_vertices(), 162);
    // The icosphere's volume centroid is its centre by symmetry, so the centring step moves it by
    // round-off only; each vertex sits at radius 1 within 1e-12.
    for v in &o.mesh.vertices {
        let d = sub(*v, o.position);
        assert!((dot(d, d).sqrt() - 1.0).abs() < 1e-12);
    }
}

#[test]
fn euler_and_axis_angle_agree_and_rotate_right_handed() {
    // A rotation by 90 degrees about z maps the x axis to y. Euler z-y-z angles [90, 0, 0] are the same
    // rotation. A spheroid with its polar axis along z, rotated by 90 degrees about x, has its polar axis
    // along -y: its extent along y becomes the polar diameter. All exact up to round-off (1e-12).
    let base = |orientation: &str| {
        format!(
            r#"
[domain]
kind = "free_space"
[[objects]]
shape = {{ kind = "spheroid", equatorial = 1.0, polar = 3.0 }}
mesh = {{ level = 2 }}
position = [0.0, 0.0, 0.0]
{orientation}
"#
        )
    };
    let a = parse(&base(
        "orientation = { axis = [0.0, 0.0, 2.0], angle_deg = 90.0 }",
    ))
    .unwrap();
    let e = parse(&base("orientation = { euler_zyz_deg = [90.0, 0.0, 0.0] }")).unwrap();
    let ra = a.objects[0].rotation;
    let re = e.objects[0].rotation;
    for i in 0..3 {
        for j in 0..3 {
            assert!((ra[i][j] - re[i][j]).abs() < 1e-12);
        }
    }
    let x = crate::mesh::vec3::mat_vec(ra, [1.0, 0.0, 0.0]);
    assert!((x[0]).abs() < 1e-12 && (x[1] - 1.0).abs() < 1e-12 && x[2].abs() < 1e-12);
    let tilted = parse(&base(
        "orientation = { axis = [1.0, 0.0, 0.0], angle_deg = 90.0 }",
    ))
    .unwrap();
    let ys: Vec<f64> = tilted.objects[0]
        .mesh
        .vertices
        .iter()
        .map(|v| v[1])
        .collect();
    let zs: Vec<f64> = tilted.objects[0]
        .mesh
        .vertices
        .iter()
        .map(|v| v[2])
        .collect();
    let span = |v: &[f64]| {
        v.iter().cloned().fold(f64::MIN, f64::max) - v.iter().cloned().fold(f64::MAX, f64::min)
    };
    assert!((span(&ys) - 6.0).abs() < 1e-12, "{}", span(&ys));
    assert!((span(&zs) - 2.0).abs() < 1e-9, "{}", span(&zs));
}

#[test]
fn serde_errors_name_the_field_path_and_line() {
    let text = TWO_SPHERES.replace(
        "level = 2 }\nposition = [15.0",
        "level = \"two\" }\nposition = [15.0",
    );
    let e = err(&text);
    assert!(e.starts_with("objects[1].mesh.level: "), "{e}");
    assert!(e.contains("test.toml:14"), "{e}");
    let e = err(&TWO_SPHERES.replace(
        "radius = 2.0 }\nmesh = { level = 2 }\nposition = [5.0",
        "radius = 2.0, colour = 1 }\nmesh = { level = 2 }\nposition = [5.0",
    ));
    assert!(
        e.contains("objects[0].shape") && e.contains("unknown field `colour`"),
        "{e}"
    );
}

#[test]
fn semantic_errors_name_field_value_and_allowed() {
    let e = err(&TWO_SPHERES.replacen("level = 2", "level = 12", 1));
    assert!(e.starts_with("objects[0].mesh.level = 12: "), "{e}");
    assert!(e.contains("0..=6"), "{e}");
    let e = err(&TWO_SPHERES.replacen("radius = 2.0", "radius = -2.0", 1));
    assert!(e.starts_with("objects[0].shape.radius = -2: "), "{e}");
    let e = err(&TWO_SPHERES.replacen("radius = 2.0", "radius = nan", 1));
    assert!(e.starts_with("objects[0].shape.radius = NaN: "), "{e}");
    let e = err(&TWO_SPHERES.replacen("radius = 2.0", "semi_axes = [1.0, 2.0, 3.0]", 1));
    assert!(
        e.starts_with("objects[0].shape.semi_axes: not a parameter"),
        "{e}"
    );
    let e = err(&TWO_SPHERES.replace(
        "lengths = [20.0, 10.0, 10.0]",
        "lengths = [20.0, 0.0, 10.0]",
    ));
    assert!(e.starts_with("domain.lengths[1] = 0: "), "{e}");
}

#[test]
fn overlaps_and_box_placement_are_refused() {
    // Spheres of radius 2 at distance 3.9 overlap.
    let e = err(&TWO_SPHERES.replace("[15.0, 5.0, 5.0]", "[8.9, 5.0, 5.0]"));
    assert!(
        e.starts_with("objects[1]: objects[0]") && e.contains("overlap"),
        "{e}"
    );
    // At x = 19 the second sphere's image at x = -1 is 6 from the first: fine; at x = 19.9 the image
    // (x = -0.1) is 5.1 away: fine too; put the first at x = 1 and the second at 18: image distance 3.
    let e = err(&TWO_SPHERES
        .replace("[5.0, 5.0, 5.0]", "[1.0, 5.0, 5.0]")
        .replace("[15.0, 5.0, 5.0]", "[18.0, 5.0, 5.0]"));
    assert!(e.contains("periodic image shifted by [-20, 0, 0]"), "{e}");
    // A centroid outside the box.
    let e = err(&TWO_SPHERES.replace("[15.0, 5.0, 5.0]", "[25.0, 5.0, 5.0]"));
    assert!(e.starts_with("objects[1].position = [25, 5, 5]: "), "{e}");
    // An object wider than the box (radius 6 in a 10 wide box) overlaps its own image.
    let e = err(&TWO_SPHERES.replacen("radius = 2.0", "radius = 6.0", 1));
    assert!(e.contains("its own periodic image"), "{e}");
}

#[test]
fn reserved_physics_is_refused_as_not_implemented() {
    let e = err(&format!("{TWO_SPHERES}\n[flow]\nshear_rate = 1.0\n"));
    assert!(
        e.starts_with("flow: ") && e.contains("not yet implemented"),
        "{e}"
    );
    let e = err(&TWO_SPHERES.replacen("[[objects]]\n", "[[objects]]\ntype = \"rbc\"\n", 1));
    assert!(
        e.starts_with("objects[0].type: ") && e.contains("not yet implemented"),
        "{e}"
    );
}
