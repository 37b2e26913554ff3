//! `hemobim validate [CASE...|--all|--report-only] [--quick] [--reuse]`: runs validation cases and writes the report
//! (see [`crate::validate`]).

use std::path::PathBuf;

use clap::Args;

use super::{CliError, Result};
use crate::validate::{Selection, ValidateOptions, Verdict, validate};

/// Arguments of `validate`.
#[derive(Debug, Args)]
pub struct ValidateArgs {
    /// Cases, groups or convergence studies of validation/cases.toml, or `stable_step_map`.
    #[arg(required_unless_present_any = ["all", "report_only"], conflicts_with_all = ["all", "report_only"])]
    pub cases: Vec<String>,
    /// Every enabled case and the stable-step map.
    #[arg(long)]
    pub all: bool,
    /// The coarse version of each case (seconds each), into <root>/runs-quick with its own report.
    #[arg(long)]
    pub quick: bool,
    /// Do not rerun a case whose finished outputs exist; evaluate them.
    #[arg(long)]
    pub reuse: bool,
    /// Run nothing: evaluate the existing outputs and write the report.
    #[arg(long, conflicts_with = "all")]
    pub report_only: bool,
    /// The validation folder (with cases.toml, cases/, reference/).
    #[arg(long, value_name = "DIR", default_value = "validation")]
    pub root: PathBuf,
    /// Folder for the run outputs (default <root>/runs, or <root>/runs-quick with --quick).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// The report file (default <root>/REPORT.md, or <out>/REPORT.md with --quick).
    #[arg(long, value_name = "FILE")]
    pub report: Option<PathBuf>,
}

/// Runs the validation of `args`, prints one line per case; exit code 1 if a check failed.
pub fn run(args: &ValidateArgs) -> Result<()> {
    let mut command = String::from("hemobim validate");
    if args.all {
        command.push_str(" --all");
    }
    for c in &args.cases {
        command.push(' ');
        command.push_str(c);
    }
    if args.quick {
        command.push_str(" --quick");
    }
    if args.reuse {
        command.push_str(" --reuse");
    }
    if args.report_only {
        command.push_str(" --report-only");
    }
    let options = ValidateOptions {
        root: args.root.clone(),
        selection: if args.all {
            Selection::All
        } else if args.report_only {
            Selection::Names(Vec::new())
        } else {
            Selection::Names(args.cases.clone())
        },
        quick: args.quick,
        reuse: args.reuse,
        runs: args.out.clone(),
        report: args.report.clone(),
        command,
    };
    let v = validate(&options).map_err(|e| {
        if e.is_bad_input() {
            CliError::BadArgument(e.to_string())
        } else {
            CliError::RunFailed(e.to_string())
        }
    })?;
    for c in v.cases.iter().filter(|c| c.verdict != Verdict::NoResult) {
        println!("{:<34} {:<9} {}", c.name, c.verdict.word(), c.note);
    }
    if let Some(m) = &v.map {
        let worst = m
            .entries
            .iter()
            .map(|e| e.dt_adaptive / e.dt_stable)
            .fold(0.0_f64, f64::max);
        println!(
            "{:<34} {:<9} largest dt_adaptive/dt_stable = {worst:.3} over {} entries",
            crate::validate::STABILITY_MAP,
            if worst <= 1.0 { "pass" } else { "FAIL" },
            m.entries.len()
        );
    }
    println!("report: {}", v.report.display());
    let failures = v.failures();
    if failures.is_empty() {
        Ok(())
    } else {
        Err(CliError::RunFailed(format!(
            "validation failed: {}",
            failures.join(", ")
        )))
    }
}
