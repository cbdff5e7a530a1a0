//! The files of the M10 fits ([`crate::analysis`]): their input, an output
//! folder's `ensemble.csv` (preferred) or `timeseries.csv` ([`fit_dir`]) or
//! a scan's merged `scan.csv` ([`fit_scan`]), and their outputs `fit.json`
//! ([`write_fit_json`]) and `theory.csv` ([`write_theory_csv`], read back
//! for the figures by [`load_theory`] and [`load_theory_points`]).
//!
//! Formats:
//! - Input columns: `t`, `clusters_mean`, `area_perimeter_mean`,
//!   `area_gyration_mean` of `ensemble.csv` or `scan.csv` (whose axis
//!   columns come before `t`), or `t`, `clusters`, `area_perimeter`,
//!   `area_gyration` of `timeseries.csv`; others are ignored; cells follow
//!   the NaN rule of [`crate::io::table`].
//! - `fit.json` of a folder: the [`FitReport`], pretty JSON, with a final
//!   newline; of a scan: a [`ScanFits`] (one report per grid point, and the
//!   joint fits across the axis `--by`).
//! - `theory.csv`: a scan's axis columns first, then `t` and the curves of
//!   [`crate::analysis::report::TheoryGrid`] (`clusters` (Eq. 3, empty past
//!   its fit window), `clusters_plateau`, `area_perimeter`,
//!   `area_perimeter_eq3`, `area_gyration`, `area_gyration_eq3`), an empty
//!   cell where a curve is undefined.
//!
//! Cost: reading is linear in the file; the fits cost what
//! [`crate::analysis`] says.

use std::io;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::analysis::area_fit::{AreaFitError, CurveError, Forcing, Rate};
use crate::analysis::joint::{JointFit, JointSeries, Slope, fit_joint, log_slope};
use crate::analysis::k_fit::KFitError;
use crate::analysis::report::{FitOptions, FitReport, Named, TheoryGrid, theory_curves};
use crate::io::table::{Num, Table, TableError, write_csv};
use crate::observe::series::Column;

/// The columns fitted, as named in `timeseries.csv`.
const FITTED: [Column; 3] = [
    Column::Clusters,
    Column::AreaPerimeter,
    Column::AreaGyration,
];

/// Why the fits of a folder could not be made or stored.
#[derive(Debug, thiserror::Error)]
pub enum FitFileError {
    /// The folder does not exist.
    #[error("{}: not a folder", dir.display())]
    NoFolder {
        /// The path given.
        dir: PathBuf,
    },
    /// Neither `ensemble.csv` nor `timeseries.csv` (nor `scan.csv`) exists
    /// in the folder.
    #[error("{}: no input to fit (neither ensemble.csv nor timeseries.csv nor scan.csv exists)", dir.display())]
    NoInput {
        /// The folder searched.
        dir: PathBuf,
    },
    /// The input could not be read, or lacks a column.
    #[error(transparent)]
    Table(#[from] TableError),
    /// A column that the fits need holds a non-finite value where one is
    /// required (the `t` column, or N at t = 0).
    #[error("{}: column `{column}` has no finite value at row {row} (required)", path.display())]
    MissingValue {
        /// The file.
        path: PathBuf,
        /// Column name.
        column: String,
        /// Data row, 0-based (the header excluded).
        row: usize,
    },
    /// A scan axis asked for that the scan does not have.
    #[error("{}: the scan has no axis `{axis}` (its axes: {axes})", path.display())]
    UnknownAxis {
        /// The merged table.
        path: PathBuf,
        /// The axis asked for.
        axis: String,
        /// The scan's axes.
        axes: String,
    },
    /// The K fit failed (the other fits' failures are recorded in the
    /// report).
    #[error("{data}: {error}")]
    KFit {
        /// The data fitted.
        data: String,
        /// Why.
        error: KFitError,
    },
    /// A joint fit failed.
    #[error("joint fit of {at}: {error}")]
    Joint {
        /// The grid points fitted together.
        at: String,
        /// Why.
        error: AreaFitError,
    },
    /// A fitted curve could not be sampled for `theory.csv`.
    #[error(transparent)]
    Curve(#[from] CurveError),
    /// A file could not be written.
    #[error("{}: {error}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        error: io::Error,
    },
}

impl FitFileError {
    /// Whether the error lies in what the user pointed at (a missing folder,
    /// no input, an unknown axis): exit code 2.
    pub fn is_usage(&self) -> bool {
        matches!(
            self,
            FitFileError::NoFolder { .. }
                | FitFileError::NoInput { .. }
                | FitFileError::UnknownAxis { .. }
        )
    }
}

/// One series read for fitting: times, N(t) and the area columns.
struct Series {
    source: String,
    t: Vec<f64>,
    names: [String; 3],
    values: [Vec<f64>; 3],
}

impl Series {
    /// The series of `rows` of `table`, columns named with `suffix`
    /// (`_mean` or nothing), checked: every t finite, N finite at t = 0.
    fn read(
        table: &Table,
        rows: &[usize],
        suffix: &str,
        source: String,
    ) -> Result<Series, FitFileError> {
        let names = FITTED.map(|c| format!("{}{suffix}", c.name()));
        let pick = |v: &[f64]| rows.iter().map(|&r| v[r]).collect::<Vec<f64>>();
        let t = pick(table.column("t")?);
        let mut values = [Vec::new(), Vec::new(), Vec::new()];
        for (v, name) in values.iter_mut().zip(&names) {
            *v = pick(table.column(name)?);
        }
        let missing = |column: &str, row| FitFileError::MissingValue {
            path: table.path().to_path_buf(),
            column: column.to_string(),
            row,
        };
        if t.is_empty() {
            return Err(missing("t", 0));
        }
        if let Some(i) = t.iter().position(|v| !v.is_finite()) {
            return Err(missing("t", rows[i]));
        }
        if values[0].first().is_some_and(|v| v.is_nan()) {
            return Err(missing(&names[0], rows[0]));
        }
        Ok(Series {
            source,
            t,
            names,
            values,
        })
    }

