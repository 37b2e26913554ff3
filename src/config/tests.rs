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
    // Box length 20 along x: spheres at x = 1 and x = 18 are 17 apart directly but 3 apart through the
    // image of the second at x = -2, less than the sum of the radii, 4.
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
fn new_object_types_and_flows_are_checked() {
    // Extensional flow parses in free space; in a periodic box it is refused before any computation.
    let free = TWO_SPHERES
        .replace("kind = \"periodic\"", "kind = \"free_space\"")
        .replace("lengths = [20.0, 10.0, 10.0]\n", "");
    let ok = parse_scene(
        &format!("{free}\n[flow]\nkind = \"extensional\"\nextension_rate_per_s = 10.0\n"),
        Path::new("<test>"),
        Path::new("."),
    );
    assert!(ok.is_ok(), "{:?}", ok.err());
    let e = err(&format!(
        "{TWO_SPHERES}\n[flow]\nkind = \"extensional\"\nextension_rate_per_s = 10.0\n"
    ));
    assert!(
        e.starts_with("flow.kind: ") && e.contains("free-space"),
        "{e}"
    );
    // A bubble needs its drive.
    let e = err(&TWO_SPHERES.replacen("[[objects]]\n", "[[objects]]\ntype = \"bubble\"\n", 1));
    assert!(e.starts_with("objects[0].drive: required"), "{e}");
    // A rigid particle takes no membrane.
    let e = err(&TWO_SPHERES.replacen(
        "[[objects]]\n",
        "[[objects]]\ntype = \"rigid\"\nmembrane = { bending_modulus_j = 1e-19 }\n",
        1,
    ));
    assert!(
        e.starts_with("objects[0].membrane.bending_modulus_j: not a parameter of type = \"rigid\""),
        "{e}"
    );
}

fn channel_scene(axis: &str, size: [f64; 2], centre: [f64; 2]) -> String {
    format!(
        r#"
[domain]
kind = "periodic"
lengths = [12.0, 16.0, 20.0]
[[walls]]
kind = "channel"
axis = "{axis}"
size = [{}, {}]
centre = [{}, {}]
edge_length = 1.0
"#,
        size[0], size[1], centre[0], centre[1]
    )
}

#[test]
fn channels_along_every_axis_span_the_period_with_normals_into_the_duct() {
    // For each axis the duct spans exactly [0, L_axis] along it (its period) and [c - w/2, c + w/2] across;
    // every face normal points from the face towards the duct's centre line (into the fluid): for a flat
    // wall face the transverse offset from the centre line is along the normal's opposite, so
    // n . (centre_line - face_centroid) equals the half width, > 0.
    let lengths = [12.0, 16.0, 20.0];
    for (axis, a) in [("x", 0usize), ("y", 1), ("z", 2)] {
        let t = super::scene::transverse_axes(a);
        let size = [6.0, 8.0];
        let centre = [0.5 * lengths[t[0]], 0.5 * lengths[t[1]]];
        let scene = parse(&channel_scene(axis, size, centre)).unwrap();
        let m = &scene.walls[0].mesh;
        let lo = |k: usize| m.vertices.iter().map(|v| v[k]).fold(f64::MAX, f64::min);
        let hi = |k: usize| m.vertices.iter().map(|v| v[k]).fold(f64::MIN, f64::max);
        assert_eq!((lo(a), hi(a)), (0.0, lengths[a]), "axis {axis}");
        for k in 0..2 {
            assert!((lo(t[k]) - (centre[k] - 0.5 * size[k])).abs() < 1e-12);
            assert!((hi(t[k]) - (centre[k] + 0.5 * size[k])).abs() < 1e-12);
        }
        let normals = m.face_normals();
        for (f, n) in normals.iter().enumerate() {
            let p = m.face_points(f);
            let mut to_axis = [0.0; 3];
            for k in 0..2 {
                let c = (p[0][t[k]] + p[1][t[k]] + p[2][t[k]]) / 3.0;
                to_axis[t[k]] = centre[k] - c;
            }
            assert!(
                dot(*n, to_axis) > 0.0,
                "axis {axis}, face {f}: normal {n:?}"
            );
        }
    }
}

#[test]
fn plane_walls_point_their_normal_where_asked() {
    for (normal, axis, sign) in [
        ("+z", 2usize, 1.0),
        ("-z", 2, -1.0),
        ("+y", 1, 1.0),
        ("-x", 0, -1.0),
    ] {
        let text = format!(
            "[domain]\nkind = \"periodic\"\nlengths = [10.0, 12.0, 14.0]\n[[walls]]\nkind = \"plane\"\n\
             normal = \"{normal}\"\noffset = 3.0\nedge_length = 1.0\n"
        );
        let scene = parse(&text).unwrap();
        let m = &scene.walls[0].mesh;
        for n in m.face_normals() {
            assert!((n[axis] - sign).abs() < 1e-12, "{normal}: {n:?}");
        }
        assert!(m.vertices.iter().all(|v| v[axis] == 3.0));
    }
}

