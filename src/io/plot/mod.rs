//! Figures of the M9 observables, written as PNG and SVG.
//!
//! [`plot`] draws what `cellagg plot` asks for:
//! - output folders of `cellagg run` (`timeseries.csv`) or `cellagg
//!   ensemble` (`ensemble.csv`, preferred when a folder has both), overlaid,
//!   as the four figures of [`figures`] (`clusters`, `area`, `compactness`,
//!   `fractal_dimension`);
//! - a scan's folder (`scan.csv`, [`scan`]): one curve per value of the
//!   axis `by` (the others fixed with `where`), or a heat map of an
//!   observable at the last sample time over two axes.
//!
//! Conventions:
//! - Time t is in sweeps, on a logarithmic axis by default (rows with
//!   t <= 0 cannot be placed on it and are dropped) or a linear one, where
//!   t = 0 is shown. Value axes are linear unless [`PlotOptions::log_y`]
//!   names them; [`PlotOptions::limits`] fixes their range.
//! - Missing values break a line (and band); an ensemble's mean has a band
//!   of ± 1 standard error; points resting on one replica are hollow
//!   circles; the cuts of [`figures::Cuts`] leave points out.
//! - Several folders overlay in one figure, one colour each; legends name
//!   them by the parameters that differ (or `labels`), subtitles give the
//!   parameters they share, the engine and the replicas.
//! - Theory curves come from an optional `theory.csv` in each folder (see
//!   [`crate::io::fits::load_theory`]): Eq. 3 dotted (only inside its fit
//!   window), the plateau model long-dashed, Eq. 4 dotted.
//!
//! Parts: [`axis`] (scales, ticks), [`chart`] (the one figure drawer:
//! panels, lines, heat maps, lattices, insets), [`legend`] (where legends
//! and insets go), [`runs`] (reading folders), [`figures`] (the figures of
//! `plot` and their building blocks), [`scan`] (scans).
//!
//! Cost: reading is linear in the number of rows; drawing eight files takes
//! tens of milliseconds for a few hundred rows.

use std::fs;
use std::path::{Path, PathBuf};

use thiserror::Error;

use crate::io::png::PictureError;
use crate::io::table::TableError;
use crate::observe::series::Column;

pub mod axis;
pub mod chart;
pub mod figures;
pub mod legend;
pub mod runs;
pub mod scan;

pub use axis::{AxisSpec, Scale};
pub use chart::{Body, Chart, Figure, Heatmap, Inset, Line, Panel, Stroke, write_figure};

/// Why a figure could not be made.
#[derive(Debug, Error)]
pub enum PlotError {
    /// No folder was given.
    #[error("no output folder given to plot")]
    NoDirs,
    /// The number of labels differs from the number of folders.
    #[error("{labels} labels given for {dirs} folders")]
    LabelCount {
        /// Number of labels given.
        labels: usize,
        /// Number of folders given.
        dirs: usize,
    },
    /// A folder given does not exist.
    #[error("{}: not a folder", dir.display())]
    NoFolder {
        /// The path given.
        dir: PathBuf,
    },
    /// A folder holds neither `ensemble.csv` nor `timeseries.csv`.
    #[error("{}: neither ensemble.csv nor timeseries.csv found", dir.display())]
    NoData {
        /// The folder.
        dir: PathBuf,
    },
    /// A scan option was given for folders that are not one scan.
    #[error("{option} needs one scan folder (with scan.csv)")]
    NotAScan {
        /// The option (`--by`, `--where`, `--heatmap`).
        option: &'static str,
    },
    /// An axis that the scan does not have.
    #[error("the scan has no axis `{axis}` (its axes: {axes})")]
    UnknownAxis {
        /// The axis asked for.
        axis: String,
        /// The scan's axes.
        axes: String,
    },
    /// A value that no grid point has on its axis.
    #[error("no grid point has {axis} = {value} (values: {values})")]
    UnknownValue {
        /// The axis.
        axis: String,
        /// The value asked for.
        value: f64,
        /// The axis's values.
        values: String,
    },
    /// An axis left with several values where one curve family needs one.
    #[error(
        "axis `{axis}` has several values ({values}): choose one with --where {axis}=VALUE, or overlay them with --by {axis}"
    )]
    Ambiguous {
        /// The axis.
        axis: String,
        /// Its values.
        values: String,
    },
    /// An observable that the input does not hold.
    #[error("no column `{column}` to draw")]
    UnknownColumn {
        /// The column asked for.
        column: String,
    },
    /// A CSV file could not be read, lacks a column or holds a bad cell.
    #[error(transparent)]
    Table(#[from] TableError),
    /// A file or folder could not be written.
    #[error("{}: {error}", path.display())]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The underlying error (in the message, not a `source`: a chain of
        /// causes would print it twice).
        error: std::io::Error,
    },
    /// Drawing a figure or writing its PNG failed.
    #[error(transparent)]
    Picture(#[from] PictureError),
}

