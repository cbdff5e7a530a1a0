//! Figures of the M9 observables against time, written as PNG and SVG.
//!
//! [`plot_dirs`] reads output folders of `cellagg run` (`timeseries.csv`) or
//! `cellagg ensemble` (`ensemble.csv`, preferred when a folder has both) and
//! writes four figures, each as `<name>.png` and `<name>.svg` with the same
//! content, [`FIGURE_SIZE`] pixels:
//! - `clusters`: the number of clusters N(t);
//! - `area`: the mean aggregate area, perimeter estimate A_P (solid line) and
//!   gyration estimate A_g (dashed line) on one set of axes;
//! - `compactness`: two panels, bonds C_r (left) and normalised bonds C_nr
//!   (right);
//! - `fractal_dimension`: D(t).
//!
//! Conventions:
//! - Time t is in sweeps, on a logarithmic axis. Rows with t <= 0 (every run
//!   samples t = 0) cannot be placed on it and are *dropped*, not shifted.
//! - Empty, `NaN` or infinite cells are missing values: the line (and band)
//!   breaks there; an isolated value is drawn as a dot.
//! - An `ensemble.csv` column is drawn as its mean with a translucent band of
//!   mean ± 1 standard error; a `timeseries.csv` column as a plain line.
//! - Several folders overlay on one figure, one colour each; the legend names
//!   them (folder name unless labels are given) and, where a panel mixes line
//!   styles, explains the styles in black.
//! - Theory curves come from an optional `theory.csv` in each folder (see
//!   [`load_theory`]) and are drawn dotted in the folder's colour.
//! - Text uses DejaVu Sans embedded from `assets/` and registered with
//!   plotters once per process; no system font library is used.
//!
//! Cost: reading is linear in the number of rows; drawing eight files takes
//! tens of milliseconds for a few hundred rows.

use std::collections::HashMap;
use std::fs;
use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use thiserror::Error;

use super::png::encode_rgb_png;
use super::style::{FONT, ensure_font, format_tick, series_colour};

/// Width and height, in pixels, of every figure (PNG pixels, SVG user units).
pub const FIGURE_SIZE: (u32, u32) = (1000, 700);

/// Why a figure could not be made.
#[derive(Debug, Error)]
pub enum PlotError {
    /// `plot_dirs` was called without any folder.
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
    /// A folder holds neither `ensemble.csv` nor `timeseries.csv`.
    #[error("{}: neither ensemble.csv nor timeseries.csv found", dir.display())]
    NoData {
        /// The folder.
        dir: PathBuf,
    },
    /// A CSV file lacks a column the figures need.
    #[error("{}: missing column `{column}`", path.display())]
    MissingColumn {
        /// The CSV file.
        path: PathBuf,
        /// The missing column's name.
        column: String,
    },
    /// A cell is neither empty nor a number.
    #[error("{}: line {line}, column `{column}`: {value:?} is not a number", path.display())]
    Parse {
        /// The CSV file.
        path: PathBuf,
        /// Line number in the file (the header is line 1).
        line: usize,
        /// The column's name.
        column: String,
        /// The offending text.
        value: String,
    },
    /// The CSV file could not be read or is malformed (e.g. ragged rows).
    #[error("{}: {source}", path.display())]
    Csv {
        /// The CSV file.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: csv::Error,
    },
    /// A file or folder could not be written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// Drawing a figure failed.
    #[error("drawing {}: {message}", path.display())]
    Draw {
        /// The figure being drawn.
        path: PathBuf,
        /// The drawing backend's message.
        message: String,
    },
    /// Encoding a PNG failed.
    #[error("writing {}: {source}", path.display())]
    Encode {
        /// The PNG file.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: png::EncodingError,
    },
}