    /// The fits of the series.
    fn fit(&self, opts: &FitOptions) -> Result<Fitted, FitFileError> {
        let named = |i: usize| Named {
            name: &self.names[i],
            values: &self.values[i],
        };
        let report = FitReport::fit(
            &self.source,
            &self.t,
            named(0),
            &[("area_perimeter", named(1)), ("area_gyration", named(2))],
            opts,
        )
        .map_err(|error| FitFileError::KFit {
            data: self.source.clone(),
            error,
        })?;
        Ok(Fitted {
            report,
            t: self.t.clone(),
            n: self.values[0].clone(),
            area_perimeter: self.values[1].clone(),
        })
    }
}

/// A report with the data its theory curves need.
#[derive(Debug, Clone, PartialEq)]
pub struct Fitted {
    /// The fits.
    pub report: FitReport,
    /// The sample times fitted.
    pub t: Vec<f64>,
    /// N(t) fitted (the simulated N of the area fits).
    pub n: Vec<f64>,
    /// The A_P series fitted.
    pub area_perimeter: Vec<f64>,
}

impl Fitted {
    /// The fitted curves ([`theory_curves`]).
    pub fn theory(&self) -> Result<TheoryGrid, CurveError> {
        theory_curves(&self.report, &self.t, &self.n)
    }
}

/// Fits an output folder: reads `dir/ensemble.csv` when present, else
/// `dir/timeseries.csv` (columns in the module docs), and runs
/// [`FitReport::fit`] with `opts`. Errors in reading, in the `t` column or in
/// the K fit are returned; the other fits' failures are recorded.
pub fn fit_dir(dir: &Path, opts: &FitOptions) -> Result<Fitted, FitFileError> {
    if !dir.is_dir() {
        return Err(FitFileError::NoFolder {
            dir: dir.to_path_buf(),
        });
    }
    let ensemble = dir.join("ensemble.csv");
    let timeseries = dir.join("timeseries.csv");
    let (path, suffix) = if ensemble.is_file() {
        (ensemble, "_mean")
    } else if timeseries.is_file() {
        (timeseries, "")
    } else {
        return Err(FitFileError::NoInput {
            dir: dir.to_path_buf(),
        });
    };
    let table = Table::read(&path)?;
    let rows: Vec<usize> = (0..table.rows()).collect();
    Series::read(&table, &rows, suffix, path.display().to_string())?.fit(opts)
}

/// The fits of one grid point of a scan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PointFit {
    /// Its axis values, in axis order.
    pub at: Vec<(String, f64)>,
    /// Its fits.
    pub fit: FitReport,
}

