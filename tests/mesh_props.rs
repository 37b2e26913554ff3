//! Property tests: rigid transforms preserve area, volume and quality; scaling scales them; OFF round trip is
//! exact; VTP output is well formed and refuses bad fields.

use hemobim::io::vtk::{Field, PvdSeries, vtp_string, write_vtp};
use hemobim::mesh::off::{parse_off, to_off_string};
use hemobim::mesh::transform::{is_rotation, try_rotation_from_axis_angle};
use hemobim::mesh::vec3::dist;
use hemobim::mesh::{discocyte, ellipsoid, read_off, rotation_from_axis_angle, write_off};
use proptest::prelude::{ProptestConfig, prop_assert, prop_assert_eq, proptest};
use std::path::Path;

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, rng_seed: proptest::test_runner::RngSeed::Fixed(20261213), ..ProptestConfig::default() })]

    #[test]
    fn rigid_transforms_preserve_area_and_volume(
        ax in -1.0f64..1.0, ay in -1.0f64..1.0, az in 0.1f64..1.0, angle in -7.0f64..7.0,
        dx in -50.0f64..50.0, dy in -50.0f64..50.0, dz in -50.0f64..50.0,
        cx in -5.0f64..5.0, s in 0.2f64..5.0,
    ) {
        let m0 = discocyte(2, 1.3).unwrap();
        let (a0, v0) = (m0.area(), m0.volume());
        let r = rotation_from_axis_angle([ax, ay, az], angle);
        prop_assert!(is_rotation(r, 1e-14));
        let mut m = m0.clone();
        m.rotate(r);
        m.translate([dx, dy, dz]);
        m.rotate_about(r, [cx, 0.0, -cx]);
        // Rotation and translation change each coordinate by O(1e-16 |x|) relative; with |x| up to ~100 the
        // area and volume (computed about the vertex mean) keep ~1e-13 relative accuracy.
        prop_assert!((m.area() - a0).abs() < 1e-12 * a0);
        prop_assert!((m.volume() - v0).abs() < 1e-12 * v0);
        let q0 = m0.quality();
        let q = m.quality();
        prop_assert!((q.min_angle_deg - q0.min_angle_deg).abs() < 1e-8);
        m.scale(s);
        prop_assert!((m.area() - s * s * a0).abs() < 1e-12 * s * s * a0);
        prop_assert!((m.volume() - s.powi(3) * v0).abs() < 1e-12 * s.powi(3) * v0);
        m.check_orientation().unwrap();
    }

    #[test]
    fn centroid_follows_translation(dx in -10.0f64..10.0, dy in -10.0f64..10.0, dz in -10.0f64..10.0) {
        let mut m = ellipsoid(2, [1.0, 0.5, 0.7]).unwrap();
        m.translate([dx, dy, dz]);
        prop_assert!(dist(m.centroid(), [dx, dy, dz]) < 1e-12);
    }

    #[test]
    fn off_round_trip_is_exact(seed_scale in 1e-6f64..1e6, level in 0u32..3) {
        let mut m = discocyte(level, 1.0).unwrap();
        m.scale(seed_scale);
        m.translate([std::f64::consts::PI, -1.0 / 3.0, 1e-7]);
        let back = parse_off(&to_off_string(&m), Path::new("memory.off")).unwrap();
        prop_assert_eq!(back, m);
    }
}

