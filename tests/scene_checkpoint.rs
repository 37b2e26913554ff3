//! Checkpoints and the observables CSV: bitwise round trips, version and damage detection, atomic writes,
//! and a restarted adaptive run that is bit-identical to an uninterrupted one.

use std::convert::Infallible;
use std::path::PathBuf;

use hemobim::io::checkpoint::{
    CHECKPOINT_VERSION, Checkpoint, CheckpointError, ControllerRecord, read_checkpoint,
    write_checkpoint,
};
use hemobim::io::observables::{Column, ObservablesError, ObservablesWriter};
use hemobim::scene::SceneState;
use hemobim::scene::integrate::{AdaptiveSettings, ControllerState, Method, adaptive_step};
use hemobim::scene::restart::{CheckpointCadence, RunState};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A file in a directory of its own (tests run in parallel and look for leftover temporary files).
fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir()
        .join(format!("hemobim-scene-tests-{}", std::process::id()))
        .join(name.replace('.', "_"));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

fn sample() -> Checkpoint {
    let mut rng = ChaCha8Rng::seed_from_u64(42);
    let mut objects: Vec<Vec<[f64; 3]>> = (0..3)
        .map(|k| {
            (0..(5 + 7 * k))
                .map(|_| {
                    [
                        rng.r#gen::<f64>() - 0.5,
                        rng.r#gen::<f64>() * 1e-300,
                        rng.r#gen::<f64>() * 1e300,
                    ]
                })
                .collect()
        })
        .collect();
    // Values a decimal format would mangle: signed zero, subnormal, NaN with a payload, infinity.
    objects[0][0] = [
        -0.0,
        f64::from_bits(1),
        f64::from_bits(0x7ff8_0000_dead_beef),
    ];
    objects[1][2] = [f64::INFINITY, f64::MIN_POSITIVE, 0.1 + 0.2];
    objects.push(Vec::new());
    // ALE reference points for object 1 only (the others are material).
    let references = vec![
        Vec::new(),
        objects[1]
            .iter()
            .map(|p| [p[1], -p[0], 0.5 * p[2]])
            .collect(),
        Vec::new(),
        Vec::new(),
    ];
    Checkpoint {
        time: 12.345678901234567,
        step: 987_654_321,
        dt: 1.0 / 3.0,
        controller: ControllerRecord {
            dt: 0.3456,
            accepted: 987_654_321,
            rejected: 17,
            last_error_norm: 0.71,
        },
        objects,
        references,
        scalars: vec![1.0e-7, -2.5, std::f64::consts::PI],
        rng: vec![0, u64::MAX, 0x0123_4567_89ab_cdef],
    }
}

fn bits(c: &Checkpoint) -> Vec<u64> {
    let mut b = vec![
        c.time.to_bits(),
        c.step,
        c.dt.to_bits(),
        c.controller.dt.to_bits(),
        c.controller.accepted,
        c.controller.rejected,
        c.controller.last_error_norm.to_bits(),
        c.objects.len() as u64,
    ];
    for o in &c.objects {
        b.push(o.len() as u64);
        b.extend(o.iter().flatten().map(|x| x.to_bits()));
    }
    b.push(c.references.len() as u64);
    for r in &c.references {
        b.push(r.len() as u64);
        b.extend(r.iter().flatten().map(|x| x.to_bits()));
    }
    b.push(c.scalars.len() as u64);
    b.extend(c.scalars.iter().map(|x| x.to_bits()));
    b.push(c.rng.len() as u64);
    b.extend(&c.rng);
    b
}

#[test]
fn checkpoint_round_trip_is_bitwise_identical() {
    let c = sample();
    let path = scratch("round_trip.ckpt");
    write_checkpoint(&path, &c).unwrap();
    let back = read_checkpoint(&path).unwrap();
    assert_eq!(bits(&back), bits(&c));
    // Overwriting goes through a temporary file that does not stay behind.
    write_checkpoint(&path, &back).unwrap();
    let dir = path.parent().unwrap();
    let leftovers: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().contains(".tmp-"))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
    assert!(
        std::fs::read_to_string(&path)
            .unwrap()
            .starts_with(&format!("hemobim-checkpoint {CHECKPOINT_VERSION}\n"))
    );
}