impl PlotError {
    /// Whether the error lies in what the user asked for (a folder, a
    /// label, an axis or value that does not exist): exit code 2.
    pub fn is_usage(&self) -> bool {
        !matches!(
            self,
            PlotError::Table(_) | PlotError::Io { .. } | PlotError::Picture(_)
        )
    }
}

/// A value axis of the figures, as `--ylim` and `--ylog` name it.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, strum::EnumString, strum::Display, strum::VariantNames,
)]
#[strum(serialize_all = "snake_case")]
pub enum Key {
    /// N(t).
    Clusters,
    /// The mean aggregate areas.
    Area,
    /// C_r.
    Bonds,
    /// C_nr.
    BondsNormalized,
    /// D(t).
    FractalDimension,
}

/// How the figures are drawn.
#[derive(Debug, Clone, PartialEq)]
pub struct PlotOptions {
    /// Legend names, one per folder (default: from the parameters).
    pub labels: Option<Vec<String>>,
    /// The time axis.
    pub time_scale: Scale,
    /// Value axes drawn on a log scale.
    pub log_y: Vec<Key>,
    /// Fixed value ranges.
    pub limits: Vec<(Key, (f64, f64))>,
    /// N(t) divided by N0.
    pub per_n0: bool,
    /// Fewest replicas behind a drawn point.
    pub min_replicas: usize,
    /// Fewest clusters (mean per replica) behind a D_ens point.
    pub min_clusters: f64,
}

/// The default cut of D_ens points: 10 clusters per replica on average.
pub const DEFAULT_MIN_CLUSTERS: f64 = 10.0;

impl Default for PlotOptions {
    fn default() -> Self {
        PlotOptions {
            labels: None,
            time_scale: Scale::Log,
            log_y: Vec::new(),
            limits: Vec::new(),
            per_n0: false,
            min_replicas: 1,
            min_clusters: DEFAULT_MIN_CLUSTERS,
        }
    }
}

/// What to draw of a scan.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ScanRequest {
    /// Overlay one curve per value of this axis.
    pub by: Option<String>,
    /// Fixed values of other axes.
    pub fixed: Vec<(String, f64)>,
    /// A heat map over these two axes instead of the curves.
    pub heatmap: Option<(String, String)>,
    /// The observable of the heat map.
    pub observable: Option<Column>,
}

