//! The data of the figures: what [`super::plot_dirs`] reads of each output
//! folder ([`Run`]): the sample times, the [`OBSERVABLES`] (with their
//! standard errors for an ensemble) and the optional theory curves.
//!
//! Values are kept as `Option<f64>`: any non-finite cell (empty, `NaN`,
//! `inf`; see the NaN rule of [`crate::io::table`]) is a missing value,
//! `None`, where the figures break their lines.
//!
//! Cost: linear in the rows read.

use std::collections::HashMap;
use std::path::Path;

use crate::io::fits::{TheoryCurves, load_theory};
use crate::io::table::{Table, TableError};
use crate::observe::series::Column;

use super::PlotError;

/// The columns of `timeseries.csv` drawn, which every input file must
/// provide (`ensemble.csv` as `<name>_mean` and `<name>_se`).
pub(super) const OBSERVABLES: [Column; 6] = [
    Column::Clusters,
    Column::AreaPerimeter,
    Column::AreaGyration,
    Column::Bonds,
    Column::BondsNormalized,
    Column::FractalDimension,
];

/// One observable of one folder: values and, for ensembles, standard errors.
pub(super) struct Observed {
    pub value: Vec<Option<f64>>,
    pub se: Option<Vec<Option<f64>>>,
}

/// Everything drawn for one folder.
pub(super) struct Run {
    pub label: String,
    pub t: Vec<Option<f64>>,
    pub columns: HashMap<Column, Observed>,
    pub theory: Option<TheoryCurves>,
}

/// The column `name` of `table`, non-finite values as `None`.
fn finite_column(table: &Table, name: &str) -> Result<Vec<Option<f64>>, TableError> {
    Ok(table
        .column(name)?
        .iter()
        .map(|&v| v.is_finite().then_some(v))
        .collect())
}

impl Run {
    /// Reads `dir/ensemble.csv` (preferred) or `dir/timeseries.csv`, and
    /// `dir/theory.csv` when present.
    pub fn load(dir: &Path, label: String) -> Result<Self, PlotError> {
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
        let t = finite_column(&table, "t")?;
        let mut columns = HashMap::new();
        for column in OBSERVABLES {
            let name = column.name();
            let observed = if is_ensemble {
                Observed {
                    value: finite_column(&table, &format!("{name}_mean"))?,
                    se: Some(finite_column(&table, &format!("{name}_se"))?),
                }
            } else {
                Observed {
                    value: finite_column(&table, name)?,
                    se: None,
                }
            };
            columns.insert(column, observed);
        }
        Ok(Self {
            label,
            t,
            columns,
            theory: load_theory(dir)?,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn non_finite_cells_are_missing_values() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("x.csv");
        std::fs::write(&path, "t,v\n0,NaN\n1,\n2,inf\n3,2.5\n4,-inf\n").unwrap();
        let table = Table::read(&path).unwrap();
        assert_eq!(
            finite_column(&table, "v").unwrap(),
            [None, None, None, Some(2.5), None]
        );
        assert!(matches!(
            finite_column(&table, "w"),
            Err(TableError::MissingColumn { .. })
        ));
    }
}