/// Theory curves (docs/model.md M10) to overlay, as (t in sweeps, value)
/// points.
///
/// Each curve is optional; points with t <= 0 or a non-finite value are not
/// drawn.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TheoryCurves {
    /// N(t), Eq. 3 with the fitted K.
    pub clusters: Option<Vec<(f64, f64)>>,
    /// A(t), Eq. 4 fitted to the perimeter area estimate.
    pub area_perimeter: Option<Vec<(f64, f64)>>,
    /// A(t), Eq. 4 fitted to the gyration area estimate.
    pub area_gyration: Option<Vec<(f64, f64)>>,
}

/// Reads `dir/theory.csv`, columns `t` and any of `clusters`,
/// `area_perimeter`, `area_gyration` (a missing column leaves that curve
/// `None`; empty cells are skipped).
///
/// Returns `Ok(None)` when the file does not exist, and an error when it
/// exists but is malformed (so that a broken fit is not silently left out).
pub fn load_theory(dir: &Path) -> Result<Option<TheoryCurves>, PlotError> {
    let path = dir.join("theory.csv");
    if !path.is_file() {
        return Ok(None);
    }
    let table = Table::read(&path)?;
    let t = table.column("t")?;
    let curve = |name: &str| -> Result<Option<Vec<(f64, f64)>>, PlotError> {
        Ok(table.optional_column(name)?.map(|y| {
            t.iter()
                .zip(&y)
                .filter_map(|(t, y)| Some(((*t)?, (*y)?)))
                .collect()
        }))
    };
    Ok(Some(TheoryCurves {
        clusters: curve("clusters")?,
        area_perimeter: curve("area_perimeter")?,
        area_gyration: curve("area_gyration")?,
    }))
}

/// Writes the figures of the folders `dirs` (overlaid, in that order) into
/// `out` (created if needed) and returns the paths written: `clusters`,
/// `area`, `compactness` and `fractal_dimension`, each `.png` then `.svg`.
///
/// `labels`, if given, name the folders in the legends (one per folder);
/// otherwise each folder's last path component is used.
pub fn plot_dirs(
    dirs: &[PathBuf],
    out: &Path,
    labels: Option<&[String]>,
) -> Result<Vec<PathBuf>, PlotError> {
    if dirs.is_empty() {
        return Err(PlotError::NoDirs);
    }
    if let Some(labels) = labels
        && labels.len() != dirs.len()
    {
        return Err(PlotError::LabelCount {
            labels: labels.len(),
            dirs: dirs.len(),
        });
    }
    let runs = dirs
        .iter()
        .enumerate()
        .map(|(i, dir)| {
            let label = match labels {
                Some(labels) => labels[i].clone(),
                None => dir
                    .file_name()
                    .map(|n| n.to_string_lossy().into_owned())
                    .unwrap_or_else(|| dir.display().to_string()),
            };
            Run::load(dir, label)
        })
        .collect::<Result<Vec<_>, _>>()?;
    fs::create_dir_all(out).map_err(|source| PlotError::Io {
        path: out.to_path_buf(),
        source,
    })?;
    ensure_font();
    let mut written = Vec::new();
    for figure in figures() {
        written.extend(write_figure(&figure, &runs, out)?);
    }
    Ok(written)
}

/// The observables every input file must provide.
const OBSERVABLES: [&str; 6] = [
    "clusters",
    "area_perimeter",
    "area_gyration",
    "bonds",
    "bonds_normalized",
    "fractal_dimension",
];

/// A CSV file held as text, with the columns looked up by name.
struct Table {
    path: PathBuf,
    headers: Vec<String>,
    rows: Vec<csv::StringRecord>,
}

impl Table {
    fn read(path: &Path) -> Result<Self, PlotError> {
        let csv_err = |source| PlotError::Csv {
            path: path.to_path_buf(),
            source,
        };
        let mut reader = csv::ReaderBuilder::new()
            .trim(csv::Trim::All)
            .from_path(path)
            .map_err(csv_err)?;
        let headers = reader
            .headers()
            .map_err(csv_err)?
            .iter()
            .map(str::to_owned)
            .collect();
        let rows = reader
            .records()
            .collect::<Result<Vec<_>, _>>()
            .map_err(csv_err)?;
        Ok(Self {
            path: path.to_path_buf(),
            headers,
            rows,
        })
    }

