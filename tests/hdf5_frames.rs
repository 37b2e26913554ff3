//! The HDF5 frame file and its XDMF sidecar (feature `hdf5`): frames read back bitwise with the hdf5 crate
//! directly (not through the writer), the sidecar parsed as XML with every dataset it names opened and its
//! shape and type checked against the file, changed connectivity, resume with truncation equal to a straight
//! run, and bad input refused before anything is written.
//!
//! Run: `cargo test --release --features hdf5 --test hdf5_frames`.
#![cfg(feature = "hdf5")]

use std::path::{Path, PathBuf};

use hemobim::io::hdf5::{FORMAT_NAME, FORMAT_VERSION, FrameFile, FramePart, Hdf5Error};
use hemobim::io::vtk::Field;
use hemobim::mesh::TriMesh;
use hemobim::mesh::generators::{ellipsoid, icosphere};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn scratch(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("hdf5_frames_{name}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Awkward values that a lossy path would change: signed zero, subnormals, extremes, random bits.
fn awkward(rng: &mut ChaCha8Rng, n: usize) -> Vec<f64> {
    let special = [
        -0.0,
        5e-324,
        -2.2250738585072014e-308,
        f64::MAX,
        f64::MIN_POSITIVE,
        1.0 / 3.0,
    ];
    (0..n)
        .map(|i| {
            special
                .get(i)
                .copied()
                .unwrap_or_else(|| f64::from_bits(rng.r#gen::<u64>() & !(0x7ff << 52)) * 1e3)
        })
        .collect()
}

/// The content of one object at one frame.
#[derive(Clone)]
struct Frame {
    mesh: TriMesh,
    velocity: Vec<[f64; 3]>,
    curvature: Vec<f64>,
}

fn frame(rng: &mut ChaCha8Rng, mesh: &TriMesh) -> Frame {
    let n = mesh.vertices.len();
    let mut mesh = mesh.clone();
    for v in &mut mesh.vertices {
        for c in v.iter_mut() {
            *c += rng.gen_range(-0.1..0.1);
        }
    }
    let flat = awkward(rng, 3 * n);
    Frame {
        mesh,
        velocity: flat.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect(),
        curvature: awkward(rng, n),
    }
}

fn write(file: &mut FrameFile, t: f64, objects: &[(&str, &Frame)]) -> Result<usize, Hdf5Error> {
    let fields: Vec<[(&str, Field); 2]> = objects
        .iter()
        .map(|(_, f)| {
            [
                ("velocity_m_per_s", Field::Vector(&f.velocity)),
                ("mean_curvature_per_um", Field::Scalar(&f.curvature)),
            ]
        })
        .collect();
    let parts: Vec<FramePart> = objects
        .iter()
        .zip(&fields)
        .map(|((name, f), fields)| FramePart {
            name,
            mesh: &f.mesh,
            point_data: fields,
        })
        .collect();
    file.write_frame(t, &parts)
}

/// Two objects over `n` frames with fixed seeds; the second object's triangles change at frame 2.
fn series(n: usize) -> (Vec<f64>, Vec<[Frame; 2]>) {
    let mut rng = ChaCha8Rng::seed_from_u64(20261213);
    let a = icosphere(1, 1.0).unwrap();
    let b = ellipsoid(2, [1.0, 0.5, 0.3]).unwrap();
    let mut b_flipped = b.clone();
    for f in &mut b_flipped.faces {
        f.swap(1, 2);
    }
    let times: Vec<f64> = (0..n).map(|k| 1.5e-4 * k as f64 + 1e-7 / 3.0).collect();
    let frames = (0..n)
        .map(|k| {
            [
                frame(&mut rng, &a),
                frame(&mut rng, if k >= 2 { &b_flipped } else { &b }),
            ]
        })
        .collect();
    (times, frames)
}

fn write_series(dir: &Path, times: &[f64], frames: &[[Frame; 2]]) -> FrameFile {
    let mut file = FrameFile::create(
        dir.join("frames.h5"),
        &[("time_unit", "s"), ("length_unit", "um")],
    )
    .unwrap();
    for (t, [a, b]) in times.iter().zip(frames) {
        write(&mut file, *t, &[("cell_a", a), ("cell_b", b)]).unwrap();
    }
    file
}

fn bits(x: &[f64]) -> Vec<u64> {
    x.iter().map(|v| v.to_bits()).collect()
}

#[test]
fn frames_read_back_bitwise() {
    let dir = scratch("bitwise");
    let (times, frames) = series(4);
    let file = write_series(&dir, &times, &frames);
    assert_eq!(file.frames(), 4);

    let h5 = hdf5::File::open(dir.join("frames.h5")).unwrap();
    let format: hdf5::types::VarLenUnicode = h5.attr("format").unwrap().read_scalar().unwrap();
    assert_eq!(format.as_str(), FORMAT_NAME);
    assert_eq!(
        h5.attr("format_version")
            .unwrap()
            .read_scalar::<u32>()
            .unwrap(),
        FORMAT_VERSION
    );
    let unit: hdf5::types::VarLenUnicode = h5.attr("length_unit").unwrap().read_scalar().unwrap();
    assert_eq!(unit.as_str(), "um");
    assert_eq!(
        bits(&h5.dataset("time").unwrap().read_raw::<f64>().unwrap()),
        bits(&times)
    );
    for (k, pair) in frames.iter().enumerate() {
        for (name, f) in ["cell_a", "cell_b"].iter().zip(pair) {
            let g = format!("objects/{name}/frames/{k:06}");
            let pos = h5.dataset(&format!("{g}/positions")).unwrap();
            assert_eq!(pos.shape(), vec![f.mesh.vertices.len(), 3]);
            assert_eq!(
                bits(&pos.read_raw::<f64>().unwrap()),
                bits(f.mesh.vertices.as_flattened())
            );
            let vel = h5.dataset(&format!("{g}/velocity_m_per_s")).unwrap();
            assert_eq!(vel.shape(), vec![f.velocity.len(), 3]);
            assert_eq!(
                bits(&vel.read_raw::<f64>().unwrap()),
                bits(f.velocity.as_flattened())
            );
            let h = h5.dataset(&format!("{g}/mean_curvature_per_um")).unwrap();
            assert_eq!(h.shape(), vec![f.curvature.len()]);
            assert_eq!(bits(&h.read_raw::<f64>().unwrap()), bits(&f.curvature));
        }
    }
    // Connectivity: once per object, and again only where cell_b's triangles changed (frame 2).
    let faces = |path: &str| -> Vec<i64> { h5.dataset(path).unwrap().read_raw().unwrap() };
    let flat =
        |m: &TriMesh| -> Vec<i64> { m.faces.as_flattened().iter().map(|&i| i as i64).collect() };
    assert_eq!(
        faces("objects/cell_a/connectivity"),
        flat(&frames[0][0].mesh)
    );
    assert_eq!(
        faces("objects/cell_b/connectivity"),
        flat(&frames[0][1].mesh)
    );
    assert_eq!(
        faces("objects/cell_b/frames/000002/connectivity"),
        flat(&frames[2][1].mesh)
    );
    for (name, k) in [("cell_a", 1), ("cell_a", 2), ("cell_b", 1), ("cell_b", 3)] {
        assert!(
            !h5.link_exists(&format!("objects/{name}/frames/{k:06}/connectivity")),
            "{name} frame {k} repeats unchanged connectivity"
        );
    }
    let index = file.index();
    assert_eq!(index[1].parts[1].topology, "/objects/cell_b/connectivity");
    assert_eq!(
        index[3].parts[1].topology,
        "/objects/cell_b/frames/000002/connectivity"
    );
}

/// Parses the sidecar as XML and checks every `DataItem` against the HDF5 file: the file it names exists
/// beside the sidecar, the dataset exists, its shape equals `Dimensions`, and its type equals
/// `DataType`/`Precision`; topology counts equal the triangles, and the times equal `/time`.
fn check_sidecar(xmf: &Path, expect_frames: usize) {
    let text = std::fs::read_to_string(xmf).unwrap();
    let doc = roxmltree::Document::parse(&text).expect("the sidecar is well-formed XML");
    let root = doc.root_element();
    assert_eq!(root.tag_name().name(), "Xdmf");
    assert_eq!(root.attribute("Version"), Some("3.0"));
    let series = root
        .descendants()
        .find(|n| n.attribute("CollectionType") == Some("Temporal"))
        .expect("a temporal collection");
    let steps: Vec<_> = series
        .children()
        .filter(|n| n.has_tag_name("Grid"))
        .collect();
    assert_eq!(steps.len(), expect_frames);
    let dir = xmf.parent().unwrap();
    let mut times = Vec::new();
    let mut opened: Option<(String, hdf5::File)> = None;
    let mut items = 0;
    for step in &steps {
        let t = step
            .children()
            .find(|n| n.has_tag_name("Time"))
            .expect("a Time");
        times.push(t.attribute("Value").unwrap().parse::<f64>().unwrap());
        for grid in step.children().filter(|n| n.has_tag_name("Grid")) {
            assert_eq!(grid.attribute("GridType"), Some("Uniform"));
            for item in grid.descendants().filter(|n| n.has_tag_name("DataItem")) {
                items += 1;
                assert_eq!(item.attribute("Format"), Some("HDF"));
                let href = item.text().unwrap().trim();
                let (file, path) = href.split_once(':').unwrap();
                if opened.as_ref().is_none_or(|(f, _)| f != file) {
                    assert!(
                        dir.join(file).is_file(),
                        "{file} named by the sidecar exists"
                    );
                    opened = Some((file.to_string(), hdf5::File::open(dir.join(file)).unwrap()));
                }
                let h5 = &opened.as_ref().unwrap().1;
                let ds = h5.dataset(path).unwrap_or_else(|e| panic!("{href}: {e}"));
                let dims: Vec<usize> = item
                    .attribute("Dimensions")
                    .unwrap()
                    .split_whitespace()
                    .map(|d| d.parse().unwrap())
                    .collect();
                assert_eq!(ds.shape(), dims, "{href}");
                let dtype = ds.dtype().unwrap();
                let precision: usize = item.attribute("Precision").unwrap().parse().unwrap();
                assert_eq!(dtype.size(), precision, "{href}");
                match item.attribute("DataType") {
                    Some("Float") => assert!(dtype.is::<f64>(), "{href}"),
                    Some("Int") => assert!(dtype.is::<i64>(), "{href}"),
                    other => panic!("{href}: DataType {other:?}"),
                }
                let parent = item.parent_element().unwrap();
                if parent.has_tag_name("Topology") {
                    let n: usize = parent
                        .attribute("NumberOfElements")
                        .unwrap()
                        .parse()
                        .unwrap();
                    assert_eq!(dims, vec![n, 3], "{href}");
                }
            }
        }
    }
    assert!(items > 0);
    let h5 = hdf5::File::open(xmf.with_extension("h5")).unwrap();
    assert_eq!(
        bits(&times),
        bits(&h5.dataset("time").unwrap().read_raw::<f64>().unwrap())
    );
}

#[test]
fn sidecar_is_xml_naming_datasets_that_exist_with_their_shapes() {
    let dir = scratch("sidecar");
    let (times, frames) = series(3);
    let file = write_series(&dir, &times, &frames);
    assert_eq!(file.xdmf_path(), dir.join("frames.xmf"));
    check_sidecar(file.xdmf_path(), 3);
    // 2 objects x 3 frames x (topology, geometry, 2 fields).
    let text = std::fs::read_to_string(file.xdmf_path()).unwrap();
    assert_eq!(text.matches("<DataItem").count(), 2 * 3 * 4);
}

#[test]
fn resumed_file_equals_a_straight_run() {
    let (times, frames) = series(5);
    let straight = scratch("straight");
    write_series(&straight, &times, &frames);

    // An interrupted run wrote all five frames, but its checkpoint is at frame 2's time: frames 3 and 4 are
    // dropped on resume and written again by the resumed run.
    let resumed = scratch("resumed");
    write_series(&resumed, &times, &frames);
    let mut file = FrameFile::resume(resumed.join("frames.h5"), times[2]).unwrap();
    assert_eq!(file.frames(), 3);
    check_sidecar(file.xdmf_path(), 3);
    for k in 3..5 {
        let [a, b] = &frames[k];
        assert_eq!(
            write(&mut file, times[k], &[("cell_a", a), ("cell_b", b)]).unwrap(),
            k
        );
    }
    check_sidecar(file.xdmf_path(), 5);
    assert_eq!(
        std::fs::read_to_string(straight.join("frames.xmf")).unwrap(),
        std::fs::read_to_string(resumed.join("frames.xmf")).unwrap(),
        "the sidecars of a resumed and a straight run are the same text"
    );
    let (s, r) = (
        hdf5::File::open(straight.join("frames.h5")).unwrap(),
        hdf5::File::open(resumed.join("frames.h5")).unwrap(),
    );
    assert_eq!(datasets(&s), datasets(&r));
    for path in datasets(&s) {
        let (ds, dr) = (s.dataset(&path).unwrap(), r.dataset(&path).unwrap());
        assert_eq!(ds.shape(), dr.shape(), "{path}");
        if ds.dtype().unwrap().is::<f64>() {
            assert_eq!(
                bits(&ds.read_raw::<f64>().unwrap()),
                bits(&dr.read_raw::<f64>().unwrap()),
                "{path}"
            );
        } else {
            assert_eq!(
                ds.read_raw::<i64>().unwrap(),
                dr.read_raw::<i64>().unwrap(),
                "{path}"
            );
        }
    }
    drop((s, r));
    // Resuming before the first frame keeps none; resuming a file that is not a frame file is refused.
    let empty = FrameFile::resume(resumed.join("frames.h5"), -1.0).unwrap();
    assert_eq!(empty.frames(), 0);
    let other = resumed.join("other.h5");
    hdf5::File::create(&other).unwrap();
    let e = FrameFile::resume(&other, 0.0).unwrap_err();
    assert!(matches!(e, Hdf5Error::NotAFrameFile { .. }), "{e}");
    let e = FrameFile::resume(resumed.join("missing.h5"), 0.0).unwrap_err();
    assert!(e.to_string().contains("no such file"), "{e}");
}

/// Every dataset path in the file, sorted.
fn datasets(f: &hdf5::File) -> Vec<String> {
    fn walk(g: &hdf5::Group, prefix: &str, out: &mut Vec<String>) {
        for name in g.member_names().unwrap() {
            let path = format!("{prefix}/{name}");
            match g.group(&name) {
                Ok(sub) => walk(&sub, &path, out),
                Err(_) => out.push(path),
            }
        }
    }
    let mut out = Vec::new();
    walk(f, "", &mut out);
    out.sort();
    out
}

#[test]
fn bad_frames_are_refused_before_anything_is_written() {
    let dir = scratch("bad");
    let (times, frames) = series(2);
    let mut file = write_series(&dir, &times, &frames);
    let before = std::fs::read_to_string(file.xdmf_path()).unwrap();
    let [a, b] = &frames[1];
    let later = times[1] + 1.0;
    let cases: Vec<(Result<usize, Hdf5Error>, &str)> = vec![
        (write(&mut file, f64::NAN, &[("cell_a", a)]), "finite"),
        (
            write(&mut file, times[1], &[("cell_a", a)]),
            "after the last frame",
        ),
        (write(&mut file, later, &[("cell/a", a)]), "\"cell/a\""),
        (
            write(&mut file, later, &[("cell_a", a), ("cell_a", b)]),
            "twice",
        ),
        (write(&mut file, later, &[]), "at least one part"),
    ];
    for (r, needle) in cases {
        let e = r.unwrap_err();
        assert!(e.to_string().contains(needle), "{e} should say {needle}");
    }
    let mut nan = a.clone();
    nan.curvature[7] = f64::NAN;
    let e = write(&mut file, later, &[("cell_a", &nan)]).unwrap_err();
    assert!(
        e.to_string().contains("mean_curvature_per_um") && e.to_string().contains("entry 7"),
        "{e}"
    );
    let mut short = a.clone();
    short.velocity.pop();
    let e = write(&mut file, later, &[("cell_a", &short)]).unwrap_err();
    assert!(
        e.to_string().contains("velocity_m_per_s") && e.to_string().contains("one per vertex"),
        "{e}"
    );
    let mut dangling = a.clone();
    dangling.mesh.faces[0][0] = 10_000;
    let e = write(&mut file, later, &[("cell_a", &dangling)]).unwrap_err();
    assert!(e.to_string().contains("face 0"), "{e}");
    let reserved = [("positions", Field::Scalar(&a.curvature))];
    let e = file
        .write_frame(
            later,
            &[FramePart {
                name: "cell_a",
                mesh: &a.mesh,
                point_data: &reserved,
            }],
        )
        .unwrap_err();
    assert!(e.to_string().contains("reserved"), "{e}");
    // Nothing was written: same frame count, same sidecar, /time unchanged.
    assert_eq!(file.frames(), 2);
    assert_eq!(std::fs::read_to_string(file.xdmf_path()).unwrap(), before);
    let h5 = hdf5::File::open(dir.join("frames.h5")).unwrap();
    assert_eq!(h5.dataset("time").unwrap().shape(), vec![2]);
    assert!(!h5.link_exists("objects/cell_a/frames/000002"));
}

/// A reader holding the file open takes HDF5's shared lock (`flock(LOCK_SH)`, as h5py does); the writer opens
/// without locks, so the next frame is still written. `flock -s FILE sleep 60` (util-linux) holds the same
/// lock from another process.
#[test]
fn a_reader_holding_a_lock_does_not_stop_the_writer() {
    use std::process::Command;
    let dir = scratch("locked");
    let (times, frames) = series(3);
    let mut file = write_series(&dir, &times[..2], &frames[..2]);
    let path = dir.join("frames.h5");
    let mut reader = Command::new("flock")
        .arg("-s")
        .arg(&path)
        .args(["sleep", "60"])
        .spawn()
        .expect("flock (util-linux) runs");
    // Wait until the shared lock is held: an exclusive non-blocking lock then fails.
    let held = (0..200).any(|_| {
        std::thread::sleep(std::time::Duration::from_millis(50));
        let probe = Command::new("flock")
            .arg("-n")
            .arg("-x")
            .arg(&path)
            .arg("true")
            .status();
        probe.is_ok_and(|s| !s.success())
    });
    let [a, b] = &frames[2];
    let written = write(&mut file, times[2], &[("cell_a", a), ("cell_b", b)]);
    let _ = reader.kill();
    let _ = reader.wait();
    assert!(held, "the reader's lock was never observed");
    assert_eq!(written.unwrap(), 2);
    check_sidecar(file.xdmf_path(), 3);
}
