//! The data of the figures: one [`Dataset`] per curve family, read from an
//! output folder of `run` or `ensemble` ([`Dataset::load`]) or from one grid
//! point of a scan's merged table ([`super::scan`]).
//!
//! A dataset holds the sample times, the [`OBSERVABLES`] (with standard
//! errors and replica counts for an ensemble), the parameters it was run
//! with (for labels and subtitles, from `ensemble.json` or `run.json` when
//! present) and the optional theory curves of `theory.csv`.
//!
//! Conventions: values are `f64`, a non-finite one (empty cell, `NaN`,
//! `inf`; the NaN rule of [`crate::io::table`]) is missing and breaks the
//! lines. Parameters are kept as (name, text) pairs in the order of
//! docs/model.md's table.
//!
//! Cost: linear in the rows read.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use crate::io::fits::{TheoryCurves, load_theory};
use crate::io::table::{Table, TableError};
use crate::observe::series::Column;

use super::PlotError;

/// The columns of `timeseries.csv` drawn, which every input file must
/// provide (`ensemble.csv` as `<name>_mean` and `<name>_se`).
pub const OBSERVABLES: [Column; 6] = [
    Column::Clusters,
    Column::AreaPerimeter,
    Column::AreaGyration,
    Column::Bonds,
    Column::BondsNormalized,
    Column::FractalDimension,
];

/// Columns drawn when present (older files lack them).
pub const OPTIONAL: [Column; 2] = [Column::DMr, Column::FractalDimensionClusters];

/// One observable of one dataset.
#[derive(Debug, Clone, PartialEq)]
pub struct Observed {
    /// The value (ensemble mean) at every sample time.
    pub value: Vec<f64>,
    /// Its standard error over replicas (ensembles only).
    pub se: Option<Vec<f64>>,
    /// The replicas the mean rests on (ensembles only; for columns that
    /// cannot be undefined, every replica).
    pub n: Option<Vec<f64>>,
}

/// Everything drawn for one curve family.
#[derive(Debug, Clone, PartialEq)]
pub struct Dataset {
    /// Where it came from (a folder, or a scan's grid point).
    pub origin: String,
    /// Its parameters, `(name, value)` as written in the input (for
    /// labels).
    pub params: Vec<(String, String)>,
    /// Engine, when known.
    pub engine: Option<String>,
    /// Replicas of an ensemble (`None`: one trajectory).
    pub replicas: Option<usize>,
    /// Sample times, sweeps.
    pub t: Vec<f64>,
    /// The observables read.
    pub columns: HashMap<Column, Observed>,
    /// Theory curves of `theory.csv`.
    pub theory: Option<TheoryCurves>,
}

/// The parameters shown in labels, in this order (docs/model.md names).
const SHOWN: [&str; 11] = [
    "L",
    "n0",
    "beta",
    "n_c",
    "mu",
    "deposition",
    "eps",
    "neighbourhood",
    "boundary",
    "order",
    "n_min",
];

/// The symbol of a parameter in labels (`beta` as β, `n0` as N0).
pub fn param_name(name: &str) -> &str {
    match name {
        "beta" => "β",
        "mu" => "μ",
        "n0" => "N0",
        other => other,
    }
}

/// `name = value` as a label shows it (`β = 0.005`; the density is added to
/// n0 when L is known; the words of `deposition`, `neighbourhood` and
/// `boundary` alone).
pub fn param_text(name: &str, value: &str, l: Option<f64>) -> String {
    match name {
        "n0" => match (value.parse::<f64>(), l) {
            (Ok(n0), Some(l)) => format!("N0 = {value} (ρ = {})", n0 / (l * l)),
            _ => format!("N0 = {value}"),
        },
        "deposition" | "neighbourhood" | "boundary" => value.to_owned(),
        "order" => format!("order {value}"),
        _ => format!("{} = {value}", param_name(name)),
    }
}

/// The text of a JSON parameter value (strings unquoted, `[3.0,2.0,1.0]`
/// as `(3, 2, 1)`).
fn json_text(v: &serde_json::Value) -> String {
    match v {
        serde_json::Value::String(s) => s.clone(),
        serde_json::Value::Array(items) => {
            let inner: Vec<String> = items.iter().map(json_text).collect();
            format!("({})", inner.join(", "))
        }
        serde_json::Value::Number(n) => match n.as_f64() {
            Some(f) if f.fract() == 0.0 && f.abs() < 1e15 => format!("{}", f as i64),
            _ => n.to_string(),
        },
        other => other.to_string(),
    }
}

/// The shown parameters of a `params` JSON object, in `SHOWN` order.
pub fn params_of(value: &serde_json::Value) -> Vec<(String, String)> {
    SHOWN
        .iter()
        .filter_map(|&k| value.get(k).map(|v| (k.to_owned(), json_text(v))))
        .collect()
}