    /// The column `name` as numbers, `None` for missing values.
    fn column(&self, name: &str) -> Result<Vec<Option<f64>>, PlotError> {
        self.optional_column(name)?
            .ok_or_else(|| PlotError::MissingColumn {
                path: self.path.clone(),
                column: name.to_owned(),
            })
    }

    /// Like [`Table::column`], `Ok(None)` when the column is absent.
    fn optional_column(&self, name: &str) -> Result<Option<Vec<Option<f64>>>, PlotError> {
        let Some(index) = self.headers.iter().position(|h| h == name) else {
            return Ok(None);
        };
        self.rows
            .iter()
            .enumerate()
            .map(|(i, row)| {
                let text = row.get(index).unwrap_or("");
                parse_cell(text).ok_or_else(|| PlotError::Parse {
                    path: self.path.clone(),
                    line: i + 2,
                    column: name.to_owned(),
                    value: text.to_owned(),
                })
            })
            .collect::<Result<Vec<_>, _>>()
            .map(Some)
    }
}

/// `Some(None)` for a missing value (empty, NaN, infinite), `Some(Some(v))`
/// for a finite number, `None` for text that is not a number.
fn parse_cell(text: &str) -> Option<Option<f64>> {
    if text.is_empty() {
        return Some(None);
    }
    let v: f64 = text.parse().ok()?;
    Some(v.is_finite().then_some(v))
}

/// One observable of one folder: values and, for ensembles, standard errors.
struct Column {
    value: Vec<Option<f64>>,
    se: Option<Vec<Option<f64>>>,
}

/// Everything drawn for one folder.
struct Run {
    label: String,
    t: Vec<Option<f64>>,
    columns: HashMap<&'static str, Column>,
    theory: Option<TheoryCurves>,
}

impl Run {
    fn load(dir: &Path, label: String) -> Result<Self, PlotError> {
        let ensemble = dir.join("ensemble.csv");
        let timeseries = dir.join("timeseries.csv");
        let (table, is_ensemble) = if ensemble.is_file() {
            (Table::read(&ensemble)?, true)
        } else if timeseries.is_file() {
            (Table::read(&timeseries)?, false)
        } else {
            return Err(PlotError::NoData {
                dir: dir.to_path_buf(),
            });
        };
        let t = table.column("t")?;
        let mut columns = HashMap::new();
        for name in OBSERVABLES {
            let column = if is_ensemble {
                Column {
                    value: table.column(&format!("{name}_mean"))?,
                    se: Some(table.column(&format!("{name}_se"))?),
                }
            } else {
                Column {
                    value: table.column(name)?,
                    se: None,
                }
            };
            columns.insert(name, column);
        }
        Ok(Self {
            label,
            t,
            columns,
            theory: load_theory(dir)?,
        })
    }
}

/// How a line is stroked.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Dash {
    Solid,
    Dashed,
    Dotted,
}

/// Picks the theory curve of an observable from a folder's curves.
type TheoryPick = fn(&TheoryCurves) -> Option<&Vec<(f64, f64)>>;

/// One observable drawn in a panel.
struct Curve {
    column: &'static str,
    /// Legend text explaining the line style, when a panel has several curves.
    name: &'static str,
    dash: Dash,
    theory: TheoryPick,
}

/// One set of axes.
struct Panel {
    caption: &'static str,
    y_desc: &'static str,
    curves: Vec<Curve>,
    legend: SeriesLabelPosition,
}

/// One output figure (`stem.png`, `stem.svg`).
struct Figure {
    stem: &'static str,
    panels: Vec<Panel>,
}

fn no_theory(_: &TheoryCurves) -> Option<&Vec<(f64, f64)>> {
    None
}

