//! `cellagg plot DIR...`: figures of one or several output folders.

use super::UsageError;
use cellagg::io::plot::{PlotError, plot_dirs};
use clap::Args;
use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `cellagg plot`.
#[derive(Args, Debug)]
pub struct PlotArgs {
    /// Output folders of `run` or `ensemble`, overlaid in this order (each
    /// one's `theory.csv`, written by `cellagg fit`, is drawn too).
    #[arg(required = true, value_name = "DIR")]
    pub dirs: Vec<PathBuf>,
    /// Folder for the figures (default: `figures` inside the first DIR).
    #[arg(long, value_name = "FIGDIR")]
    pub out: Option<PathBuf>,
    /// Legend names, one per DIR, comma-separated (default: folder names).
    #[arg(long, value_name = "A,B,...", value_delimiter = ',')]
    pub labels: Option<Vec<String>>,
}

/// Writes `clusters`, `area`, `compactness` and `fractal_dimension` as PNG
/// and SVG.
pub fn run(args: PlotArgs) -> anyhow::Result<ExitCode> {
    args.dirs
        .iter()
        .try_for_each(|d| cellagg::io::folder::check_plot_inputs(d))?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| args.dirs[0].join("figures"));
    let written = match plot_dirs(&args.dirs, &out, args.labels.as_deref()) {
        Err(e @ PlotError::LabelCount { .. }) => return Err(UsageError(e.to_string()).into()),
        other => other?,
    };
    // A closed stdout (`| head`) is not an error: the files are written.
    let mut stdout = std::io::stdout().lock();
    for path in written {
        let _ = writeln!(stdout, "{}", path.display());
    }
    Ok(ExitCode::SUCCESS)
}
