//! `cellagg compare`: the validation suite (see `validation/README.md`).
//!
//! Reports go to an untracked folder by default (`out/validation`, or
//! `out/validation-quick` with `--quick`); `--publish` refreshes the
//! committed report in `validation/latest`.

use cellagg::VERSION;
use cellagg::validate::{self, RunSuiteOptions, report};
use clap::Args;
use std::path::PathBuf;
use std::process::{Command, ExitCode};

/// Arguments of `cellagg compare`.
#[derive(Args, Debug)]
pub struct CompareArgs {
    /// Run the quick subset (small lattices, a few minutes) instead of the
    /// full suite (L = 200).
    #[arg(long)]
    pub quick: bool,
    /// Output folder for summary.json, tests.csv, report.md and figures/
    /// [default: out/validation, or out/validation-quick with --quick].
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Write the report into the committed folder validation/latest (to
    /// refresh the published full report).
    #[arg(long, conflicts_with = "out")]
    pub publish: bool,
    /// Worker threads (0 = one per core).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// Replicas per ensemble, overriding every case's own number.
    #[arg(long, value_parser = clap::value_parser!(u64).range(10..))]
    pub replicas: Option<u64>,
    /// Only the cases whose name contains this text (for investigating one
    /// case; the levels are then those of the smaller suite).
    #[arg(long, value_name = "TEXT")]
    pub only: Option<String>,
    /// No progress lines on stderr.
    #[arg(long, short)]
    pub quiet: bool,
}

/// `git rev-parse HEAD` and whether tracked files differ from it.
fn git_state() -> (Option<String>, Option<bool>) {
    let out = |args: &[&str]| {
        Command::new("git")
            .args(args)
            .output()
            .ok()
            .filter(|o| o.status.success())
            .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
    };
    let commit = out(&["rev-parse", "HEAD"]).or_else(|| cellagg::git_commit().map(str::to_string));
    let dirty = out(&["status", "--porcelain", "--untracked-files=no"]).map(|s| !s.is_empty());
    (commit, dirty)
}

/// Where the report goes without `--out`: the committed
/// `validation/latest` only when asked (`--publish`), else an untracked
/// folder under `out/` (ignored by git).
fn default_out(quick: bool, publish: bool) -> PathBuf {
    PathBuf::from(match (publish, quick) {
        (true, _) => PUBLISHED,
        (false, true) => "out/validation-quick",
        (false, false) => "out/validation",
    })
}

/// The committed report's folder.
const PUBLISHED: &str = "validation/latest";

pub fn run(args: CompareArgs) -> anyhow::Result<ExitCode> {
    let mut suite = if args.quick {
        validate::quick()
    } else {
        validate::full()
    };
    if let Some(r) = args.replicas {
        suite = suite.with_replicas(r);
    }
    if let Some(only) = &args.only {
        let names: Vec<String> = suite.cases.iter().map(|c| c.name.clone()).collect();
        let refuse = |why: &str| {
            super::UsageError(format!(
                "--only {only:?} {why}; the {} suite's cases are: {}",
                suite.name,
                names.join(", ")
            ))
        };
        if only.trim().is_empty() {
            return Err(refuse("is empty (give part of a case name)").into());
        }
        suite.cases.retain(|c| c.name.contains(only.as_str()));
        if suite.cases.is_empty() {
            return Err(refuse("matches no case").into());
        }
    }
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| default_out(args.quick, args.publish));
    let (commit, dirty) = git_state();
    let info = report::RunInfo {
        commit,
        dirty,
        command: std::env::args().collect::<Vec<_>>().join(" "),
        threads: args.threads,
        version: VERSION.to_string(),
    };
    let started = std::time::Instant::now();
    let quiet = args.quiet;
    let progress = move |line: &str| {
        if !quiet {
            eprintln!("[{:>6.0} s] {line}", started.elapsed().as_secs_f64());
        }
    };
    let result = validate::run_suite(
        &suite,
        RunSuiteOptions {
            threads: args.threads,
        },
        &progress,
    )?;
    let written = report::write(&out, &result, &info)?;
    let failed: Vec<&str> = result
        .comparisons
        .iter()
        .filter(|c| !c.pass)
        .map(|c| c.name.as_str())
        .collect();
    let passed_controls: Vec<String> = result
        .control_summaries()
        .into_iter()
        .filter(|c| !c.rejected)
        .map(|c| c.name)
        .collect();
    eprintln!(
        "{} suite: {}/{} comparisons pass, {}/{} controls rejected, {:.0} s -> {}",
        suite.name,
        result.comparisons.len() - failed.len(),
        result.comparisons.len(),
        result.control_summaries().len() - passed_controls.len(),
        result.control_summaries().len(),
        result.wall_seconds,
        written
            .iter()
            .find(|p| p.ends_with("report.md"))
            .unwrap_or(&out)
            .display()
    );
    for f in &failed {
        eprintln!("  failed: {f}");
    }
    for c in &passed_controls {
        eprintln!("  control not rejected: {c}");
    }
    Ok(if result.ok() {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_committed_report_is_written_only_when_asked() {
        for quick in [false, true] {
            let out = default_out(quick, false);
            assert!(out.starts_with("out"), "{}", out.display());
            assert_eq!(default_out(quick, true), PathBuf::from(PUBLISHED));
        }
    }
}