/// A joint fit across the values of one axis, the other axes fixed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JointAcross {
    /// The axis whose values are fitted together.
    pub by: String,
    /// The other axes' values.
    pub at: Vec<(String, f64)>,
    /// The values of `by`, one per member of each fit.
    pub values: Vec<f64>,
    /// Eq. 4 for A_P with the simulated N(t), one rate shared.
    pub area_perimeter: JointFit,
    /// The slope of ln tau_c against ln `by` (for `by` = beta, the paper's
    /// "beta plays the role of 1/tau_c" is a slope of -1).
    pub slope: Option<Slope>,
}

/// The contents of a scan's `fit.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ScanFits {
    /// The merged table fitted.
    pub source: String,
    /// The axes.
    pub axes: Vec<String>,
    /// One report per grid point.
    pub points: Vec<PointFit>,
    /// Joint fits across `--by`.
    pub joint: Vec<JointAcross>,
}

/// Fits every grid point of `dir/scan.csv` (and, with `by`, one joint fit
/// across that axis for every combination of the other axes); returns the
/// fits with each point's data.
pub fn fit_scan(
    dir: &Path,
    opts: &FitOptions,
    by: Option<&str>,
) -> Result<(ScanFits, Vec<Fitted>), FitFileError> {
    let path = dir.join("scan.csv");
    let table = Table::read(&path)?;
    let axes = table.columns_before("t")?.to_vec();
    let by_index =
        match by {
            Some(axis) => Some(axes.iter().position(|a| a == axis).ok_or_else(|| {
                FitFileError::UnknownAxis {
                    path: path.clone(),
                    axis: axis.to_owned(),
                    axes: axes.join(", "),
                }
            })?),
            None => None,
        };
    let groups = table.groups(&axes)?;
    let label = |at: &[f64]| {
        axes.iter()
            .zip(at)
            .map(|(a, v)| format!("{a} = {v}"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let mut points = Vec::new();
    let mut fitted = Vec::new();
    for (at, rows) in &groups {
        let source = format!("{} ({})", path.display(), label(at));
        let f = Series::read(&table, rows, "_mean", source)?.fit(opts)?;
        points.push(PointFit {
            at: axes.iter().cloned().zip(at.iter().copied()).collect(),
            fit: f.report.clone(),
        });
        fitted.push(f);
    }
    let mut joint = Vec::new();
    if let Some(b) = by_index {
        // The other axes' combinations, in order of first appearance.
        let mut combos: Vec<Vec<f64>> = Vec::new();
        for (at, _) in &groups {
            let other: Vec<f64> = at
                .iter()
                .enumerate()
                .filter(|&(i, _)| i != b)
                .map(|(_, v)| *v)
                .collect();
            if !combos.contains(&other) {
                combos.push(other);
            }
        }
        for combo in combos {
            let mut members: Vec<usize> = (0..groups.len())
                .filter(|&g| {
                    let other: Vec<f64> = groups[g]
                        .0
                        .iter()
                        .enumerate()
                        .filter(|&(i, _)| i != b)
                        .map(|(_, v)| *v)
                        .collect();
                    other == combo
                })
                .collect();
            members.sort_by(|&x, &y| groups[x].0[b].total_cmp(&groups[y].0[b]));
            joint.push(joint_across(&axes, b, &combo, &members, &groups, &fitted)?);
        }
    }
    Ok((
        ScanFits {
            source: path.display().to_string(),
            axes,
            points,
            joint,
        },
        fitted,
    ))
}

/// The joint fit of the grid points `members` (sorted along axis `b`).
fn joint_across(
    axes: &[String],
    b: usize,
    combo: &[f64],
    members: &[usize],
    groups: &[(Vec<f64>, Vec<usize>)],
    fitted: &[Fitted],
) -> Result<JointAcross, FitFileError> {
    let others: Vec<(String, f64)> = axes
        .iter()
        .enumerate()
        .filter(|&(i, _)| i != b)
        .map(|(_, a)| a.clone())
        .zip(combo.iter().copied())
        .collect();
    let at_text = others
        .iter()
        .map(|(a, v)| format!("{a} = {v}"))
        .chain(std::iter::once(format!("{} varying", axes[b])))
        .collect::<Vec<_>>()
        .join(", ");
    let joint_error = |error| FitFileError::Joint {
        at: at_text.clone(),
        error,
    };
    let mut ks: Vec<f64> = members.iter().map(|&m| fitted[m].report.k.k).collect();
    ks.sort_by(f64::total_cmp);
    let k = ks[ks.len() / 2];
    let values: Vec<f64> = members.iter().map(|&m| groups[m].0[b]).collect();
    let series: Vec<JointSeries<'_>> = members
        .iter()
        .map(|&m| {
            let f = &fitted[m];
            Ok(JointSeries {
                name: format!("{} = {}", axes[b], groups[m].0[b]),
                t: &f.t,
                a: &f.area_perimeter,
                forcing: Forcing::sampled(&f.t, &f.n).map_err(|e| joint_error(e.into()))?,
            })
        })
        .collect::<Result<_, FitFileError>>()?;
    let fit = fit_joint(&series, Rate::Free(k)).map_err(joint_error)?;
    let tau: Vec<f64> = fit.members.iter().map(|m| m.tau_c).collect();
    let tau_se: Vec<f64> = fit.members.iter().map(|m| m.tau_c_se).collect();
    Ok(JointAcross {
        by: axes[b].clone(),
        at: others,
        slope: log_slope(&values, &tau, &tau_se),
        values,
        area_perimeter: fit,
    })
}

/// Writes `dir/theory.csv` (format in the module docs): for each `(axis
/// values, grid)`, its rows, the axis columns `axes` first (none for a
/// folder); returns its path.
pub fn write_theory_csv(
    dir: &Path,
    axes: &[String],
    grids: &[(Vec<f64>, TheoryGrid)],
) -> Result<PathBuf, FitFileError> {
    let path = dir.join("theory.csv");
    let names: Vec<String> = grids
        .first()
        .map(|(_, g)| g.columns.iter().map(|(n, _)| n.clone()).collect())
        .unwrap_or_else(|| vec!["clusters".to_owned()]);
    let header: Vec<String> = axes
        .iter()
        .cloned()
        .chain(std::iter::once("t".to_owned()))
        .chain(names.iter().cloned())
        .collect();
    let finite = |v: f64| v.is_finite().then_some(Num(v));
    let rows = grids.iter().flat_map(|(at, grid)| {
        grid.t.iter().enumerate().map(move |(i, &t)| {
            let mut row: Vec<Option<Num>> = at.iter().map(|&v| Some(Num(v))).collect();
            row.push(Some(Num(t)));
            row.extend(grid.columns.iter().map(|(_, v)| finite(v[i])));
            row
        })
    });
    write_csv(&path, header, rows).map_err(|error| FitFileError::Write {
        path: path.clone(),
        error,
    })?;
    Ok(path)
}

/// Writes `value` (a [`FitReport`] or [`ScanFits`]) to `dir/fit.json`
/// (pretty JSON and a newline) and returns that path.
pub fn write_fit_json<T: Serialize>(dir: &Path, value: &T) -> Result<PathBuf, FitFileError> {
    let path = dir.join("fit.json");
    let mut text = serde_json::to_string_pretty(value).expect("a fit report serialises (no maps)");
    text.push('\n');
    std::fs::write(&path, text).map_err(|error| FitFileError::Write {
        path: path.clone(),
        error,
    })?;
    Ok(path)
}

/// Theory curves (docs/model.md M10) to overlay on the figures, as (t in
/// sweeps, value) points, one per curve column of `theory.csv`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TheoryCurves {
    curves: Vec<(String, Vec<(f64, f64)>)>,
}

impl TheoryCurves {
    /// The curve `name` (a column of `theory.csv`), if there is one with a
    /// finite point.
    pub fn get(&self, name: &str) -> Option<&[(f64, f64)]> {
        self.curves
            .iter()
            .find(|(c, points)| c == name && !points.is_empty())
            .map(|(_, points)| points.as_slice())
    }

    /// The curves of `rows` of `table`, every column after `t`.
    fn of(table: &Table, rows: &[usize]) -> Result<TheoryCurves, TableError> {
        let t = table.column("t")?;
        let at = table.columns_before("t")?.len();
        let curves = table.headers()[at + 1..]
            .iter()
            .map(|name| {
                let y = table.column(name)?;
                let points = rows
                    .iter()
                    .map(|&r| (t[r], y[r]))
                    .filter(|(t, y)| t.is_finite() && y.is_finite())
                    .collect();
                Ok((name.clone(), points))
            })
            .collect::<Result<_, TableError>>()?;
        Ok(TheoryCurves { curves })
    }
}

/// Reads `dir/theory.csv` of a folder: column `t` and any curves after it
/// (points whose t or value is not finite, e.g. an empty cell, are
/// skipped).
///
/// Returns `Ok(None)` when the file does not exist, and an error when it
/// exists but is malformed (so that a broken fit is not silently left out).
pub fn load_theory(dir: &Path) -> Result<Option<TheoryCurves>, TableError> {
    let path = dir.join("theory.csv");
    if !path.is_file() {
        return Ok(None);
    }
    let table = Table::read(&path)?;
    let rows: Vec<usize> = (0..table.rows()).collect();
    Ok(Some(TheoryCurves::of(&table, &rows)?))
}

/// Reads a scan's `dir/theory.csv`, whose columns before `t` are `axes`:
/// the curves of each grid point, with its axis values. Empty when the file
/// does not exist or its axes differ.
pub fn load_theory_points(
    dir: &Path,
    axes: &[String],
) -> Result<Vec<(Vec<f64>, TheoryCurves)>, TableError> {
    let path = dir.join("theory.csv");
    if !path.is_file() {
        return Ok(Vec::new());
    }
    let table = Table::read(&path)?;
    if table.columns_before("t")? != axes {
        return Ok(Vec::new());
    }
    table
        .groups(axes)?
        .into_iter()
        .map(|(at, rows)| Ok((at, TheoryCurves::of(&table, &rows)?)))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::report::{Outcome, THEORY_POINTS_PER_DECADE};
    use crate::analysis::series::{SeriesError, WindowSource};
    use crate::analysis::synthetic::{Synthetic, synthetic};
    use std::fs;

    fn cell(v: f64) -> String {
        if v.is_nan() {
            String::new()
        } else {
            v.to_string()
        }
    }

    fn timeseries_text(s: &Synthetic) -> String {
        let mut text = String::from("t,clusters,largest,area_perimeter,area_gyration,spanning\n");
        for i in 0..s.t.len() {
            // NaN written both as an empty cell and as `NaN`.
            let ag = if s.ag[i].is_nan() {
                "NaN".to_string()
            } else {
                cell(s.ag[i])
            };
            text.push_str(&format!(
                "{},{},7,{},{},0\n",
                s.t[i],
                s.n[i],
                cell(s.ap[i]),
                ag
            ));
        }
        text
    }

    #[test]
    fn fit_dir_round_trips() {
        let s = synthetic(4);
        let root = tempfile::tempdir().unwrap();
        let dir = root.path();
        fs::write(dir.join("timeseries.csv"), timeseries_text(&s)).unwrap();
        let opts = FitOptions::default();
        let fitted = fit_dir(dir, &opts).unwrap();
        assert_eq!(fitted.t, s.t);
        let report = &fitted.report;
        assert!(report.source.ends_with("timeseries.csv"));
        // The file holds the series exactly: the report is that of the
        // series in memory.
        let named = |name, values| Named { name, values };
        let direct = FitReport::fit(
            &report.source,
            &s.t,
            named("clusters", &s.n),
            &[
                ("area_perimeter", named("area_perimeter", &s.ap)),
                ("area_gyration", named("area_gyration", &s.ag)),
            ],
            &opts,
        )
        .unwrap();
        let json = |r: &FitReport| serde_json::to_string(r).unwrap();
        // NaN (an error not computed) is not equal to itself: compare the JSON.
        assert_eq!(json(report), json(&direct));
        assert!(report.area("area_gyration").is_some());

        let path = write_fit_json(dir, report).unwrap();
        let text = fs::read_to_string(&path).unwrap();
        assert!(text.ends_with("}\n"));
        let back: FitReport = serde_json::from_str(&text).unwrap();
        assert_eq!(json(&back), json(report));

        // A given K window is used and reported.
        let given = FitOptions {
            k_window: Some((0.0, 100.0)),
            ..opts
        };
        let fitted = fit_dir(dir, &given).unwrap();
        assert_eq!(fitted.report.k.data.window, (0.0, 100.0));
        assert_eq!(fitted.report.k.data.window_source, WindowSource::Given);
        let bad = FitOptions {
            k_window: Some((1.0, 0.0)),
            ..opts
        };
        assert!(matches!(
            fit_dir(dir, &bad),
            Err(FitFileError::KFit {
                error: KFitError::Series(SeriesError::BadWindow { .. }),
                ..
            })
        ));

        // ensemble.csv wins over timeseries.csv; a missing column is named.
        fs::write(
            dir.join("ensemble.csv"),
            "t,clusters_mean,clusters_se,area_perimeter_mean\n0,10,0,\n1,9,0.1,\n",
        )
        .unwrap();
        let err = fit_dir(dir, &opts).unwrap_err();
        match &err {
            FitFileError::Table(TableError::MissingColumn { path, column }) => {
                assert!(path.ends_with("ensemble.csv"));
                assert_eq!(column, "area_gyration_mean");
            }
            other => panic!("unexpected error {other:?}"),
        }
        assert!(err.to_string().contains("area_gyration_mean"));

        // An ensemble where no aggregate formed: K fitted, areas recorded as failed.
        let mut text = String::from(
            "t,clusters_mean,clusters_se,area_perimeter_mean,area_perimeter_se,area_gyration_mean,area_gyration_se,replicas\n",
        );
        for i in 0..s.t.len() {
            text.push_str(&format!("{},{},1,NaN,NaN,,,4\n", s.t[i], s.n[i]));
        }
        fs::write(dir.join("ensemble.csv"), text).unwrap();
        let fitted = fit_dir(dir, &opts).unwrap();
        assert_eq!(fitted.report.clusters_column, "clusters_mean");
        assert!(matches!(fitted.report.areas[0].fit, Outcome::Failed { .. }));
        assert!(fitted.report.summary().contains("not fitted"));

        // Required values: every t, and N at t = 0.
        fs::write(
            dir.join("ensemble.csv"),
            "t,clusters_mean,area_perimeter_mean,area_gyration_mean\n0,,1,1\n1,5,1,1\n",
        )
        .unwrap();
        assert!(matches!(
            fit_dir(dir, &opts),
            Err(FitFileError::MissingValue { row: 0, ref column, .. }) if column == "clusters_mean"
        ));
        fs::write(
            dir.join("ensemble.csv"),
            "t,clusters_mean,area_perimeter_mean,area_gyration_mean\n0,9,1,1\nNaN,5,1,1\n",
        )
        .unwrap();
        assert!(matches!(
            fit_dir(dir, &opts),
            Err(FitFileError::MissingValue { row: 1, ref column, .. }) if column == "t"
        ));

        // A cell that is not a number.
        fs::write(
            dir.join("ensemble.csv"),
            "t,clusters_mean,area_perimeter_mean,area_gyration_mean\n0,x,1,1\n",
        )
        .unwrap();
        assert!(matches!(
            fit_dir(dir, &opts),
            Err(FitFileError::Table(TableError::Parse { line: 2, .. }))
        ));
        fs::remove_file(dir.join("ensemble.csv")).unwrap();
        fs::remove_file(dir.join("timeseries.csv")).unwrap();
        let err = fit_dir(dir, &opts).unwrap_err();
        assert!(matches!(err, FitFileError::NoInput { .. }) && err.is_usage());
        let err = fit_dir(&dir.join("none"), &opts).unwrap_err();
        assert!(matches!(err, FitFileError::NoFolder { .. }) && err.is_usage());
    }

    #[test]
    fn theory_csv_follows_the_fits_and_is_read_back() {
        let s = synthetic(5);
        let root = tempfile::tempdir().unwrap();
        let dir = root.path();
        fs::write(dir.join("timeseries.csv"), timeseries_text(&s)).unwrap();
        let fitted = fit_dir(dir, &FitOptions::default()).unwrap();
        let grid = fitted.theory().unwrap();
        let path = write_theory_csv(dir, &[], &[(Vec::new(), grid.clone())]).unwrap();
        let table = Table::read(&path).unwrap();
        assert_eq!(
            table.headers(),
            [
                "t",
                "clusters",
                "clusters_plateau",
                "area_perimeter",
                "area_perimeter_eq3",
                "area_gyration",
                "area_gyration_eq3"
            ]
        );
        let t = table.column("t").unwrap();
        // From the first positive sample (t = 1) to the last (4000), 40 per decade.
        assert_eq!(t[0], 1.0);
        assert_eq!(*t.last().unwrap(), 4000.0);
        let decades = 4000f64.log10();
        assert_eq!(
            t.len(),
            (decades * THEORY_POINTS_PER_DECADE as f64).ceil() as usize + 1
        );
        // The file holds the curves exactly.
        let same = |a: f64, b: f64| a == b || (a.is_nan() && b.is_nan());
        for (name, values) in &grid.columns {
            let read = table.column(name).unwrap();
            assert!(read.iter().zip(values).all(|(a, b)| same(*a, *b)), "{name}");
        }
        // The plot reads it back, without the undefined points: Eq. 3 stops
        // at its window.
        let theory = load_theory(dir).unwrap().unwrap();
        let eq3 = theory.get("clusters").unwrap();
        assert!(eq3.len() < t.len() && eq3.last().unwrap().0 <= fitted.report.k.data.window.1);
        assert_eq!(theory.get("clusters_plateau").unwrap().len(), t.len());
        assert!(theory.get("area_perimeter").unwrap().len() < t.len());
        assert_eq!(theory.get("bonds"), None);
    }

    #[test]
    fn scans_are_fitted_point_by_point_and_jointly() {
        // Two betas of one synthetic series each (areas scaled apart).
        let root = tempfile::tempdir().unwrap();
        let dir = root.path();
        let mut text = String::from(
            "beta,n0,t,clusters_mean,clusters_se,clusters_n,area_perimeter_mean,area_gyration_mean\n",
        );
        for (beta, seed) in [(0.005, 6), (0.05, 7)] {
            let s = synthetic(seed);
            for i in 0..s.t.len() {
                text.push_str(&format!(
                    "{beta},2000,{},{},1,8,{},{}\n",
                    s.t[i],
                    s.n[i],
                    cell(s.ap[i]),
                    cell(s.ag[i])
                ));
            }
        }
        fs::write(dir.join("scan.csv"), text).unwrap();
        let (fits, fitted) = fit_scan(dir, &FitOptions::default(), Some("beta")).unwrap();
        assert_eq!(fits.axes, ["beta", "n0"]);
        assert_eq!(fits.points.len(), 2);
        assert_eq!(
            fits.points[1].at,
            [("beta".to_owned(), 0.05), ("n0".to_owned(), 2000.0)]
        );
        assert_eq!(fits.joint.len(), 1);
        let joint = &fits.joint[0];
        assert_eq!(joint.values, [0.005, 0.05]);
        assert_eq!(joint.at, [("n0".to_owned(), 2000.0)]);
        assert_eq!(joint.area_perimeter.members.len(), 2);
        assert!(joint.slope.is_some());
        let grids: Vec<(Vec<f64>, TheoryGrid)> = fitted
            .iter()
            .zip(&fits.points)
            .map(|(f, p)| (p.at.iter().map(|a| a.1).collect(), f.theory().unwrap()))
            .collect();
        write_theory_csv(dir, &fits.axes, &grids).unwrap();
        let back = load_theory_points(dir, &fits.axes).unwrap();
        assert_eq!(back.len(), 2);
        assert_eq!(back[0].0, [0.005, 2000.0]);
        assert!(back[1].1.get("clusters_plateau").is_some());
        // Other axes: no curves; an unknown axis is named.
        assert!(
            load_theory_points(dir, &["n0".to_owned()])
                .unwrap()
                .is_empty()
        );
        let err = fit_scan(dir, &FitOptions::default(), Some("mu")).unwrap_err();
        assert!(
            err.to_string()
                .contains("no axis `mu` (its axes: beta, n0)"),
            "{err}"
        );
    }

    #[test]
    fn theory_csv_is_optional_per_file_and_column() {
        let root = tempfile::tempdir().unwrap();
        let dir = root.path();
        assert_eq!(load_theory(dir).unwrap(), None);
        fs::write(dir.join("theory.csv"), "t,clusters\n0,500\n10,\n100,30\n").unwrap();
        let theory = load_theory(dir).unwrap().unwrap();
        assert_eq!(
            theory.get("clusters"),
            Some(&[(0.0, 500.0), (100.0, 30.0)][..])
        );
        assert_eq!(theory.get("area_perimeter"), None);
        fs::write(dir.join("theory.csv"), "t,clusters\n0,x\n").unwrap();
        assert!(matches!(load_theory(dir), Err(TableError::Parse { .. })));
    }
}
