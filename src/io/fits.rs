//! The files of the M10 fits ([`crate::analysis`]): their input, an output
//! folder's `ensemble.csv` (preferred) or `timeseries.csv` ([`fit_dir`]),
//! and their outputs `fit.json` ([`write_fit_json`]) and `theory.csv`
//! ([`write_theory_csv`], read back for the figures by [`load_theory`]).
//!
//! Formats:
//! - Input columns: `t`, `clusters_mean`, `area_perimeter_mean`,
//!   `area_gyration_mean` of `ensemble.csv`, or `t`, `clusters`,
//!   `area_perimeter`, `area_gyration` of `timeseries.csv`; others are
//!   ignored; cells follow the NaN rule of [`crate::io::table`].
//! - `fit.json`: the [`FitReport`], pretty JSON, with a final newline.
//! - `theory.csv`: `t,clusters,area_perimeter,area_gyration` (the curves
//!   are named as the `timeseries.csv` columns they model), the rows of
//!   [`theory_curves`], an empty cell where a curve is undefined.
//!
//! Cost: reading is linear in the file; the fits cost what
//! [`crate::analysis`] says.

use std::io;
use std::path::{Path, PathBuf};

use crate::analysis::area_fit::CurveError;
use crate::analysis::k_fit::KFitError;
use crate::analysis::report::{FitReport, Named, theory_curves};
use crate::io::table::{Num, Table, TableError, write_csv};
use crate::observe::series::Column;

/// The curves of `theory.csv` after `t`, in file order.
const THEORY_COLUMNS: [Column; 3] = [
    Column::Clusters,
    Column::AreaPerimeter,
    Column::AreaGyration,
];

/// Why the fits of a folder could not be made or stored.
#[derive(Debug, thiserror::Error)]
pub enum FitFileError {
    /// Neither `ensemble.csv` nor `timeseries.csv` exists in the folder.
    #[error("{}: no input to fit (neither ensemble.csv nor timeseries.csv exists)", dir.display())]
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
    /// The K fit failed (the area fits' failures are recorded in the report).
    #[error(transparent)]
    KFit(#[from] KFitError),
    /// A fitted curve could not be sampled for `theory.csv`.
    #[error(transparent)]
    Curve(#[from] CurveError),
    /// A file could not be written.
    #[error("{}: {source}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: io::Error,
    },
}

/// Fits an output folder: reads `dir/ensemble.csv` when present, else
/// `dir/timeseries.csv` (columns in the module docs), and runs
/// [`FitReport::fit`] with the K fit's window `k_window` (`None`: the
/// default). Returns the report and the sample times of the file fitted.
/// Errors in reading, in the `t` column or in the K fit are returned; an area
/// fit that cannot run is recorded in the report.
pub fn fit_dir(
    dir: &Path,
    k_window: Option<(f64, f64)>,
) -> Result<(FitReport, Vec<f64>), FitFileError> {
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
    let [clusters, area_perimeter, area_gyration] =
        THEORY_COLUMNS.map(|c| format!("{}{suffix}", c.name()));
    let t = table.column("t")?;
    let n = named(&table, &clusters)?;
    let ap = named(&table, &area_perimeter)?;
    let ag = named(&table, &area_gyration)?;
    let missing = |column: &str, row| FitFileError::MissingValue {
        path: path.clone(),
        column: column.to_string(),
        row,
    };
    if t.is_empty() {
        return Err(missing("t", 0));
    }
    if let Some(row) = t.iter().position(|v| !v.is_finite()) {
        return Err(missing("t", row));
    }
    if n.values.first().is_some_and(|v| v.is_nan()) {
        return Err(missing(&clusters, 0));
    }
    let source = path.display().to_string();
    let report = FitReport::fit(&source, t, n, ap, ag, k_window)?;
    Ok((report, t.to_vec()))
}

/// The column `name` of `table`, named.
fn named<'a>(table: &'a Table, name: &'a str) -> Result<Named<'a>, TableError> {
    Ok(Named {
        name,
        values: table.column(name)?,
    })
}

/// Writes `dir/theory.csv` (format in the module docs) from
/// [`theory_curves`] over the sample times `times` of the data fitted, and
/// returns its path.
pub fn write_theory_csv(
    dir: &Path,
    report: &FitReport,
    times: &[f64],
) -> Result<PathBuf, FitFileError> {
    let path = dir.join("theory.csv");
    let finite = |v: f64| v.is_finite().then_some(Num(v));
    let rows = theory_curves(report, times)?
        .into_iter()
        .map(|p| [p.t, p.clusters, p.area_perimeter, p.area_gyration].map(finite));
    let header = std::iter::once("t").chain(THEORY_COLUMNS.map(Column::name));
    write_csv(&path, header, rows).map_err(|source| FitFileError::Write {
        path: path.clone(),
        source,
    })?;
    Ok(path)
}

/// Writes `report` to `dir/fit.json` (pretty JSON and a newline) and returns
/// that path.
pub fn write_fit_json(dir: &Path, report: &FitReport) -> Result<PathBuf, FitFileError> {
    let path = dir.join("fit.json");
    let mut text = serde_json::to_string_pretty(report).expect("a fit report serialises (no maps)");
    text.push('\n');
    std::fs::write(&path, text).map_err(|source| FitFileError::Write {
        path: path.clone(),
        source,
    })?;
    Ok(path)
}

/// Theory curves (docs/model.md M10) to overlay on the figures, as (t in sweeps,
/// value) points, one per column of `theory.csv` present.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TheoryCurves {
    curves: Vec<(Column, Vec<(f64, f64)>)>,
}