/// Writes the figures of `dirs` into `out` (created if needed) and returns
/// the paths written, each figure `.png` then `.svg`. One folder holding
/// `scan.csv` is a scan, drawn as `scan` asks; otherwise the folders are
/// overlaid and `scan` must be empty.
pub fn plot(
    dirs: &[PathBuf],
    out: &Path,
    opts: &PlotOptions,
    request: &ScanRequest,
) -> Result<Vec<PathBuf>, PlotError> {
    if dirs.is_empty() {
        return Err(PlotError::NoDirs);
    }
    if let Some(dir) = dirs.iter().find(|d| !d.is_dir()) {
        return Err(PlotError::NoFolder { dir: dir.clone() });
    }
    let is_scan = dirs.len() == 1 && dirs[0].join("scan.csv").is_file();
    let figures = if is_scan {
        let scan = scan::Scan::load(&dirs[0])?;
        if let Some((x, y)) = &request.heatmap {
            let column = request.observable.unwrap_or(Column::AreaPerimeter);
            vec![scan::heatmap(&scan, (x, y), column, &request.fixed)?]
        } else {
            let free: Vec<&str> = request.by.as_deref().into_iter().collect();
            let points = scan.select(&free, &request.fixed)?;
            let datasets: Vec<runs::Dataset> = points.iter().map(|p| p.data.clone()).collect();
            figures_of(&datasets, opts)?
        }
    } else {
        if let Some(labels) = &opts.labels
            && labels.len() != dirs.len()
        {
            return Err(PlotError::LabelCount {
                labels: labels.len(),
                dirs: dirs.len(),
            });
        }
        for (given, option) in [
            (request.by.is_some(), "--by"),
            (!request.fixed.is_empty(), "--where"),
            (request.heatmap.is_some(), "--heatmap"),
        ] {
            if given {
                return Err(PlotError::NotAScan { option });
            }
        }
        let datasets = dirs
            .iter()
            .map(|d| runs::Dataset::load(d))
            .collect::<Result<Vec<_>, _>>()?;
        figures_of(&datasets, opts)?
    };
    fs::create_dir_all(out).map_err(|error| PlotError::Io {
        path: out.to_path_buf(),
        error,
    })?;
    let mut written = Vec::new();
    for figure in &figures {
        written.extend(write_figure(figure, out)?);
    }
    Ok(written)
}

/// The standard figures of overlaid datasets, with the labels checked.
fn figures_of(datasets: &[runs::Dataset], opts: &PlotOptions) -> Result<Vec<Figure>, PlotError> {
    if let Some(labels) = &opts.labels
        && labels.len() != datasets.len()
    {
        return Err(PlotError::LabelCount {
            labels: labels.len(),
            dirs: datasets.len(),
        });
    }
    let names = figures::labels(datasets, opts.labels.as_deref());
    Ok(figures::standard_figures(datasets, &names, opts))
}

#[cfg(test)]
mod tests {
    use super::runs::OBSERVABLES;
    use super::*;

    fn plot_dirs(
        dirs: &[PathBuf],
        out: &Path,
        labels: Option<&[String]>,
    ) -> Result<Vec<PathBuf>, PlotError> {
        let opts = PlotOptions {
            labels: labels.map(<[String]>::to_vec),
            ..PlotOptions::default()
        };
        plot(dirs, out, &opts, &ScanRequest::default())
    }
    use crate::io::png::decode_rgb_png;
    use crate::io::style::series_colour;
    use plotters::style::RGBColor;
    use std::fmt::Write as _;

    /// Sample times 0 and 10 per decade from 1 to 10^4, like `log:10`.
    fn times() -> Vec<f64> {
        std::iter::once(0.0)
            .chain((0..=40).map(|k| 10f64.powf(k as f64 / 10.0).round()))
            .collect()
    }

    /// Plausible observables at time t; `rate` speeds up aggregation.
    /// `fractal_dimension` is missing (empty) before aggregates exist.
    fn observables(t: f64, rate: f64) -> [Option<f64>; 6] {
        let n0 = 500.0;
        let n = 1.0 / (1.0 / n0 + rate * 1e-3 * t) + 20.0;
        let grow = 1.0 - (-rate * t / 50.0).exp();
        let relax = (-t / 3000.0).exp();
        let area_p = 5.0 + 120.0 * grow * (0.5 + 0.5 * relax);
        let area_g = 4.0 + 90.0 * grow * (0.6 + 0.4 * relax);
        let bonds = 1.0 + 80.0 * grow * (1.5 - 0.5 * relax);
        let bonds_n = 1.0 + 1.5 * grow * (1.0 - 0.6 * relax);
        let d = (t >= 20.0).then(|| 2.0 - 0.4 * (-rate * t / 3000.0).exp());
        [
            Some(n),
            Some(area_p),
            Some(area_g),
            Some(bonds),
            Some(bonds_n),
            d,
        ]
    }

    fn cell(v: Option<f64>) -> String {
        v.map(|v| v.to_string()).unwrap_or_default()
    }

