//! `cellagg compare`: the validation suite (see `validation/README.md`).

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
    /// [default: validation/latest, or out/validation-quick with --quick].
    #[arg(long)]
    pub out: Option<PathBuf>,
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
        suite.cases.retain(|c| c.name.contains(only.as_str()));
        if suite.cases.is_empty() {
            return Err(super::UsageError(format!("--only {only:?} matches no case")).into());
        }
    }
    let out = args.out.clone().unwrap_or_else(|| {
        PathBuf::from(if args.quick {
            "out/validation-quick"
        } else {
            "validation/latest"
        })
    });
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