impl TheoryCurves {
    /// The curve of `column`, if `theory.csv` has one.
    pub fn get(&self, column: Column) -> Option<&[(f64, f64)]> {
        self.curves
            .iter()
            .find(|(c, _)| *c == column)
            .map(|(_, points)| points.as_slice())
    }
}

/// Reads `dir/theory.csv`: column `t` and any of `clusters`,
/// `area_perimeter`, `area_gyration` (an absent column leaves that curve out; points whose t or value is not
/// finite, e.g. an empty cell, are skipped).
///
/// Returns `Ok(None)` when the file does not exist, and an error when it
/// exists but is malformed (so that a broken fit is not silently left out).
pub fn load_theory(dir: &Path) -> Result<Option<TheoryCurves>, TableError> {
    let path = dir.join("theory.csv");
    if !path.is_file() {
        return Ok(None);
    }
    let table = Table::read(&path)?;
    let t = table.column("t")?;
    let curves = THEORY_COLUMNS
        .iter()
        .filter_map(|&c| {
            let y = table.optional_column(c.name())?;
            let points = t
                .iter()
                .zip(y)
                .filter(|(t, y)| t.is_finite() && y.is_finite())
                .map(|(&t, &y)| (t, y))
                .collect();
            Some((c, points))
        })
        .collect();
    Ok(Some(TheoryCurves { curves }))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::report::{AreaOutcome, THEORY_POINTS_PER_DECADE};
    use crate::analysis::series::{SeriesError, WindowSource};
    use crate::analysis::synthetic::synthetic;
    use std::fs;

    fn cell(v: f64) -> String {
        if v.is_nan() {
            String::new()
        } else {
            v.to_string()
        }
    }

    #[test]
    fn fit_dir_round_trips() {
        let s = synthetic(4);
        let root = tempfile::tempdir().unwrap();
        let dir = root.path();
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
        fs::write(dir.join("timeseries.csv"), text).unwrap();
        let (report, times) = fit_dir(dir, None).unwrap();
        assert_eq!(times, s.t);
        assert!(report.source.ends_with("timeseries.csv"));
        // The file holds the series exactly (NaN as an empty cell or `NaN`):
        // the report is that of the series in memory.
        let named = |name, values| Named { name, values };
        let direct = FitReport::fit(
            &report.source,
            &s.t,
            named("clusters", &s.n),
            named("area_perimeter", &s.ap),
            named("area_gyration", &s.ag),
            None,
        )
        .unwrap();
        assert_eq!(report, direct);
        assert!(matches!(report.area_gyration, AreaOutcome::Fitted(_)));

        let path = write_fit_json(dir, &report).unwrap();
        let text = fs::read_to_string(&path).unwrap();
        assert!(text.ends_with("}\n"));
        let back: FitReport = serde_json::from_str(&text).unwrap();
        assert_eq!(back, report);

        // A given K window is used and reported.
        let (given, _) = fit_dir(dir, Some((0.0, 100.0))).unwrap();
        assert_eq!(given.k.data.window, (0.0, 100.0));
        assert_eq!(given.k.data.window_source, WindowSource::Given);
        assert!(matches!(
            fit_dir(dir, Some((1.0, 0.0))),
            Err(FitFileError::KFit(KFitError::Series(
                SeriesError::BadWindow { .. }
            )))
        ));

        // ensemble.csv wins over timeseries.csv; a missing column is named.
        fs::write(
            dir.join("ensemble.csv"),
            "t,clusters_mean,clusters_se,area_perimeter_mean\n0,10,0,\n1,9,0.1,\n",
        )
        .unwrap();
        let err = fit_dir(dir, None).unwrap_err();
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
        let (report, _) = fit_dir(dir, None).unwrap();
        assert_eq!(report.clusters_column, "clusters_mean");
        assert!(matches!(report.area_perimeter, AreaOutcome::Failed { .. }));
        assert!(report.summary().contains("not fitted"));

        // Required values: every t, and N at t = 0.
        fs::write(
            dir.join("ensemble.csv"),
            "t,clusters_mean,area_perimeter_mean,area_gyration_mean\n0,,1,1\n1,5,1,1\n",
        )
        .unwrap();
        assert!(matches!(
            fit_dir(dir, None),
            Err(FitFileError::MissingValue { row: 0, ref column, .. }) if column == "clusters_mean"
        ));
        fs::write(
            dir.join("ensemble.csv"),
            "t,clusters_mean,area_perimeter_mean,area_gyration_mean\n0,9,1,1\nNaN,5,1,1\n",
        )
        .unwrap();
        assert!(matches!(
            fit_dir(dir, None),
            Err(FitFileError::MissingValue { row: 1, ref column, .. }) if column == "t"
        ));

        // A cell that is not a number.
        fs::write(
            dir.join("ensemble.csv"),
            "t,clusters_mean,area_perimeter_mean,area_gyration_mean\n0,x,1,1\n",
        )
        .unwrap();
        assert!(matches!(
            fit_dir(dir, None),
            Err(FitFileError::Table(TableError::Parse { line: 2, .. }))
        ));
        fs::remove_file(dir.join("ensemble.csv")).unwrap();
        fs::remove_file(dir.join("timeseries.csv")).unwrap();
        assert!(matches!(
            fit_dir(dir, None),
            Err(FitFileError::NoInput { .. })
        ));
    }

    #[test]
    fn theory_csv_follows_the_fits_and_is_read_back() {
        let s = synthetic(5);
        let root = tempfile::tempdir().unwrap();
        let dir = root.path();
        let mut text = String::from("t,clusters,area_perimeter,area_gyration\n");
        for i in 0..s.t.len() {
            text.push_str(&format!(
                "{},{},{},{}\n",
                s.t[i],
                s.n[i],
                cell(s.ap[i]),
                cell(s.ag[i])
            ));
        }
        fs::write(dir.join("timeseries.csv"), text).unwrap();
        let (report, times) = fit_dir(dir, None).unwrap();
        let path = write_theory_csv(dir, &report, &times).unwrap();
        let table = Table::read(&path).unwrap();
        assert_eq!(
            table.headers(),
            ["t", "clusters", "area_perimeter", "area_gyration"]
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
        let points = theory_curves(&report, &times).unwrap();
        let same = |a: f64, b: f64| a == b || (a.is_nan() && b.is_nan());
        for (i, p) in points.iter().enumerate() {
            let row = [p.t, p.clusters, p.area_perimeter, p.area_gyration];
            for (name, want) in table.headers().iter().zip(row) {
                assert!(same(table.column(name).unwrap()[i], want), "{name}");
            }
        }
        let empty = fs::read_to_string(&path).unwrap();
        assert!(empty.lines().nth(1).unwrap().ends_with(",,"), "{empty}");
        // The plot reads it back, without the undefined points.
        let theory = load_theory(dir).unwrap().unwrap();
        assert_eq!(theory.get(Column::Clusters).unwrap().len(), t.len());
        let defined = points
            .iter()
            .filter(|p| p.area_perimeter.is_finite())
            .count();
        assert!(defined > 0 && defined < t.len());
        assert_eq!(theory.get(Column::AreaPerimeter).unwrap().len(), defined);
        assert_eq!(theory.get(Column::Bonds), None);
    }

    #[test]
    fn theory_csv_is_optional_per_file_and_column() {
        let root = tempfile::tempdir().unwrap();
        let dir = root.path();
        assert_eq!(load_theory(dir).unwrap(), None);
        fs::write(dir.join("theory.csv"), "t,clusters\n0,500\n10,\n100,30\n").unwrap();
        let theory = load_theory(dir).unwrap().unwrap();
        assert_eq!(
            theory.get(Column::Clusters),
            Some(&[(0.0, 500.0), (100.0, 30.0)][..])
        );
        assert_eq!(theory.get(Column::AreaPerimeter), None);
        assert_eq!(theory.get(Column::AreaGyration), None);
        fs::write(dir.join("theory.csv"), "t,clusters\n0,x\n").unwrap();
        assert!(matches!(load_theory(dir), Err(TableError::Parse { .. })));
    }
}
