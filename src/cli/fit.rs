//! `cellagg fit DIR`: the theory fits of docs/model.md M10, of one output
//! folder or of every grid point of a scan (and jointly across one axis).

use super::UsageError;
use cellagg::analysis::area_fit::A0;
use cellagg::analysis::report::{FitOptions, RateChoice};
use cellagg::io::fits::{FitFileError, fit_dir, fit_scan, write_fit_json, write_theory_csv};
use clap::Args;
use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `cellagg fit`.
#[derive(Args, Debug)]
pub struct FitArgs {
    /// Output folder of `run` or `ensemble` (reads `ensemble.csv` when
    /// present, else `timeseries.csv`), or of a merged scan (`scan.csv`).
    pub dir: PathBuf,
    /// Window `LO,HI` (sweeps, inclusive) of the K fit of Eq. 3; default:
    /// from t = 0 until N has fallen to a quarter of N0.
    #[arg(long = "k-window", value_name = "LO,HI", value_parser = parse_window)]
    pub k_window: Option<(f64, f64)>,
    /// Window `LO,HI` of the Eq. 4 fits; default: every sample. A0 is the
    /// first area in it (unless `--a0 free`).
    #[arg(long = "area-window", value_name = "LO,HI", value_parser = parse_window)]
    pub area_window: Option<(f64, f64)>,
    /// A0 of Eq. 4: `anchor` (the first area of the window) or `free`
    /// (fitted).
    #[arg(long, value_name = "anchor|free", default_value = "anchor")]
    pub a0: A0,
    /// Rate constant of Eq. 4 with the simulated N(t): `free` (fitted) or
    /// `shared` (K of the Eq. 3 fit). The fit with Eq. 3's N(t) always
    /// shares K, as the paper does.
    #[arg(long, value_name = "free|shared", default_value = "free")]
    pub rate: RateChoice,
    /// For a scan: also fit the grid points along this axis jointly (one
    /// rate constant, one tau_c per value) and the slope of ln tau_c
    /// against ln of the axis.
    #[arg(long, value_name = "AXIS")]
    pub by: Option<String>,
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

/// Bad input (a missing folder, no data, an unknown axis) is a usage
/// error, exit code 2, as in `plot`.
fn usage(e: FitFileError) -> anyhow::Error {
    if e.is_usage() {
        UsageError(e.to_string()).into()
    } else {
        e.into()
    }
}

/// Fits K, the plateau model, then Eq. 4 for both area estimates; writes
/// `DIR/fit.json` and `DIR/theory.csv` and prints a summary.
pub fn run(args: FitArgs) -> anyhow::Result<ExitCode> {
    cellagg::io::folder::check_fit_inputs(&args.dir)?;
    let opts = FitOptions {
        k_window: args.k_window,
        area_window: args.area_window,
        a0: args.a0,
        rate: args.rate,
    };
    // A closed stdout (`| head`) is not an error: the files are written.
    let mut out = std::io::stdout().lock();
    let (json, theory) = if args.dir.join("scan.csv").is_file() {
        let (fits, fitted) = fit_scan(&args.dir, &opts, args.by.as_deref()).map_err(usage)?;
        let grids = fitted
            .iter()
            .zip(&fits.points)
            .map(|(f, p)| Ok((p.at.iter().map(|a| a.1).collect(), f.theory()?)))
            .collect::<Result<Vec<_>, FitFileError>>()?;
        for f in &fitted {
            let _ = write!(out, "{}", f.report.summary());
        }
        for j in &fits.joint {
            let at: Vec<String> = j.at.iter().map(|(a, v)| format!("{a} = {v}")).collect();
            let _ = writeln!(out, "joint fit along {} ({}):", j.by, at.join(", "));
            let fit = &j.area_perimeter;
            let _ = writeln!(
                out,
                "  rate {:.4e} ± {:.2e}, rms {:.3} in ln A_P",
                fit.rate, fit.rate_se, fit.rms_log_residual
            );
            for m in &fit.members {
                let _ = writeln!(
                    out,
                    "  {}: tau_c = {:.4} ± {:.3}, A_final = {:.4} ± {:.3}",
                    m.name, m.tau_c, m.tau_c_se, m.a_final, m.a_final_se
                );
            }
            if let Some(s) = &j.slope {
                let _ = writeln!(
                    out,
                    "  d ln tau_c / d ln {} = {:.3} ± {:.3}",
                    j.by,
                    s.slope,
                    s.slope_se_scaled.max(s.slope_se)
                );
            }
        }
        (
            write_fit_json(&args.dir, &fits)?,
            write_theory_csv(&args.dir, &fits.axes, &grids)?,
        )
    } else {
        if args.by.is_some() {
            return Err(UsageError(format!(
                "--by needs a scan folder: {} has no scan.csv",
                args.dir.display()
            ))
            .into());
        }
        let fitted = fit_dir(&args.dir, &opts).map_err(usage)?;
        let _ = write!(out, "{}", fitted.report.summary());
        (
            write_fit_json(&args.dir, &fitted.report)?,
            write_theory_csv(&args.dir, &[], &[(Vec::new(), fitted.theory()?)])?,
        )
    };
    let _ = writeln!(out, "wrote {} and {}", json.display(), theory.display());
    Ok(ExitCode::SUCCESS)
}