    fn write_timeseries(dir: &Path, rate: f64) {
        let mut s = String::from("t,clusters,largest,");
        let names: Vec<&str> = OBSERVABLES[1..].iter().map(|c| c.name()).collect();
        s.push_str(&names.join(","));
        s.push('\n');
        for (i, t) in times().into_iter().enumerate() {
            let obs = observables(t, rate);
            let mut row = vec![t.to_string(), cell(obs[0]), "3".to_owned()];
            row.extend(obs[1..].iter().map(|v| cell(*v)));
            if i == 25 {
                row[3] = "NaN".to_owned(); // a missing area_perimeter
            }
            writeln!(s, "{}", row.join(",")).unwrap();
        }
        fs::write(dir.join("timeseries.csv"), s).unwrap();
    }

    /// `ensemble.csv`, leaving out the column `skip` if given.
    fn write_ensemble(dir: &Path, rate: f64, skip: Option<&str>) {
        let mut header = vec!["t".to_owned()];
        for name in OBSERVABLES.map(|c| c.name()) {
            header.push(format!("{name}_mean"));
            header.push(format!("{name}_se"));
        }
        header.push("replicas".to_owned());
        let keep: Vec<bool> = header.iter().map(|h| Some(h.as_str()) != skip).collect();
        let pick = |row: Vec<String>| -> String {
            row.into_iter()
                .zip(&keep)
                .filter(|(_, k)| **k)
                .map(|(c, _)| c)
                .collect::<Vec<_>>()
                .join(",")
        };
        let mut s = pick(header.clone()) + "\n";
        for t in times() {
            let mut row = vec![t.to_string()];
            for v in observables(t, rate) {
                row.push(cell(v));
                row.push(cell(v.map(|v| 0.04 * v.abs())));
            }
            row.push("16".to_owned());
            s += &(pick(row) + "\n");
        }
        fs::write(dir.join("ensemble.csv"), s).unwrap();
    }

    fn write_theory(dir: &Path, rate: f64) {
        let mut s = String::from("t,clusters,area_perimeter,area_gyration\n");
        for t in times() {
            let obs = observables(t, rate);
            let [n, ap, ag] = [obs[0], obs[1], obs[2]].map(|v| v.unwrap() * 1.05);
            writeln!(s, "{t},{n},{ap},{ag}").unwrap();
        }
        fs::write(dir.join("theory.csv"), s).unwrap();
    }

    fn count_colour(rgb: &[u8], colour: [u8; 3], tolerance: u8) -> usize {
        rgb.chunks(3)
            .filter(|p| {
                p.iter()
                    .zip(colour)
                    .all(|(&a, b)| a.abs_diff(b) <= tolerance)
            })
            .count()
    }

    fn rgb(c: RGBColor) -> [u8; 3] {
        [c.0, c.1, c.2]
    }

    /// The colour of a band: `colour` at 22% over white.
    fn band_rgb(c: RGBColor) -> [u8; 3] {
        rgb(c).map(|u| (0.22 * f64::from(u) + 0.78 * 255.0).round() as u8)
    }

    const Y_LABELS: [(&str, &str); 4] = [
        ("clusters", "N (clusters)"),
        ("area", "A (lattice sites)"),
        ("compactness", "C_nr = C_r / (n − 1)"),
        ("fractal_dimension", "D_ens (Rg ~ n^(1/D) across clusters)"),
    ];

    /// Checks the eight files: names, PNG size, SVG text.
    fn check_outputs(out: &Path, written: &[PathBuf], legend: &[&str]) {
        let expected: Vec<PathBuf> = Y_LABELS
            .iter()
            .flat_map(|(stem, _)| ["png", "svg"].map(|ext| out.join(format!("{stem}.{ext}"))))
            .collect();
        assert_eq!(written, expected);
        for (stem, y_label) in Y_LABELS {
            let (w, h, _) = decode_rgb_png(&out.join(format!("{stem}.png")));
            // Compactness has two panels; the D figure a line of notes.
            let want = match stem {
                "compactness" => (1400, 700),
                "fractal_dimension" => (1000, 731),
                _ => figures::FIGURE_SIZE,
            };
            assert_eq!((w, h), want, "{stem}.png");
            let svg = fs::read_to_string(out.join(format!("{stem}.svg"))).unwrap();
            assert!(
                svg.starts_with("<svg"),
                "{stem}.svg starts {:?}",
                &svg[..20]
            );
            assert!(
                svg.contains("t (sweeps)"),
                "{stem}.svg lacks the time label"
            );
            assert!(svg.contains(y_label), "{stem}.svg lacks {y_label:?}");
            for label in legend {
                assert!(svg.contains(label), "{stem}.svg lacks legend {label:?}");
            }
        }
    }

