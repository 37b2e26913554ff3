//! `hemobim ewald` end to end: the CSV it writes holds the periodic sums to the requested tolerance
//! against the classical Ewald sum of `hemobim-fmm` (converged to ~1e-13, an independent reference), and
//! bad input files are refused with exit code 2 and a message naming the problem.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;

use hemobim_fmm::PeriodicBox;
use hemobim_fmm::direct::{ewald_stokeslet, ewald_stresslet};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn tmp(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("cli_ewald");
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

fn write(name: &str, text: &str) -> PathBuf {
    let p = tmp(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn random_points(n: usize, l: [f64; 3], seed: u64) -> Vec<[f64; 3]> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|_| [0, 1, 2].map(|k| rng.r#gen::<f64>() * l[k]))
        .collect()
}

fn random_vectors(n: usize, seed: u64, unit: bool) -> Vec<[f64; 3]> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|_| {
            let v = [0, 1, 2].map(|_| rng.r#gen::<f64>() * 2.0 - 1.0);
            let s = if unit {
                1.0 / (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
            } else {
                1.0
            };
            v.map(|c| c * s)
        })
        .collect()
}

fn csv(header: &str, columns: &[&[[f64; 3]]]) -> String {
    let mut s = format!("{header}\n");
    for i in 0..columns[0].len() {
        let row: Vec<String> = columns
            .iter()
            .flat_map(|c| c[i].iter().map(|v| format!("{v:?}")))
            .collect();
        let _ = writeln!(s, "{}", row.join(","));
    }
    s
}

fn read_output(path: &Path) -> (Vec<[f64; 3]>, Vec<[f64; 3]>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("x,y,z,ux,uy,uz"));
    lines
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
            ([v[0], v[1], v[2]], [v[3], v[4], v[5]])
        })
        .unzip()
}

fn rms_relative(u: &[[f64; 3]], v: &[[f64; 3]]) -> f64 {
    let (mut num, mut den) = (0.0, 0.0);
    for (a, b) in u.iter().zip(v) {
        for c in 0..3 {
            num += (a[c] - b[c]).powi(2);
            den += b[c] * b[c];
        }
    }
    (num / den).sqrt()
}