/// The four figures, in output order.
fn figures() -> Vec<Figure> {
    vec![
        Figure {
            stem: "clusters",
            panels: vec![Panel {
                caption: "Number of clusters N(t)",
                y_desc: "N (clusters)",
                curves: vec![Curve {
                    column: "clusters",
                    name: "simulation",
                    dash: Dash::Solid,
                    theory: |c| c.clusters.as_ref(),
                }],
                legend: SeriesLabelPosition::UpperRight,
            }],
        },
        Figure {
            stem: "area",
            panels: vec![Panel {
                caption: "Mean aggregate area",
                y_desc: "A (lattice sites)",
                curves: vec![
                    Curve {
                        column: "area_perimeter",
                        name: "A_P = P²/(4π)",
                        dash: Dash::Solid,
                        theory: |c| c.area_perimeter.as_ref(),
                    },
                    Curve {
                        column: "area_gyration",
                        name: "A_g = 2π Rg²",
                        dash: Dash::Dashed,
                        theory: |c| c.area_gyration.as_ref(),
                    },
                ],
                legend: SeriesLabelPosition::UpperLeft,
            }],
        },
        Figure {
            stem: "compactness",
            panels: vec![
                Panel {
                    caption: "Compactness C_r",
                    y_desc: "C_r (bonds per aggregate)",
                    curves: vec![Curve {
                        column: "bonds",
                        name: "simulation",
                        dash: Dash::Solid,
                        theory: no_theory,
                    }],
                    legend: SeriesLabelPosition::UpperLeft,
                },
                Panel {
                    caption: "Normalised compactness C_nr",
                    y_desc: "C_nr = C_r / (n − 1)",
                    curves: vec![Curve {
                        column: "bonds_normalized",
                        name: "simulation",
                        dash: Dash::Solid,
                        theory: no_theory,
                    }],
                    legend: SeriesLabelPosition::UpperLeft,
                },
            ],
        },
        Figure {
            stem: "fractal_dimension",
            panels: vec![Panel {
                caption: "Fractal dimension D(t)",
                y_desc: "D (from Rg ~ n^(1/D))",
                curves: vec![Curve {
                    column: "fractal_dimension",
                    name: "simulation",
                    dash: Dash::Solid,
                    theory: no_theory,
                }],
                legend: SeriesLabelPosition::UpperLeft,
            }],
        },
    ]
}

/// Splits rows into contiguous runs of drawable points: a row with t <= 0 is
/// dropped (it cannot go on the log axis), a missing t or value ends the
/// current run.
fn split_runs<P>(rows: impl Iterator<Item = (Option<f64>, Option<P>)>) -> Vec<Vec<(f64, P)>> {
    let mut out = Vec::new();
    let mut current = Vec::new();
    for (t, value) in rows {
        match (t, value) {
            (Some(t), _) if t <= 0.0 => {}
            (Some(t), Some(value)) => current.push((t, value)),
            _ => {
                if !current.is_empty() {
                    out.push(std::mem::take(&mut current));
                }
            }
        }
    }
    if !current.is_empty() {
        out.push(current);
    }
    out
}

/// Contiguous runs of (t, y) points.
fn segments(t: &[Option<f64>], y: &[Option<f64>]) -> Vec<Vec<(f64, f64)>> {
    split_runs(t.iter().copied().zip(y.iter().copied()))
}

/// Contiguous runs of (t, y - se, y + se), for the standard-error bands.
fn band_segments(
    t: &[Option<f64>],
    y: &[Option<f64>],
    se: &[Option<f64>],
) -> Vec<Vec<(f64, f64, f64)>> {
    let rows = t
        .iter()
        .copied()
        .zip(y.iter().zip(se).map(|(y, s)| y.zip(*s)));
    split_runs(rows)
        .into_iter()
        .map(|run| {
            run.into_iter()
                .map(|(t, (y, s))| (t, y - s, y + s))
                .collect()
        })
        .collect()
}

/// What one panel draws for one folder and one curve.
struct Prepared {
    lines: Vec<Vec<(f64, f64)>>,
    bands: Vec<Vec<(f64, f64, f64)>>,
    theory: Vec<(f64, f64)>,
}