    #[test]
    fn ensemble_dir_gives_lines_bands_and_theory() {
        let tmp = tempfile::tempdir().unwrap();
        let root = tmp.path().to_path_buf();
        let dir = root.join("rho0.05");
        fs::create_dir_all(&dir).unwrap();
        write_ensemble(&dir, 1.0, None);
        write_theory(&dir, 1.0);
        let out = root.join("figures");
        let written = plot_dirs(std::slice::from_ref(&dir), &out, None).unwrap();
        check_outputs(&out, &written, &["rho0.05"]);
        let svg = fs::read_to_string(out.join("clusters.svg")).unwrap();
        assert!(svg.contains("Eq. 3 fit (in its window)"));
        let (_, _, pixels) = decode_rgb_png(&out.join("clusters.png"));
        let line = count_colour(&pixels, rgb(series_colour(0)), 0);
        let band = count_colour(&pixels, band_rgb(series_colour(0)), 3);
        assert!(line > 500, "{line} line pixels");
        assert!(band > 2000, "{band} band pixels");
    }

    #[test]
    fn timeseries_dir_gives_lines_without_bands() {
        let tmp = tempfile::tempdir().unwrap();
        let root = tmp.path().to_path_buf();
        let dir = root.join("single");
        fs::create_dir_all(&dir).unwrap();
        write_timeseries(&dir, 1.0);
        let out = root.join("figures");
        let written = plot_dirs(std::slice::from_ref(&dir), &out, None).unwrap();
        check_outputs(&out, &written, &["single"]);
        let svg = fs::read_to_string(out.join("clusters.svg")).unwrap();
        assert!(!svg.contains("theory"));
        let (_, _, pixels) = decode_rgb_png(&out.join("area.png"));
        assert!(count_colour(&pixels, rgb(series_colour(0)), 0) > 500);
        let band = count_colour(&pixels, band_rgb(series_colour(0)), 3);
        assert!(band < 200, "{band} band-coloured pixels");
    }

    #[test]
    fn two_dirs_overlay_with_colours_and_labels() {
        let tmp = tempfile::tempdir().unwrap();
        let root = tmp.path().to_path_buf();
        let (a, b) = (root.join("a"), root.join("b"));
        fs::create_dir_all(&a).unwrap();
        fs::create_dir_all(&b).unwrap();
        write_ensemble(&a, 0.5, None);
        write_timeseries(&b, 2.0);
        let out = root.join("figures");
        let labels = ["rho = 0.0125".to_owned(), "rho = 0.05".to_owned()];
        let written = plot_dirs(&[a, b], &out, Some(&labels)).unwrap();
        check_outputs(&out, &written, &["rho = 0.0125", "rho = 0.05"]);
        let (_, _, pixels) = decode_rgb_png(&out.join("fractal_dimension.png"));
        for i in 0..2 {
            let n = count_colour(&pixels, rgb(series_colour(i)), 0);
            assert!(n > 300, "series {i}: {n} pixels");
        }
    }

    #[test]
    fn missing_column_names_file_and_column() {
        let tmp = tempfile::tempdir().unwrap();
        let root = tmp.path().to_path_buf();
        write_ensemble(&root, 1.0, Some("bonds_se"));
        let err = plot_dirs(std::slice::from_ref(&root), &root.join("out"), None).unwrap_err();
        match &err {
            PlotError::Table(TableError::MissingColumn { path, column }) => {
                assert_eq!(path, &root.join("ensemble.csv"));
                assert_eq!(column, "bonds_se");
            }
            other => panic!("unexpected error {other}"),
        }
        let text = err.to_string();
        assert!(
            text.contains("ensemble.csv") && text.contains("`bonds_se`"),
            "{text}"
        );
        assert!(!root.join("out").exists(), "nothing is written on error");
    }

