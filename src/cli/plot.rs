//! `cellagg plot DIR...`: figures of one or several output folders, or of a
//! scan.

use super::UsageError;
use cellagg::io::plot::{Key, PlotOptions, Scale, ScanRequest, plot};
use cellagg::observe::series::Column;
use clap::{Args, ValueEnum};
use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

/// A time axis as `--time-axis` names it.
#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum TimeAxis {
    /// Logarithmic (t = 0 is left out).
    Log,
    /// Linear (t = 0 shown).
    Lin,
}

/// Arguments of `cellagg plot`.
#[derive(Args, Debug)]
pub struct PlotArgs {
    /// Output folders of `run` or `ensemble`, overlaid in this order (each
    /// one's `theory.csv`, written by `cellagg fit`, is drawn too), or one
    /// scan folder (with `scan.csv`).
    #[arg(required = true, value_name = "DIR")]
    pub dirs: Vec<PathBuf>,
    /// Folder for the figures (default: `figures` inside the first DIR).
    #[arg(long, value_name = "FIGDIR")]
    pub out: Option<PathBuf>,
    /// Legend names, one per curve family, comma-separated (default: the
    /// parameters that differ between them).
    #[arg(long, value_name = "A,B,...", value_delimiter = ',')]
    pub labels: Option<Vec<String>>,
    /// Time axis.
    #[arg(long = "time-axis", value_enum, default_value = "log")]
    pub time_axis: TimeAxis,
    /// Value axes on a log scale: `clusters`, `area`, `bonds`,
    /// `bonds_normalized`, `fractal_dimension` (comma-separated).
    #[arg(long, value_name = "KEY,...", value_delimiter = ',')]
    pub ylog: Vec<Key>,
    /// Fixed range of a value axis, e.g. `--ylim fractal_dimension=1,2.2`
    /// (repeatable).
    #[arg(long, value_name = "KEY=LO,HI", value_parser = parse_limit)]
    pub ylim: Vec<(Key, (f64, f64))>,
    /// `n0`: draw N(t) / N0.
    #[arg(long, value_name = "n0", value_parser = ["n0"])]
    pub scale: Option<String>,
    /// Leave out points whose mean rests on fewer replicas.
    #[arg(long = "min-replicas", default_value_t = 1)]
    pub min_replicas: usize,
    /// Leave out D_ens points whose replicas used fewer clusters on average.
    #[arg(long = "min-clusters", default_value_t = cellagg::io::plot::DEFAULT_MIN_CLUSTERS)]
    pub min_clusters: f64,
    /// Scan: one curve per value of this axis.
    #[arg(long, value_name = "AXIS")]
    pub by: Option<String>,
    /// Scan: fix an axis, e.g. `--where n0=2000` (repeatable).
    #[arg(long = "where", value_name = "AXIS=VALUE", value_parser = parse_fixed)]
    pub fixed: Vec<(String, f64)>,
    /// Scan: a heat map of `--observable` at the last sample time over two
    /// axes, e.g. `--heatmap n0,beta`.
    #[arg(long, value_name = "X,Y", value_parser = parse_pair)]
    pub heatmap: Option<(String, String)>,
    /// The observable of `--heatmap` (a column of `timeseries.csv`;
    /// default `area_perimeter`).
    #[arg(long)]
    pub observable: Option<Column>,
}

fn parse_limit(s: &str) -> Result<(Key, (f64, f64)), String> {
    let bad = || format!("{s:?}: expected KEY=LO,HI, e.g. area=0,120");
    let (key, range) = s.split_once('=').ok_or_else(bad)?;
    let key: Key = key.trim().parse().map_err(|_| {
        format!("{s:?}: unknown axis {key:?} (one of clusters, area, bonds, bonds_normalized, fractal_dimension)")
    })?;
    let (lo, hi) = range.split_once(',').ok_or_else(bad)?;
    let lo: f64 = lo.trim().parse().map_err(|_| bad())?;
    let hi: f64 = hi.trim().parse().map_err(|_| bad())?;
    if lo.is_finite() && hi.is_finite() && lo < hi {
        Ok((key, (lo, hi)))
    } else {
        Err(bad())
    }
}

fn parse_fixed(s: &str) -> Result<(String, f64), String> {
    let bad = || format!("{s:?}: expected AXIS=VALUE, e.g. n0=2000");
    let (axis, value) = s.split_once('=').ok_or_else(bad)?;
    let value: f64 = value.trim().parse().map_err(|_| bad())?;
    Ok((axis.trim().to_owned(), value))
}

fn parse_pair(s: &str) -> Result<(String, String), String> {
    let (x, y) = s
        .split_once(',')
        .ok_or_else(|| format!("{s:?}: expected X,Y (two axes)"))?;
    Ok((x.trim().to_owned(), y.trim().to_owned()))
}

/// Writes the figures as PNG and SVG and prints their paths.
pub fn run(args: PlotArgs) -> anyhow::Result<ExitCode> {
    args.dirs
        .iter()
        .try_for_each(|d| cellagg::io::folder::check_plot_inputs(d))?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| args.dirs[0].join("figures"));
    let opts = PlotOptions {
        labels: args.labels,
        time_scale: match args.time_axis {
            TimeAxis::Log => Scale::Log,
            TimeAxis::Lin => Scale::Linear,
        },
        log_y: args.ylog,
        limits: args.ylim,
        per_n0: args.scale.is_some(),
        min_replicas: args.min_replicas,
        min_clusters: args.min_clusters,
    };
    let request = ScanRequest {
        by: args.by,
        fixed: args.fixed,
        heatmap: args.heatmap,
        observable: args.observable,
    };
    let written = match plot(&args.dirs, &out, &opts, &request) {
        Err(e) if e.is_usage() => return Err(UsageError(e.to_string()).into()),
        other => other?,
    };
    // A closed stdout (`| head`) is not an error: the files are written.
    let mut stdout = std::io::stdout().lock();
    for path in written {
        let _ = writeln!(stdout, "{}", path.display());
    }
    Ok(ExitCode::SUCCESS)
}
