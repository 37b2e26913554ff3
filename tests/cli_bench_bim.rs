//! `hemobim bench bim`: a small run prints a table whose Fast-against-Dense error is within the requested
//! tolerance, and a bad value is refused with exit code 2 and a message naming it.

use std::process::Command;

fn hemobim(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_hemobim"))
        .args(args)
        .output()
        .expect("the hemobim binary runs")
}

#[test]
fn small_bench_prints_a_row_with_an_error_within_tolerance() {
    let out = hemobim(&[
        "-q",
        "bench",
        "bim",
        "--cells",
        "2",
        "--level",
        "2",
        "--tol",
        "1e-3",
        "--dense-max-vertices",
        "400",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    let header: Vec<&str> = text
        .lines()
        .next()
        .expect("a header")
        .split_whitespace()
        .collect();
    let col = |name: &str| header.iter().position(|h| *h == name).expect(name);
    let row = text.lines().nth(1).expect("one row under the header");
    let cols: Vec<&str> = row.split_whitespace().collect();
    assert_eq!(cols[col("cells")], "2");
    assert_eq!(cols[col("vertices")], "324");
    // Fast and Dense both solve to the requested 1e-3 (GMRES and Ewald tolerance), so their difference is
    // bounded by a small multiple of it; the issue asks for 10 tol.
    let err: f64 = cols[col("error_vs_dense")]
        .parse()
        .expect("error column is a number");
    assert!(err < 1e-2, "error against Dense {err}");
}

#[test]
fn bad_hematocrit_is_refused_with_exit_code_2() {
    let out = hemobim(&["bench", "bim", "--hematocrit", "0.9"]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("hematocrit") && err.contains("0.9") && err.contains("(0, 0.3]"),
        "{err}"
    );
}

#[test]
fn two_references_at_once_are_refused_with_exit_code_2() {
    let out = hemobim(&["bench", "bim", "--pointwise-reference", "--ewald-reference"]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("--pointwise-reference") && err.contains("--ewald-reference"),
        "{err}"
    );
}