    #[test]
    fn bad_inputs_are_errors() {
        let tmp = tempfile::tempdir().unwrap();
        let root = tmp.path().to_path_buf();
        let one = std::slice::from_ref(&root);
        assert!(matches!(
            plot_dirs(&[], &root, None),
            Err(PlotError::NoDirs)
        ));
        assert!(matches!(
            plot_dirs(one, &root, None),
            Err(PlotError::NoData { .. })
        ));
        assert!(matches!(
            plot_dirs(one, &root, Some(&[])),
            Err(PlotError::LabelCount { labels: 0, dirs: 1 })
        ));
        fs::write(root.join("timeseries.csv"), "clusters\n3\n").unwrap();
        let err = plot_dirs(one, &root, None).unwrap_err();
        assert!(
            matches!(&err, PlotError::Table(TableError::MissingColumn { column, .. }) if column == "t")
        );
        write_timeseries(&root, 1.0);
        let text = fs::read_to_string(root.join("timeseries.csv")).unwrap();
        fs::write(
            root.join("timeseries.csv"),
            text.replacen("\n1,", "\nabc,", 1),
        )
        .unwrap();
        match plot_dirs(one, &root, None).unwrap_err() {
            PlotError::Table(TableError::Parse {
                line,
                column,
                value,
                ..
            }) => assert_eq!((line, column.as_str(), value.as_str()), (3, "t", "abc")),
            other => panic!("unexpected error {other}"),
        }
    }

    /// A scan's merged table: beta x n0, 2 x 2, the observables of `rate`.
    fn write_scan(dir: &Path) {
        let mut header = vec!["beta".to_owned(), "n0".to_owned(), "t".to_owned()];
        for name in OBSERVABLES.map(|c| c.name()) {
            for s in ["mean", "se", "n"] {
                header.push(format!("{name}_{s}"));
            }
        }
        let mut text = header.join(",") + "\n";
        for (beta, n0, rate) in [
            (0.005, 1000, 0.5),
            (0.005, 2000, 1.0),
            (0.05, 1000, 1.5),
            (0.05, 2000, 2.0),
        ] {
            for t in times() {
                let mut row = vec![beta.to_string(), n0.to_string(), t.to_string()];
                for v in observables(t, rate) {
                    row.push(cell(v));
                    row.push(cell(v.map(|v| 0.04 * v.abs())));
                    row.push(if v.is_some() {
                        "8".to_owned()
                    } else {
                        "0".to_owned()
                    });
                }
                text.push_str(&(row.join(",") + "\n"));
            }
        }
        fs::write(dir.join("scan.csv"), text).unwrap();
    }