#[test]
fn off_file_round_trip_and_errors() {
    let dir = std::env::temp_dir().join(format!("hemobim-mesh-off-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("cell.off");
    let m = discocyte(3, 3.91).unwrap();
    write_off(&m, &path).unwrap();
    assert_eq!(read_off(&path).unwrap(), m);
    let bad = [
        ("", "empty file"),
        ("PLY\n", "expected the header"),
        (
            "OFF\n3 1 0\n0 0 0\n1 0 0\n",
            "file ends after 2 of 3 vertices",
        ),
        (
            "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 x\n3 0 1 2\n",
            "`x` is not a finite number",
        ),
        (
            "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n4 0 1 2 3\n",
            "only triangles",
        ),
        (
            "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n",
            "`7` is not in 0..3",
        ),
    ];
    for (text, msg) in bad {
        let e = parse_off(text, Path::new("bad.off"))
            .unwrap_err()
            .to_string();
        assert!(e.contains(msg) && e.contains("bad.off"), "{e}");
    }
    // Comments and counts on the header line are accepted.
    let ok = parse_off(
        "OFF 3 1 0 # counts here\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2 255 0 0\n",
        Path::new("a.off"),
    )
    .unwrap();
    assert_eq!(ok.faces, vec![[0, 1, 2]]);
    let e = read_off(dir.join("missing.off")).unwrap_err().to_string();
    assert!(e.contains("missing.off"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn rotation_errors_and_properties() {
    assert!(try_rotation_from_axis_angle([0.0; 3], 1.0).is_err());
    assert!(try_rotation_from_axis_angle([1.0, 0.0, 0.0], f64::NAN).is_err());
    // A quarter turn about z maps x to y.
    let r = rotation_from_axis_angle([0.0, 0.0, 2.0], std::f64::consts::FRAC_PI_2);
    let x = hemobim::mesh::vec3::mat_vec(r, [1.0, 0.0, 0.0]);
    assert!(dist(x, [0.0, 1.0, 0.0]) < 1e-15);
    let mut m = ellipsoid(1, [1.0, 1.0, 1.0]).unwrap();
    assert!(m.try_scale(-1.0).is_err());
    assert!(m.try_scale(2.0).is_ok());
}

#[test]
fn vtp_is_well_formed_and_checks_fields() {
    let m = discocyte(1, 1.0).unwrap();
    let h: Vec<f64> = m.vertices.iter().map(|v| v[2]).collect();
    let n = m.vertex_normals();
    let areas = m.face_areas();
    let s = vtp_string(
        &m,
        &[("z", Field::Scalar(&h)), ("normal", Field::Vector(&n))],
        &[("area", Field::Scalar(&areas))],
    )
    .unwrap();
    assert!(s.contains(&format!("NumberOfPoints=\"{}\"", m.n_vertices())));
    assert!(s.contains(&format!("NumberOfPolys=\"{}\"", m.n_faces())));
    // Every opened tag is closed.
    for tag in [
        "VTKFile",
        "PolyData",
        "Piece",
        "PointData",
        "CellData",
        "Points",
        "Polys",
    ] {
        assert_eq!(
            s.matches(&format!("<{tag}")).count(),
            s.matches(&format!("</{tag}>")).count(),
            "{tag}"
        );
    }
    assert_eq!(s.matches("<DataArray").count(), 6);
    // Point coordinates survive as text: the first point line parses back to the first vertex.
    let after = s.split("Name=\"Points\"").nth(1).unwrap();
    let line = after.lines().nth(1).unwrap();
    let p: Vec<f64> = line
        .split_whitespace()
        .map(|t| t.parse().unwrap())
        .collect();
    assert_eq!(dist([p[0], p[1], p[2]], m.vertices[0]), 0.0);
    let short = vec![0.0; 3];
    let e = vtp_string(&m, &[("h", Field::Scalar(&short))], &[])
        .unwrap_err()
        .to_string();
    assert!(e.contains("`h`") && e.contains("3 entries"), "{e}");
    let mut bad = h.clone();
    bad[4] = f64::NAN;
    let e = vtp_string(&m, &[("h", Field::Scalar(&bad))], &[])
        .unwrap_err()
        .to_string();
    assert!(e.contains("entry 4"), "{e}");
    let dir = std::env::temp_dir().join(format!("hemobim-mesh-vtp-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    write_vtp(dir.join("f0.vtp"), &m, &[("z", Field::Scalar(&h))]).unwrap();
    let mut series = PvdSeries::new(dir.join("run.pvd"));
    series.push(0.0, "f0.vtp").unwrap();
    series.push(0.5, "f1.vtp").unwrap();
    assert!(series.push(f64::NAN, "f2.vtp").is_err());
    assert_eq!(series.frames().len(), 2);
    let pvd = std::fs::read_to_string(dir.join("run.pvd")).unwrap();
    assert_eq!(pvd.matches("<DataSet").count(), 2);
    assert!(pvd.contains("timestep=\"0.5\""));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Independent base64 decoder (RFC 4648 alphabet, `=` padding) for checking the binary VTP encoding.
fn base64_decode(s: &str) -> Vec<u8> {
    let val = |c: u8| match c {
        b'A'..=b'Z' => c - b'A',
        b'a'..=b'z' => c - b'a' + 26,
        b'0'..=b'9' => c - b'0' + 52,
        b'+' => 62,
        b'/' => 63,
        _ => panic!("not base64: {c}"),
    };
    let mut out = Vec::new();
    for q in s.as_bytes().chunks(4) {
        let pad = q.iter().filter(|&&c| c == b'=').count();
        let n = q.iter().fold(0u32, |acc, &c| {
            (acc << 6) | if c == b'=' { 0 } else { u32::from(val(c)) }
        });
        let b = [(n >> 16) as u8, (n >> 8) as u8, n as u8];
        out.extend_from_slice(&b[..3 - pad]);
    }
    out
}

#[test]
fn binary_vtp_decodes_to_the_exact_points() {
    use hemobim::io::vtk::{VtpEncoding, vtp_string_encoded};
    let m = discocyte(2, 3.91).unwrap();
    let s = vtp_string_encoded(&m, &[], &[], VtpEncoding::Base64).unwrap();
    let block = s
        .split("Name=\"Points\"")
        .nth(1)
        .unwrap()
        .lines()
        .nth(1)
        .unwrap()
        .trim();
    // Header: base64 of 8 bytes is 12 characters (with one '=' of padding); then the data stream.
    let header = base64_decode(&block[..12]);
    let count = u64::from_le_bytes(header.try_into().unwrap());
    assert_eq!(count as usize, 24 * m.n_vertices());
    let data = base64_decode(&block[12..]);
    assert_eq!(data.len(), count as usize);
    for (k, v) in m.vertices.iter().enumerate() {
        for (c, &x) in v.iter().enumerate() {
            let o = 8 * (3 * k + c);
            assert_eq!(f64::from_le_bytes(data[o..o + 8].try_into().unwrap()), x);
        }
    }
}