fn prepare(run: &Run, curve: &Curve) -> Prepared {
    let column = &run.columns[curve.column];
    let bands = match &column.se {
        Some(se) => band_segments(&run.t, &column.value, se),
        None => Vec::new(),
    };
    let theory = run
        .theory
        .as_ref()
        .and_then(curve.theory)
        .map(|pts| {
            pts.iter()
                .copied()
                .filter(|(t, y)| *t > 0.0 && t.is_finite() && y.is_finite())
                .collect()
        })
        .unwrap_or_default();
    Prepared {
        lines: segments(&run.t, &column.value),
        bands,
        theory,
    }
}

/// The positive sample times of all runs, as (min, max): every panel of
/// every figure shares this time axis, whichever values are missing.
fn time_range(runs: &[Run]) -> Option<(f64, f64)> {
    runs.iter()
        .flat_map(|run| run.t.iter().flatten().copied())
        .filter(|t| *t > 0.0)
        .fold(None, |acc, t| {
            Some(acc.map_or((t, t), |(lo, hi): (f64, f64)| (lo.min(t), hi.max(t))))
        })
}

/// The (log) time range and the value range that show everything drawn:
/// times from `times` (else from the theory curves, else 1..10), values from
/// lines, bands and the theory points inside the time range.
fn ranges(prepared: &[Vec<Prepared>], times: Option<(f64, f64)>) -> ((f64, f64), (f64, f64)) {
    let minmax = |it: &mut dyn Iterator<Item = f64>| {
        it.fold(None, |acc: Option<(f64, f64)>, v| {
            Some(acc.map_or((v, v), |(lo, hi)| (lo.min(v), hi.max(v))))
        })
    };
    let mut theory_t = prepared
        .iter()
        .flatten()
        .flat_map(|p| p.theory.iter().map(|&(t, _)| t));
    let (t0, t1) = times
        .or_else(|| minmax(&mut theory_t))
        .unwrap_or((1.0, 10.0));
    let (t0, t1) = if t0 < t1 {
        (t0, t1)
    } else {
        (t0 / 2.0, t1 * 2.0)
    };
    let in_range = |t: f64| (t0..=t1).contains(&t);
    let mut values = prepared.iter().flatten().flat_map(|p| {
        let lines = p.lines.iter().flatten().map(|&(_, y)| y);
        let bands = p.bands.iter().flatten().flat_map(|&(_, lo, hi)| [lo, hi]);
        let theory = p
            .theory
            .iter()
            .filter(move |(t, _)| in_range(*t))
            .map(|&(_, y)| y);
        lines.chain(bands).chain(theory)
    });
    let (y0, y1) = minmax(&mut values).unwrap_or((0.0, 1.0));
    let pad = if y1 > y0 {
        0.05 * (y1 - y0)
    } else {
        0.1 * y0.abs().max(1.0)
    };
    ((t0, t1), (y0 - pad, y1 + pad))
}

/// A panel's chart: log time axis, linear value axis.
type Chart<'a, DB> = ChartContext<'a, DB, Cartesian2d<LogCoord<f64>, RangedCoordf64>>;

fn style(colour: RGBColor) -> ShapeStyle {
    colour.stroke_width(2)
}

fn draw_line<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    points: &[(f64, f64)],
    dash: Dash,
    colour: RGBColor,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let st = style(colour);
    if points.len() == 1 {
        chart.draw_series(std::iter::once(Circle::new(points[0], 3, colour.filled())))?;
        return Ok(());
    }
    let pts = points.iter().copied();
    match dash {
        Dash::Solid => {
            chart.draw_series(LineSeries::new(pts, st))?;
        }
        Dash::Dashed => {
            chart.draw_series(DashedLineSeries::new(pts, 10, 6, st))?;
        }
        Dash::Dotted => {
            chart.draw_series(DashedLineSeries::new(pts, 2, 5, st))?;
        }
    }
    Ok(())
}