    #[test]
    fn a_scan_overlays_one_curve_per_value_and_maps_two_axes() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path().join("scan");
        fs::create_dir_all(&dir).unwrap();
        write_scan(&dir);
        let out = tmp.path().join("figs");
        let opts = PlotOptions::default();
        let by_beta = ScanRequest {
            by: Some("beta".to_owned()),
            fixed: vec![("n0".to_owned(), 2000.0)],
            ..ScanRequest::default()
        };
        let written = plot(std::slice::from_ref(&dir), &out, &opts, &by_beta).unwrap();
        assert_eq!(written.len(), 8);
        let svg = fs::read_to_string(out.join("area.svg")).unwrap();
        for label in ["β = 0.005", "β = 0.05", "N0 = 2000"] {
            assert!(svg.contains(label), "area.svg lacks {label:?}");
        }
        let (_, _, pixels) = decode_rgb_png(&out.join("clusters.png"));
        for i in 0..2 {
            assert!(
                count_colour(&pixels, rgb(series_colour(i)), 0) > 300,
                "curve {i}"
            );
        }
        // n0 left free: ambiguous, and the message says how to fix it.
        let free = ScanRequest {
            by: Some("beta".to_owned()),
            ..ScanRequest::default()
        };
        let err = plot(std::slice::from_ref(&dir), &out, &opts, &free).unwrap_err();
        assert!(err.is_usage());
        assert!(err.to_string().contains("--where n0=VALUE"), "{err}");
        let unknown = ScanRequest {
            by: Some("mu".to_owned()),
            ..ScanRequest::default()
        };
        let err = plot(std::slice::from_ref(&dir), &out, &opts, &unknown).unwrap_err();
        assert!(
            err.to_string()
                .contains("no axis `mu` (its axes: beta, n0)"),
            "{err}"
        );
        let missing = ScanRequest {
            by: Some("beta".to_owned()),
            fixed: vec![("n0".to_owned(), 3000.0)],
            ..ScanRequest::default()
        };
        let err = plot(std::slice::from_ref(&dir), &out, &opts, &missing).unwrap_err();
        assert!(err.to_string().contains("values: 1000, 2000"), "{err}");
        // The heat map of the final A_P over n0 x beta.
        let heat = ScanRequest {
            heatmap: Some(("n0".to_owned(), "beta".to_owned())),
            ..ScanRequest::default()
        };
        let written = plot(std::slice::from_ref(&dir), &out, &opts, &heat).unwrap();
        assert_eq!(
            written,
            [
                out.join("heatmap-area_perimeter.png"),
                out.join("heatmap-area_perimeter.svg")
            ]
        );
        let svg = fs::read_to_string(&written[1]).unwrap();
        // The cell of (n0 = 2000, beta = 0.05) shows its last A_P.
        let last = chart::cell_text(observables(10000.0, 2.0)[1].unwrap());
        assert!(svg.contains(&last), "heat map lacks the value {last}");
        // Scan options on folders that are not a scan are refused.
        let plain = tmp.path().join("plain");
        fs::create_dir_all(&plain).unwrap();
        write_timeseries(&plain, 1.0);
        let err = plot(&[plain], &out, &opts, &by_beta).unwrap_err();
        assert!(
            matches!(err, PlotError::NotAScan { option: "--by" }),
            "{err}"
        );
    }

    #[test]
    fn options_change_axes_and_cut_points() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path().join("e");
        fs::create_dir_all(&dir).unwrap();
        write_ensemble(&dir, 1.0, None);
        let ds = runs::Dataset::load(&dir).unwrap();
        let names = figures::labels(std::slice::from_ref(&ds), None);
        let opts = PlotOptions {
            time_scale: Scale::Linear,
            log_y: vec![Key::Clusters],
            limits: vec![(Key::Area, (0.0, 500.0))],
            per_n0: true,
            ..PlotOptions::default()
        };
        let figs = figures::standard_figures(std::slice::from_ref(&ds), &names, &opts);
        let Body::Chart(chart) = &figs[0].panels[0].body else {
            panic!("a chart");
        };
        // A linear time axis keeps t = 0; N / N0 starts at 1 (N0 from t = 0
        // without parameters).
        assert_eq!(chart.x.scale, Scale::Linear);
        assert_eq!(chart.y.scale, Scale::Log);
        assert_eq!(chart.lines[0].points[0], (0.0, 1.0));
        let axis = axis::Axis::new(&chart.x, chart.lines[0].points.iter().map(|p| p.0));
        assert_eq!(axis.lo, 0.0);
        let Body::Chart(area) = &figs[1].panels[0].body else {
            panic!("a chart");
        };
        assert_eq!(area.y.limits, Some((0.0, 500.0)));
        // Cuts: a D_ens point needs 10 clusters per replica on average.
        let line = figures::observable_line(
            &ds,
            Column::FractalDimension,
            None,
            series_colour(0),
            Stroke::Solid,
            1.0,
            figures::Cuts {
                min_replicas: 20,
                min_clusters: 0.0,
            },
        );
        // Every mean rests on 16 replicas here, fewer than 20: nothing drawn.
        assert!(line.points.iter().all(|p| p.1.is_nan()));
    }
}