#[test]
fn off_files_are_read_in_micrometres_and_centred_on_their_centroid() {
    // An icosphere of radius 2 um centred at (1, 1, 1) written to OFF, placed at (5, 5, 5) with L0 = 2 um:
    // the dimensionless mesh is a unit sphere around (2.5, 2.5, 2.5). Up to round-off in the OFF text
    // (shortest round-trip floats) and the centroid (1e-12).
    let dir = std::env::temp_dir().join(format!("hemobim-config-off-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut m = crate::mesh::icosphere(2, 2.0).unwrap();
    m.translate([1.0, 1.0, 1.0]);
    crate::mesh::write_off(&m, dir.join("ball.off")).unwrap();
    let text = r#"
[units]
length_um = 2.0
[domain]
kind = "periodic"
lengths = [10.0, 10.0, 10.0]
[[objects]]
shape = { kind = "off", file = "ball.off" }
position = [5.0, 5.0, 5.0]
"#;
    let scene = parse_scene(text, Path::new("scene.toml"), &dir).unwrap();
    let o = &scene.objects[0];
    assert_eq!(o.level, None);
    for v in &o.mesh.vertices {
        let d = sub(*v, [2.5, 2.5, 2.5]);
        assert!((dot(d, d).sqrt() - 1.0).abs() < 1e-12);
    }
}

#[test]
fn bending_method_is_read_by_name_and_refused_where_it_has_no_meaning() {
    use crate::config::physics::ObjectPhysics;
    use crate::mechanics::bending::BendingMethod;
    let with = |membrane: &str, kind: &str| {
        TWO_SPHERES.replacen(
            "[[objects]]\n",
            &format!("[[objects]]\ntype = \"{kind}\"\nmembrane = {membrane}\n"),
            1,
        )
    };
    let method_of = |p: &Option<ObjectPhysics>| match p {
        Some(ObjectPhysics::RedBloodCell { bending_method, .. })
        | Some(ObjectPhysics::Capsule { bending_method, .. })
        | Some(ObjectPhysics::Vesicle { bending_method, .. }) => Some(*bending_method),
        _ => None,
    };
    // The default stays method C for every type; each of the five names selects its method.
    for kind in ["rbc", "vesicle"] {
        let s = parse(&with("{ bending_modulus_j = 2e-19 }", kind)).unwrap();
        assert_eq!(
            method_of(&s.objects[0].physics),
            Some(BendingMethod::CotangentStrongC)
        );
    }
    for m in BendingMethod::ALL {
        assert_eq!(BendingMethod::from_name(m.name()), Some(m));
        let s = parse(&with(
            &format!(
                "{{ bending_modulus_j = 2e-19, bending_method = \"{}\" }}",
                m.name()
            ),
            "rbc",
        ))
        .unwrap();
        assert_eq!(method_of(&s.objects[0].physics), Some(m));
    }
    let s = parse(&with(
        "{ law = \"skalak\", shear_modulus_n_per_m = 5e-6, area_ratio = 10.0, bending_modulus_j = 2e-19, \
         bending_method = \"fitting\" }",
        "capsule",
    ))
    .unwrap();
    assert_eq!(
        method_of(&s.objects[0].physics),
        Some(BendingMethod::FittingE)
    );
    // An unknown name names the field, the value and what is allowed.
    let e = err(&with("{ bending_method = \"C\" }", "rbc"));
    assert!(
        e.starts_with("objects[0].membrane.bending_method = \"C\": ")
            && e.contains("\"cotangent_strong\" (C)"),
        "{e}"
    );
    // A capsule without a bending modulus has no bending to discretise; a drop has none at all.
    let e = err(&with(
        "{ shear_modulus_n_per_m = 5e-6, bending_method = \"dihedral\" }",
        "capsule",
    ));
    assert!(
        e.starts_with("objects[0].membrane.bending_method: only with bending_modulus_j"),
        "{e}"
    );
    let e = err(&with(
        "{ surface_tension_n_per_m = 1e-3, bending_method = \"dihedral\" }",
        "drop",
    ));
    assert!(
        e.starts_with("objects[0].membrane.bending_method: not a parameter of type = \"drop\""),
        "{e}"
    );
}