/// Adds a legend entry (an invisible series) with a line sample of `dash`.
fn legend_entry<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    label: &str,
    dash: Dash,
    colour: RGBColor,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let st = style(colour);
    let anno = chart
        .draw_series(std::iter::empty::<PathElement<(f64, f64)>>())?
        .label(label);
    match dash {
        Dash::Solid => {
            anno.legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], st));
        }
        Dash::Dashed => {
            anno.legend(move |(x, y)| {
                EmptyElement::at((x, y))
                    + PathElement::new(vec![(0, 0), (9, 0)], st)
                    + PathElement::new(vec![(15, 0), (24, 0)], st)
            });
        }
        Dash::Dotted => {
            anno.legend(move |(x, y)| {
                EmptyElement::at((x, y))
                    + PathElement::new(vec![(0, 0), (2, 0)], st)
                    + PathElement::new(vec![(7, 0), (9, 0)], st)
                    + PathElement::new(vec![(14, 0), (16, 0)], st)
                    + PathElement::new(vec![(21, 0), (23, 0)], st)
            });
        }
    }
    Ok(())
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    panel: &Panel,
    runs: &[Run],
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let prepared: Vec<Vec<Prepared>> = runs
        .iter()
        .map(|run| panel.curves.iter().map(|c| prepare(run, c)).collect())
        .collect();
    let ((t0, t1), (y0, y1)) = ranges(&prepared, time_range(runs));
    let mut chart = ChartBuilder::on(area)
        .caption(panel.caption, (FONT, 26))
        .margin(15)
        .margin_right(40)
        .x_label_area_size(60)
        .y_label_area_size(85)
        .build_cartesian_2d((t0..t1).log_scale(), y0..y1)?;
    chart
        .configure_mesh()
        .x_desc("t (sweeps)")
        .y_desc(panel.y_desc)
        .axis_desc_style((FONT, 20))
        .label_style((FONT, 16))
        .x_label_formatter(&|v| format_tick(*v))
        .y_label_formatter(&|v| format_tick(*v))
        .bold_line_style(BLACK.mix(0.12))
        .light_line_style(BLACK.mix(0.04))
        // Evenly spaced minor lines would mislead on a log axis.
        .x_max_light_lines(0)
        .y_max_light_lines(1)
        .draw()?;

    for (i, per_curve) in prepared.iter().enumerate() {
        let fill = series_colour(i).mix(0.22).filled();
        for band in per_curve.iter().flat_map(|p| &p.bands) {
            if band.len() < 2 {
                continue;
            }
            let outline: Vec<(f64, f64)> = band
                .iter()
                .map(|&(t, _, hi)| (t, hi))
                .chain(band.iter().rev().map(|&(t, lo, _)| (t, lo)))
                .collect();
            chart.draw_series(std::iter::once(Polygon::new(outline, fill)))?;
        }
    }
    let mut any_theory = false;
    let mut any_data = false;
    for (i, per_curve) in prepared.iter().enumerate() {
        let colour = series_colour(i);
        for (p, curve) in per_curve.iter().zip(&panel.curves) {
            for line in &p.lines {
                any_data = true;
                draw_line(&mut chart, line, curve.dash, colour)?;
            }
            // Theory outside the sampled times would run off the axes.
            let theory: Vec<(f64, f64)> = p
                .theory
                .iter()
                .copied()
                .filter(|(t, _)| (t0..=t1).contains(t))
                .collect();
            if !theory.is_empty() {
                any_theory = true;
                draw_line(&mut chart, &theory, Dash::Dotted, colour)?;
            }
        }
    }

    for (i, run) in runs.iter().enumerate() {
        legend_entry(&mut chart, &run.label, Dash::Solid, series_colour(i))?;
    }
    if panel.curves.len() > 1 {
        for curve in &panel.curves {
            legend_entry(&mut chart, curve.name, curve.dash, BLACK)?;
        }
    }
    if any_theory {
        legend_entry(&mut chart, "theory (M10 fit)", Dash::Dotted, BLACK)?;
    }
    chart
        .configure_series_labels()
        .position(panel.legend.clone())
        .margin(12)
        .label_font((FONT, 18))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK.mix(0.4))
        .draw()?;

    if !any_data {
        let (w, h) = area.dim_in_pixel();
        area.draw(&Text::new(
            "no finite values",
            (w as i32 / 2 - 70, h as i32 / 2),
            (FONT, 22).into_font().color(&BLACK.mix(0.6)),
        ))?;
    }
    Ok(())
}

