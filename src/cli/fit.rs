//! `cellagg fit DIR`: the theory fits of docs/model.md M10.

use super::UsageError;
use cellagg::io::fits::{fit_dir, write_fit_json, write_theory_csv};
use clap::Args;
use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `cellagg fit`.
#[derive(Args, Debug)]
pub struct FitArgs {
    /// Output folder of `run` or `ensemble` (reads `ensemble.csv` when
    /// present, else `timeseries.csv`).
    pub dir: PathBuf,
    /// Window `LO,HI` (sweeps, inclusive) of the K fit of Eq. 3; default:
    /// from t = 0 until N has fallen to a quarter of N0.
    #[arg(long = "k-window", value_name = "LO,HI", value_parser = parse_window)]
    pub k_window: Option<(f64, f64)>,
}

fn parse_window(s: &str) -> Result<(f64, f64), String> {
    let bad = || format!("{s:?}: expected LO,HI (two numbers, LO <= HI)");
    let (lo, hi) = s.split_once(',').ok_or_else(bad)?;
    let lo: f64 = lo.trim().parse().map_err(|_| bad())?;
    let hi: f64 = hi.trim().parse().map_err(|_| bad())?;
    if lo.is_finite() && hi.is_finite() && lo <= hi {
        Ok((lo, hi))
    } else {
        Err(bad())
    }
}

/// Fits K, then tau_c and A_final for both area estimates; writes
/// `DIR/fit.json` and `DIR/theory.csv` and prints a summary.
pub fn run(args: FitArgs) -> anyhow::Result<ExitCode> {
    if !args.dir.is_dir() {
        return Err(UsageError(format!("{}: not a folder", args.dir.display())).into());
    }
    cellagg::io::folder::check_fit_inputs(&args.dir)?;
    let (report, times) = fit_dir(&args.dir, args.k_window)?;
    let json = write_fit_json(&args.dir, &report)?;
    let theory = write_theory_csv(&args.dir, &report, &times)?;
    // A closed stdout (`| head`) is not an error: the files are written.
    let mut out = std::io::stdout().lock();
    let _ = write!(out, "{}", report.summary());
    let _ = writeln!(out, "wrote {} and {}", json.display(), theory.display());
    Ok(ExitCode::SUCCESS)
}