/// What `ensemble.json` or `run.json` says: parameters, engine, replicas.
struct Info {
    params: Vec<(String, String)>,
    engine: Option<String>,
    replicas: Option<usize>,
}

fn read_info(dir: &Path) -> Info {
    let read = |name: &str| -> Option<serde_json::Value> {
        let text = std::fs::read_to_string(dir.join(name)).ok()?;
        serde_json::from_str(&text).ok()
    };
    match read("ensemble.json").or_else(|| read("run.json")) {
        Some(v) => Info {
            params: v.get("params").map(params_of).unwrap_or_default(),
            engine: v.get("engine").and_then(|e| e.as_str()).map(str::to_owned),
            replicas: v
                .get("replicas")
                .and_then(serde_json::Value::as_u64)
                .map(|r| r as usize),
        },
        None => Info {
            params: Vec::new(),
            engine: None,
            replicas: None,
        },
    }
}

impl Dataset {
    /// Reads `dir/ensemble.csv` (preferred) or `dir/timeseries.csv`, the
    /// parameters of `dir/ensemble.json` or `dir/run.json` when present, and
    /// `dir/theory.csv` when present.
    pub fn load(dir: &Path) -> Result<Dataset, PlotError> {
        if !dir.is_dir() {
            return Err(PlotError::NoFolder {
                dir: dir.to_path_buf(),
            });
        }
        let ensemble = dir.join("ensemble.csv");
        let timeseries = dir.join("timeseries.csv");
        let (path, is_ensemble) = if ensemble.is_file() {
            (ensemble, true)
        } else if timeseries.is_file() {
            (timeseries, false)
        } else {
            return Err(PlotError::NoData {
                dir: dir.to_path_buf(),
            });
        };
        let table = Table::read(&path)?;
        let info = read_info(dir);
        let replicas = if is_ensemble {
            info.replicas.or_else(|| {
                table
                    .optional_column("replicas")
                    .and_then(|r| r.first().map(|&v| v as usize))
            })
        } else {
            None
        };
        Ok(Dataset {
            origin: dir.display().to_string(),
            params: info.params,
            engine: info.engine,
            replicas,
            t: table.column("t")?.to_vec(),
            columns: read_columns(&table, is_ensemble, &path)?,
            theory: load_theory(dir)?,
        })
    }

    /// The value of parameter `name`, if known.
    pub fn param(&self, name: &str) -> Option<&str> {
        self.params
            .iter()
            .find(|(k, _)| k == name)
            .map(|(_, v)| v.as_str())
    }
}

/// Reads the drawn columns of a table: `<name>_mean`, `_se` and `_n` of an
/// ensemble (or scan), `<name>` of a time series.
pub(super) fn read_columns(
    table: &Table,
    is_ensemble: bool,
    path: &Path,
) -> Result<HashMap<Column, Observed>, TableError> {
    let mut columns = HashMap::new();
    let read = |column: Column, required: bool| -> Result<Option<Observed>, TableError> {
        let name = column.name();
        let get = |n: &str| -> Result<Option<Vec<f64>>, TableError> {
            match table.optional_column(n) {
                Some(v) => Ok(Some(v.to_vec())),
                None if required => Err(TableError::MissingColumn {
                    path: PathBuf::from(path),
                    column: n.to_owned(),
                }),
                None => Ok(None),
            }
        };
        if is_ensemble {
            let Some(value) = get(&format!("{name}_mean"))? else {
                return Ok(None);
            };
            let se = get(&format!("{name}_se"))?;
            let n = table
                .optional_column(&format!("{name}_n"))
                .map(<[f64]>::to_vec);
            Ok(Some(Observed { value, se, n }))
        } else {
            Ok(get(name)?.map(|value| Observed {
                value,
                se: None,
                n: None,
            }))
        }
    };
    for column in OBSERVABLES {
        if let Some(o) = read(column, true)? {
            columns.insert(column, o);
        }
    }
    for column in OPTIONAL {
        if let Some(o) = read(column, false)? {
            columns.insert(column, o);
        }
    }
    Ok(columns)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parameters_read_as_labels_show_them() {
        let v: serde_json::Value = serde_json::from_str(
            r#"{"L": 200, "n0": 500, "beta": 0.005, "n_c": "inf", "eps": [3.0, 2.0, 1.0], "seed": 4}"#,
        )
        .unwrap();
        let p = params_of(&v);
        assert_eq!(p[0], ("L".to_owned(), "200".to_owned()));
        assert_eq!(p[2], ("beta".to_owned(), "0.005".to_owned()));
        assert!(p.iter().any(|(k, v)| k == "eps" && v == "(3, 2, 1)"));
        assert!(!p.iter().any(|(k, _)| k == "seed"));
        assert_eq!(param_text("beta", "0.005", None), "β = 0.005");
        assert_eq!(
            param_text("n0", "500", Some(200.0)),
            "N0 = 500 (ρ = 0.0125)"
        );
    }
}