/// FNV-1a 64, the checksum of the format (src/io/checkpoint.rs module docs), to write a version-1 file
/// by hand.
fn fnv1a64(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

#[test]
fn version_1_files_read_as_material_meshes() {
    // A version-1 file is a version-2 file without the references block (module docs, "Versions").
    let mut c = sample();
    for r in &mut c.references {
        r.clear();
    }
    let text = c.to_text();
    let mut v1 = String::new();
    let mut skip = 0usize;
    for line in text.lines() {
        if skip > 0 {
            skip -= 1;
            continue;
        }
        if line.starts_with("references ") {
            continue;
        }
        if let Some(rest) = line.strip_prefix("reference ") {
            skip = rest.split(' ').nth(1).unwrap().parse().unwrap();
            continue;
        }
        if line.starts_with("checksum ") {
            break;
        }
        v1.push_str(&line.replacen("hemobim-checkpoint 2", "hemobim-checkpoint 1", 1));
        v1.push('\n');
    }
    let sum = fnv1a64(v1.as_bytes());
    v1.push_str(&format!("checksum {sum:016x}\n"));
    let read =
        Checkpoint::from_text(&v1, std::path::Path::new("v1.ckpt")).expect("version 1 reads");
    assert_eq!(bits(&read), bits(&c));
    assert_eq!(read.references.len(), c.objects.len());
    assert!(read.references.iter().all(Vec::is_empty));
}

#[test]
fn damaged_old_and_foreign_files_are_refused() {
    let text = sample().to_text();
    let p = std::path::Path::new("test.ckpt");
    // Another version.
    // A future version 3 (and version 0) is refused, naming both.
    for old in ["0", "3"] {
        let other = text.replacen(
            "hemobim-checkpoint 2\n",
            &format!("hemobim-checkpoint {old}\n"),
            1,
        );
        let e = Checkpoint::from_text(&other, p).unwrap_err();
        assert!(
            matches!(e, CheckpointError::UnsupportedVersion { .. }),
            "{e}"
        );
        assert!(
            e.to_string().contains(&format!("version {old}"))
                && e.to_string().contains("versions 1 and 2"),
            "{e}"
        );
    }
    // A reference block whose count is neither 0 nor the vertex count is malformed.
    let bad = text.replacen("reference 1 12\n", "reference 1 11\n", 1);
    assert_ne!(bad, text);
    let e = Checkpoint::from_text(&bad, p).unwrap_err();
    assert!(matches!(e, CheckpointError::Malformed { .. }), "{e}");
    // Not a checkpoint.
    let e = Checkpoint::from_text("solid cube\n", p).unwrap_err();
    assert!(matches!(e, CheckpointError::NotACheckpoint { .. }), "{e}");
    // Truncated.
    let cut = &text[..text.len() / 2];
    let e = Checkpoint::from_text(cut, p).unwrap_err();
    assert!(matches!(e, CheckpointError::Malformed { .. }), "{e}");
    // One hexadecimal digit changed in a position: still well-formed, caught by the checksum.
    let line_start = text.find("\nobject 1 ").unwrap() + 1;
    let digit = line_start + text[line_start..].find('\n').unwrap() + 3;
    let mut damaged = text.clone().into_bytes();
    damaged[digit] = if damaged[digit] == b'0' { b'1' } else { b'0' };
    let e = Checkpoint::from_text(&String::from_utf8(damaged).unwrap(), p).unwrap_err();
    assert!(matches!(e, CheckpointError::Checksum { .. }), "{e}");
    // A wrong count names the line.
    let bad = text.replacen("scalars 3\n", "scalars x\n", 1);
    let e = Checkpoint::from_text(&bad, p).unwrap_err();
    assert!(e.to_string().contains("integer"), "{e}");
}

/// Elliptic linear flow (as in tests/scene_integrate.rs), a stand-in for the solver's velocity: restart
/// needs only determinism.
fn velocity(_t: f64, y: &SceneState) -> Result<SceneState, Infallible> {
    let mut v = y.clone();
    for o in &mut v.objects {
        for p in o.iter_mut() {
            *p = [2.0 * p[1], -0.5 * p[0], 0.1 * p[2]];
        }
    }
    for o in &mut v.references {
        for p in o.iter_mut() {
            *p = [-p[1], p[0], -0.2 * p[2]];
        }
    }
    for r in &mut v.scalars {
        *r *= -0.3;
    }
    Ok(v)
}

fn start() -> SceneState {
    SceneState {
        objects: vec![
            vec![[1.0, 0.0, 0.3], [0.2, -0.7, 1.1]],
            vec![[-1.3, 0.45, -0.2]],
        ],
        // ALE reference points of object 0 (integrated and checkpointed like the positions).
        references: vec![vec![[0.9, 0.1, 0.3], [0.25, -0.6, 1.0]], Vec::new()],
        scalars: vec![1.7],
    }
}

/// Runs adaptive steps from `(t, y, ctrl)` until `t_end` or until `stop_after` steps; returns the state.
fn run(
    mut t: f64,
    mut y: SceneState,
    mut ctrl: ControllerState,
    t_end: f64,
    stop_after: Option<u64>,
) -> (f64, SceneState, ControllerState, f64) {
    let settings = AdaptiveSettings::new(1e-7, 1e-7, 1e-9, 0.5).unwrap();
    let dt_stable = |t: f64| 0.02 * (1.2 + t.cos());
    let mut k1 = None;
    let mut f = velocity;
    let mut last_dt = 0.0;
    while t < t_end && stop_after.is_none_or(|n| ctrl.accepted < n) {
        let s = adaptive_step(
            Method::BogackiShampine32,
            &settings,
            &mut ctrl,
            t,
            &y,
            t_end,
            dt_stable(t),
            k1.as_ref(),
            &mut f,
        )
        .unwrap();
        t = s.t;
        y = s.y;
        k1 = s.velocity_end;
        last_dt = s.dt;
    }
    (t, y, ctrl, last_dt)
}

/// The restart acceptance at the level of the building blocks: stop after 57 steps, checkpoint, read back,
/// continue; the final positions equal an uninterrupted run's bit for bit.
#[test]
fn restarted_adaptive_run_is_bit_identical() {
    let t_end = 5.0;
    let (_, straight, straight_ctrl, _) =
        run(0.0, start(), ControllerState::new(1e-3), t_end, None);
    let (t, y, ctrl, dt) = run(0.0, start(), ControllerState::new(1e-3), t_end, Some(57));
    assert!(t < t_end);
    let path = scratch("restart.ckpt");
    let saved = RunState {
        time: t,
        step: ctrl.accepted,
        dt,
        controller: ctrl,
        state: y,
        rng: vec![],
    };
    write_checkpoint(&path, &saved.to_checkpoint()).unwrap();
    let back = RunState::from_checkpoint(read_checkpoint(&path).unwrap(), &[2, 1], 1).unwrap();
    assert_eq!(back, saved);
    // Resuming into a scene of another shape is refused.
    let e = RunState::from_checkpoint(read_checkpoint(&path).unwrap(), &[2, 2], 1).unwrap_err();
    assert!(e.to_string().contains("vertex count"), "{e}");
    let (t2, resumed, resumed_ctrl, _) = run(back.time, back.state, back.controller, t_end, None);
    assert_eq!(t2, t_end);
    let flat = |s: &SceneState| -> Vec<u64> {
        s.objects
            .iter()
            .flatten()
            .flatten()
            .chain(&s.scalars)
            .map(|x| x.to_bits())
            .collect()
    };
    assert_eq!(flat(&resumed), flat(&straight));
    assert_eq!(resumed_ctrl, straight_ctrl);
}

fn columns() -> Vec<Column> {
    vec![
        Column::new("time", "s"),
        Column::new("obj0_centroid_x", "um"),
        Column::new("obj0_taylor_d", "1"),
    ]
}

#[test]
fn observables_csv_states_units_and_round_trips() {
    let path = scratch("observables.csv");
    let mut w =
        ObservablesWriter::create(&path, &columns(), &["two cells in shear", "units: SI"]).unwrap();
    let rows = [
        [0.0, 0.1 + 0.2, 1e-300],
        [0.5, -3.25, 0.0123456789],
        [1.0, 2.0, 0.3],
    ];
    for r in &rows {
        w.write_row(r).unwrap();
    }
    w.flush().unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines[0], "# two cells in shear");
    assert_eq!(lines[2], "time [s],obj0_centroid_x [um],obj0_taylor_d [1]");
    for (line, r) in lines[3..].iter().zip(&rows) {
        let back: Vec<f64> = line.split(',').map(|s| s.parse().unwrap()).collect();
        assert_eq!(
            back.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
            r.map(f64::to_bits).to_vec()
        );
    }
    let e = w.write_row(&[1.0, f64::NAN, 0.0]).unwrap_err();
    assert!(e.to_string().contains("obj0_centroid_x"), "{e}");
    let e = w.write_row(&[1.0]).unwrap_err();
    assert!(
        matches!(
            e,
            ObservablesError::RowLength {
                got: 1,
                expected: 3,
                ..
            }
        ),
        "{e}"
    );
    let e =
        ObservablesWriter::create(scratch("bad.csv"), &[Column::new("a,b", "m")], &[]).unwrap_err();
    assert!(matches!(e, ObservablesError::BadColumn { .. }), "{e}");
    drop(w);

    // Resume at t = 0.5: the row at t = 1 (written after the checkpoint) is dropped, then writing continues.
    let mut r = ObservablesWriter::resume(&path, &columns(), 0.5).unwrap();
    r.write_row(&[0.75, 1.0, 2.0]).unwrap();
    r.flush().unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    let times: Vec<&str> = text
        .lines()
        .skip(3)
        .map(|l| l.split(',').next().unwrap())
        .collect();
    assert_eq!(times, ["0e0", "5e-1", "7.5e-1"]);
    let mut other = columns();
    other[2].unit = "rad".into();
    let e = ObservablesWriter::resume(&path, &other, 0.5).unwrap_err();
    assert!(matches!(e, ObservablesError::HeaderMismatch { .. }), "{e}");
}

#[test]
fn checkpoint_cadence_by_steps_and_wall_time() {
    use std::time::{Duration, Instant};
    let t0 = Instant::now();
    let mut c = CheckpointCadence::new(Some(10), None, 5).unwrap();
    let due: Vec<u64> = (6..=40).filter(|&s| c.due(s, t0)).collect();
    assert_eq!(due, [15, 25, 35]);
    let mut w = CheckpointCadence::new(None, Some(Duration::from_secs(60)), 0).unwrap();
    assert!(!w.due(1, t0));
    assert!(w.due(2, t0 + Duration::from_secs(61)));
    assert!(!w.due(3, t0 + Duration::from_secs(62)));
    assert!(CheckpointCadence::new(Some(0), None, 0).is_err());
}