fn draw_figure<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    figure: &Figure,
    runs: &[Run],
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    root.fill(&WHITE)?;
    let areas = root.split_evenly((1, figure.panels.len()));
    for (area, panel) in areas.iter().zip(&figure.panels) {
        draw_panel(area, panel, runs)?;
    }
    root.present()
}

/// Draws `figure` into `out/<stem>.png` and `out/<stem>.svg`.
fn write_figure(figure: &Figure, runs: &[Run], out: &Path) -> Result<[PathBuf; 2], PlotError> {
    let (w, h) = FIGURE_SIZE;
    let png_path = out.join(format!("{}.png", figure.stem));
    let svg_path = out.join(format!("{}.svg", figure.stem));

    let mut pixels = vec![255u8; w as usize * h as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut pixels, (w, h)).into_drawing_area();
        draw_figure(&root, figure, runs).map_err(|e| PlotError::Draw {
            path: png_path.clone(),
            message: e.to_string(),
        })?;
    }
    encode_rgb_png(&png_path, w, h, &pixels).map_err(|source| PlotError::Encode {
        path: png_path.clone(),
        source,
    })?;

    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (w, h)).into_drawing_area();
        draw_figure(&root, figure, runs).map_err(|e| PlotError::Draw {
            path: svg_path.clone(),
            message: e.to_string(),
        })?;
    }
    fs::write(&svg_path, svg).map_err(|source| PlotError::Io {
        path: svg_path.clone(),
        source,
    })?;
    Ok([png_path, svg_path])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::png::decode_rgb_png;
    use std::fmt::Write as _;
    use std::sync::atomic::{AtomicUsize, Ordering};

    /// A fresh, empty folder under the system temp dir.
    fn temp_dir(name: &str) -> PathBuf {
        static COUNTER: AtomicUsize = AtomicUsize::new(0);
        let dir = std::env::temp_dir().join(format!(
            "cellagg-plot-{}-{}-{name}",
            std::process::id(),
            COUNTER.fetch_add(1, Ordering::Relaxed)
        ));
        let _ = fs::remove_dir_all(&dir);
        fs::create_dir_all(&dir).unwrap();
        dir
    }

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
        s.push_str(&OBSERVABLES[1..].join(","));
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
        for name in OBSERVABLES {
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
        ("fractal_dimension", "D (from Rg ~ n^(1/D))"),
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
            assert_eq!((w, h), FIGURE_SIZE, "{stem}.png");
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
        let root = temp_dir("ensemble");
        let dir = root.join("rho0.05");
        fs::create_dir_all(&dir).unwrap();
        write_ensemble(&dir, 1.0, None);
        write_theory(&dir, 1.0);
        let out = root.join("figures");
        let written = plot_dirs(std::slice::from_ref(&dir), &out, None).unwrap();
        check_outputs(&out, &written, &["rho0.05"]);
        let svg = fs::read_to_string(out.join("clusters.svg")).unwrap();
        assert!(svg.contains("theory (M10 fit)"));
        let (_, _, pixels) = decode_rgb_png(&out.join("clusters.png"));
        let line = count_colour(&pixels, rgb(series_colour(0)), 0);
        let band = count_colour(&pixels, band_rgb(series_colour(0)), 3);
        assert!(line > 500, "{line} line pixels");
        assert!(band > 2000, "{band} band pixels");
        let _ = fs::remove_dir_all(&root);
    }

    #[test]
    fn timeseries_dir_gives_lines_without_bands() {
        let root = temp_dir("timeseries");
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
        let _ = fs::remove_dir_all(&root);
    }

    #[test]
    fn two_dirs_overlay_with_colours_and_labels() {
        let root = temp_dir("overlay");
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
        let _ = fs::remove_dir_all(&root);
    }

    #[test]
    fn missing_column_names_file_and_column() {
        let root = temp_dir("missing");
        write_ensemble(&root, 1.0, Some("bonds_se"));
        let err = plot_dirs(std::slice::from_ref(&root), &root.join("out"), None).unwrap_err();
        match &err {
            PlotError::MissingColumn { path, column } => {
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
        let _ = fs::remove_dir_all(&root);
    }

    #[test]
    fn bad_inputs_are_errors() {
        let root = temp_dir("bad");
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
        assert!(matches!(&err, PlotError::MissingColumn { column, .. } if column == "t"));
        write_timeseries(&root, 1.0);
        let text = fs::read_to_string(root.join("timeseries.csv")).unwrap();
        fs::write(
            root.join("timeseries.csv"),
            text.replacen("\n1,", "\nabc,", 1),
        )
        .unwrap();
        match plot_dirs(one, &root, None).unwrap_err() {
            PlotError::Parse {
                line,
                column,
                value,
                ..
            } => assert_eq!((line, column.as_str(), value.as_str()), (3, "t", "abc")),
            other => panic!("unexpected error {other}"),
        }
        let _ = fs::remove_dir_all(&root);
    }

    #[test]
    fn theory_csv_is_optional_per_file_and_column() {
        let root = temp_dir("theory");
        assert_eq!(load_theory(&root).unwrap(), None);
        fs::write(root.join("theory.csv"), "t,clusters\n0,500\n10,\n100,30\n").unwrap();
        let theory = load_theory(&root).unwrap().unwrap();
        assert_eq!(theory.clusters, Some(vec![(0.0, 500.0), (100.0, 30.0)]));
        assert_eq!(theory.area_perimeter, None);
        assert_eq!(theory.area_gyration, None);
        fs::write(root.join("theory.csv"), "t,clusters\n0,x\n").unwrap();
        assert!(matches!(load_theory(&root), Err(PlotError::Parse { .. })));
        let _ = fs::remove_dir_all(&root);
    }

    #[test]
    fn missing_values_break_lines_and_t0_is_dropped() {
        let t = [
            Some(0.0),
            Some(1.0),
            Some(2.0),
            Some(3.0),
            Some(4.0),
            None,
            Some(6.0),
        ];
        let y = [
            Some(9.0),
            Some(1.0),
            None,
            Some(3.0),
            Some(4.0),
            Some(5.0),
            Some(6.0),
        ];
        assert_eq!(
            segments(&t, &y),
            vec![
                vec![(1.0, 1.0)],
                vec![(3.0, 3.0), (4.0, 4.0)],
                vec![(6.0, 6.0)]
            ]
        );
        let se = [
            Some(1.0),
            Some(0.5),
            Some(0.5),
            None,
            Some(1.0),
            Some(1.0),
            Some(1.0),
        ];
        assert_eq!(
            band_segments(&t, &y, &se),
            vec![
                vec![(1.0, 0.5, 1.5)],
                vec![(4.0, 3.0, 5.0)],
                vec![(6.0, 5.0, 7.0)]
            ]
        );
        assert_eq!(parse_cell("NaN"), Some(None));
        assert_eq!(parse_cell(""), Some(None));
        assert_eq!(parse_cell("inf"), Some(None));
        assert_eq!(parse_cell("2.5"), Some(Some(2.5)));
        assert_eq!(parse_cell("two"), None);
    }

    #[test]
    fn tick_labels_are_short() {
        assert_eq!(format_tick(0.0), "0");
        assert_eq!(format_tick(1000.0), "1000");
        assert_eq!(format_tick(1.65), "1.65");
        assert_eq!(format_tick(1e5), "1e5");
        assert_eq!(format_tick(-2.5), "-2.5");
    }
}