fn hemobim(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_hemobim"))
        .arg("-q")
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn stokeslet_and_stresslet_sums_meet_the_tolerance_against_classical_ewald() {
    // N = 250 sources in a 1 x 2 x 3 box, 100 separate targets. The plan promises an RMS relative error at
    // most the tolerance; the classical sum is converged to ~1e-13, far below it. The output is written in
    // shortest round-trip form, so reading it back loses nothing.
    let l = [1.0, 2.0, 3.0];
    let bx = PeriodicBox::new(l).unwrap();
    let x = random_points(250, l, 11);
    let f = random_vectors(250, 12, false);
    let n = random_vectors(250, 13, true);
    let t = random_points(100, l, 14);
    let s_stokes = write("stokes.csv", &csv("x,y,z,fx,fy,fz", &[&x, &f]));
    // Columns in another order than the documented one: matched by name.
    let s_stress = write("stress.csv", &csv("nx,ny,nz,x,y,z,fx,fy,fz", &[&n, &x, &f]));
    let targets = write("targets.csv", &csv("x,y,z", &[&t]));
    for tol in [1e-4, 1e-8] {
        let tol_s = format!("{tol:e}");
        let out = tmp("u_stokes.csv");
        let o = hemobim(&[
            "ewald",
            "--kernel",
            "stokeslet",
            "--box",
            "1,2,3",
            "--tol",
            &tol_s,
            "--sources",
            s_stokes.to_str().unwrap(),
            "--targets",
            targets.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_eq!(
            o.status.code(),
            Some(0),
            "{}",
            String::from_utf8_lossy(&o.stderr)
        );
        let (pts, u) = read_output(&out);
        assert_eq!(pts, t);
        let reference = ewald_stokeslet(&bx, &x, &f, &t).unwrap();
        let e = rms_relative(&u, &reference);
        assert!(e <= tol, "Stokeslet tol {tol}: error {e}");

        let out = tmp("u_stress.csv");
        let o = hemobim(&[
            "ewald",
            "--kernel",
            "stresslet",
            "--box",
            "1,2,3",
            "--tol",
            &tol_s,
            "--sources",
            s_stress.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--check",
            "20",
        ]);
        assert_eq!(
            o.status.code(),
            Some(0),
            "{}",
            String::from_utf8_lossy(&o.stderr)
        );
        let stdout = String::from_utf8_lossy(&o.stdout);
        assert!(
            stdout.contains("check: 20 targets") && stdout.contains("within"),
            "{stdout}"
        );
        let (pts, u) = read_output(&out);
        assert_eq!(pts, x, "targets default to the sources");
        let reference = ewald_stresslet(&bx, &x, &f, &n, &x).unwrap();
        let e = rms_relative(&u, &reference);
        assert!(e <= tol, "stresslet tol {tol}: error {e}");
    }
}

#[test]
fn bad_input_files_are_refused_with_exit_code_2() {
    let good = "x,y,z,fx,fy,fz\n0.5,0.5,0.5,1,0,0\n0.25,0.75,0.5,0,1,0\n";
    let cases: [(&str, &str, &str); 7] = [
        (
            "missing_column.csv",
            "x,y,z,fx,fy\n0.5,0.5,0.5,1,0\n",
            "missing column `fz`",
        ),
        (
            "nan.csv",
            "x,y,z,fx,fy,fz\n0.5,0.5,0.5,1,0,0\n0.5,NaN,0.5,1,0,0\n",
            ":3: column `y` = \"NaN\"",
        ),
        (
            "outside.csv",
            "x,y,z,fx,fy,fz\n0.5,0.5,1.5,1,0,0\n",
            "is outside the box: z = 1.5 must lie in [0, 1)",
        ),
        (
            "negative.csv",
            "x,y,z,fx,fy,fz\n-0.1,0.5,0.5,1,0,0\n",
            "x = -0.1 must lie in [0, 1)",
        ),
        ("empty.csv", "x,y,z,fx,fy,fz\n", "no data rows"),
        ("no_header.csv", "", "the first line must be a header"),
        (
            "text.csv",
            "x,y,z,fx,fy,fz\n0.5,0.5,0.5,one,0,0\n",
            "column `fx` = \"one\" is not a number",
        ),
    ];
    let out = tmp("bad_out.csv");
    for (name, text, fragment) in cases {
        let s = write(name, text);
        let o = hemobim(&[
            "ewald",
            "--kernel",
            "stokeslet",
            "--box",
            "1,1,1",
            "--tol",
            "1e-6",
            "--sources",
            s.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{name}: {stderr}");
        assert!(
            stderr.contains(fragment) && !stderr.contains("panicked"),
            "{name}: {stderr}"
        );
    }
    // The stresslet needs normals; a tolerance out of range and a bad box are bad input too.
    let s = write("good.csv", good);
    let sp = s.to_str().unwrap();
    let op = out.to_str().unwrap();
    let flag_cases: [(&[&str], &str); 4] = [
        (
            &["--kernel", "stresslet", "--box", "1,1,1", "--tol", "1e-6"],
            "missing column `nx`",
        ),
        (
            &["--kernel", "stokeslet", "--box", "1,1,1", "--tol", "0.5"],
            "tolerance",
        ),
        (
            &["--kernel", "stokeslet", "--box", "1,1", "--tol", "1e-6"],
            "expected three",
        ),
        (
            &["--kernel", "stokeslet", "--box", "1,-1,1", "--tol", "1e-6"],
            "finite numbers > 0",
        ),
    ];
    for (flags, fragment) in flag_cases {
        let mut args = vec!["ewald"];
        args.extend_from_slice(flags);
        args.extend_from_slice(&["--sources", sp, "--out", op]);
        let o = hemobim(&args);
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{flags:?}: {stderr}");
        assert!(stderr.contains(fragment), "{flags:?}: {stderr}");
    }
}

#[test]
fn bench_ewald_prints_a_row_per_configuration_and_writes_csv() {
    // One small configuration: the row's achieved error (against the classical sum, inside the benchmark)
    // is at most the tolerance; the CSV has the header and one row.
    let csv_path = tmp("bench.csv");
    let o = hemobim(&[
        "bench",
        "ewald",
        "--sizes",
        "300",
        "--tols",
        "1e-3",
        "--kernels",
        "stokeslet",
        "--thread-counts",
        "1",
        "--point-sets",
        "uniform",
        "--repeats",
        "1",
        "--direct-max-n",
        "0",
        "--no-fmm3d",
        "--csv",
        csv_path.to_str().unwrap(),
    ]);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let row = stdout
        .lines()
        .find(|l| l.starts_with("stokeslet"))
        .expect("a table row");
    let achieved: f64 = row.split_whitespace().nth(13).unwrap().parse().unwrap();
    assert!(achieved <= 1e-3, "{row}");
    let csv = std::fs::read_to_string(&csv_path).unwrap();
    assert_eq!(csv.lines().count(), 2, "{csv}");
    let o = hemobim(&["bench", "ewald", "--thread-counts", "0"]);
    assert_eq!(o.status.code(), Some(2));
}
