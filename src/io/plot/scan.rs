//! Figures of a scan's merged table (`scan.csv`, INTERFACE.md "Scans"): one
//! [`Dataset`] per grid point ([`Scan::load`]), the points of one curve
//! family picked by an axis and fixed values of the others
//! ([`Scan::select`]), and a heat map of an observable at the last sample
//! time over two axes ([`heatmap`]).
//!
//! Format read: `scan.csv` is long and tidy, one row per (grid point, t):
//! the axis columns (every column before `t`, named as the parameter),
//! `t`, then `<column>_mean`, `<column>_se`, `<column>_n`. Rows of one
//! point are contiguous. `scan.json`, when present, may hold the fixed
//! parameters (`params`, or `spec.params`) and the replicas per point;
//! they only enrich the labels. A `theory.csv` written by `cellagg fit` on
//! the scan has the same axis columns first.
//!
//! Cost: linear in the rows.

use std::path::Path;

use crate::io::fits::load_theory_points;
use crate::io::table::Table;
use crate::observe::series::Column;

use super::PlotError;
use super::chart::{Body, Figure, Heatmap, Panel};
use super::runs::{Dataset, param_name, param_text, params_of, read_columns};

/// One grid point of a scan.
#[derive(Debug, Clone, PartialEq)]
pub struct GridPoint {
    /// Its value on every axis, in [`Scan::axes`] order.
    pub at: Vec<f64>,
    /// Its series.
    pub data: Dataset,
}

/// A scan's merged table, one dataset per grid point.
#[derive(Debug, Clone, PartialEq)]
pub struct Scan {
    /// The axes (parameter names), in column order.
    pub axes: Vec<String>,
    /// The grid points, in file order.
    pub points: Vec<GridPoint>,
}

/// The text of an axis value (Rust's shortest round-trip form).
pub fn value_text(v: f64) -> String {
    v.to_string()
}

impl Scan {
    /// Reads `dir/scan.csv` (and `dir/scan.json`, `dir/theory.csv` when
    /// present).
    pub fn load(dir: &Path) -> Result<Scan, PlotError> {
        let path = dir.join("scan.csv");
        let table = Table::read(&path)?;
        let t_at = table
            .headers()
            .iter()
            .position(|h| h == "t")
            .ok_or_else(|| crate::io::table::TableError::MissingColumn {
                path: path.clone(),
                column: "t".to_owned(),
            })?;
        let axes: Vec<String> = table.headers()[..t_at].to_vec();
        let axis_columns: Vec<&[f64]> = axes
            .iter()
            .map(|a| table.column(a))
            .collect::<Result<_, _>>()?;
        let t = table.column("t")?;
        let columns = read_columns(&table, true, &path)?;
        let json: Option<serde_json::Value> = std::fs::read_to_string(dir.join("scan.json"))
            .ok()
            .and_then(|text| serde_json::from_str(&text).ok());
        let fixed = json
            .as_ref()
            .and_then(|j| j.get("params").or_else(|| j.get("spec")?.get("params")))
            .map(params_of)
            .unwrap_or_default();
        let theory = load_theory_points(dir, &axes)?;
        let mut points: Vec<GridPoint> = Vec::new();
        let mut rows: Vec<Vec<usize>> = Vec::new();
        for row in 0..t.len() {
            let at: Vec<f64> = axis_columns.iter().map(|c| c[row]).collect();
            match points.last() {
                Some(p) if p.at == at => rows.last_mut().expect("a group").push(row),
                _ => {
                    let mut params: Vec<(String, String)> = fixed
                        .iter()
                        .filter(|(k, _)| !axes.contains(k))
                        .cloned()
                        .collect();
                    params.extend(
                        axes.iter()
                            .zip(&at)
                            .map(|(k, v)| (k.clone(), value_text(*v))),
                    );
                    let theory = theory
                        .iter()
                        .find(|(point, _)| *point == at)
                        .map(|(_, c)| c.clone());
                    points.push(GridPoint {
                        at,
                        data: Dataset {
                            origin: format!("{}", path.display()),
                            params,
                            engine: json
                                .as_ref()
                                .and_then(|j| {
                                    j.get("engine").or_else(|| j.get("spec")?.get("engine"))
                                })
                                .and_then(|e| e.as_str())
                                .map(str::to_owned),
                            replicas: None,
                            t: Vec::new(),
                            columns: Default::default(),
                            theory,
                        },
                    });
                    rows.push(vec![row]);
                }
            }
        }
        for (point, rows) in points.iter_mut().zip(&rows) {
            let data = &mut point.data;
            data.t = rows.iter().map(|&r| t[r]).collect();
            data.columns = columns
                .iter()
                .map(|(&c, o)| {
                    let pick = |v: &Vec<f64>| rows.iter().map(|&r| v[r]).collect::<Vec<f64>>();
                    let observed = super::runs::Observed {
                        value: pick(&o.value),
                        se: o.se.as_ref().map(pick),
                        n: o.n.as_ref().map(pick),
                    };
                    (c, observed)
                })
                .collect();
            data.replicas = data.columns[&Column::Clusters]
                .n
                .as_ref()
                .and_then(|n| {
                    n.iter()
                        .copied()
                        .fold(None, |m: Option<f64>, v| Some(m.map_or(v, |m| m.max(v))))
                })
                .map(|r| r as usize);
        }
        Ok(Scan { axes, points })
    }

    /// The index of `axis`, or an error listing the axes.
    fn axis(&self, axis: &str) -> Result<usize, PlotError> {
        self.axes
            .iter()
            .position(|a| a == axis)
            .ok_or_else(|| PlotError::UnknownAxis {
                axis: axis.to_owned(),
                axes: self.axes.join(", "),
            })
    }

    /// The distinct values of axis `i` among `points`, increasing.
    fn values(points: &[&GridPoint], i: usize) -> Vec<f64> {
        let mut v: Vec<f64> = points.iter().map(|p| p.at[i]).collect();
        v.sort_by(f64::total_cmp);
        v.dedup();
        v
    }

    /// The grid points with `fixed` axis values whose other axes but
    /// `free` take one value each; sorted along the `free` axes.
    ///
    /// Errors name an unknown axis (and the axes there are), a value that no
    /// point has (and the values there are), or an axis left with several
    /// values (and how to fix one).
    pub fn select(
        &self,
        free: &[&str],
        fixed: &[(String, f64)],
    ) -> Result<Vec<&GridPoint>, PlotError> {
        let mut points: Vec<&GridPoint> = self.points.iter().collect();
        for (axis, value) in fixed {
            let i = self.axis(axis)?;
            let values = Scan::values(&points, i);
            if !values.contains(value) {
                return Err(PlotError::UnknownValue {
                    axis: axis.clone(),
                    value: *value,
                    values: values
                        .iter()
                        .map(|v| value_text(*v))
                        .collect::<Vec<_>>()
                        .join(", "),
                });
            }
            points.retain(|p| p.at[i] == *value);
        }
        let free: Vec<usize> = free
            .iter()
            .map(|a| self.axis(a))
            .collect::<Result<_, _>>()?;
        for (i, axis) in self.axes.iter().enumerate() {
            let values = Scan::values(&points, i);
            if !free.contains(&i) && values.len() > 1 {
                return Err(PlotError::Ambiguous {
                    axis: axis.clone(),
                    values: values
                        .iter()
                        .map(|v| value_text(*v))
                        .collect::<Vec<_>>()
                        .join(", "),
                });
            }
        }
        points.sort_by(|a, b| {
            free.iter()
                .map(|&i| a.at[i].total_cmp(&b.at[i]))
                .find(|o| o.is_ne())
                .unwrap_or(std::cmp::Ordering::Equal)
        });
        Ok(points)
    }
}

/// A heat map of `column` at the last sample time of each grid point over
/// the axes `x` and `y` (the others fixed by `fixed`), as the figure
/// `heatmap-<column>`.
pub fn heatmap(
    scan: &Scan,
    (x, y): (&str, &str),
    column: Column,
    fixed: &[(String, f64)],
) -> Result<Figure, PlotError> {
    let points = scan.select(&[x, y], fixed)?;
    let (ix, iy) = (scan.axis(x)?, scan.axis(y)?);
    let xs = Scan::values(&points, ix);
    let ys = Scan::values(&points, iy);
    let mut values = vec![vec![None; xs.len()]; ys.len()];
    let mut t_last = f64::NAN;
    for p in &points {
        let i = xs
            .iter()
            .position(|&v| v == p.at[ix])
            .expect("a value of the axis");
        let j = ys
            .iter()
            .position(|&v| v == p.at[iy])
            .expect("a value of the axis");
        let obs = p
            .data
            .columns
            .get(&column)
            .ok_or_else(|| PlotError::UnknownColumn {
                column: column.name().to_owned(),
            })?;
        values[j][i] = obs.value.last().copied().filter(|v| v.is_finite());
        t_last = p.data.t.last().copied().unwrap_or(f64::NAN);
    }
    let label = |axis: &str, values: &[f64]| {
        (
            param_name(axis).to_owned(),
            values.iter().map(|v| value_text(*v)).collect(),
        )
    };
    let mut subtitle: Vec<String> = fixed
        .iter()
        .map(|(k, v)| param_text(k, &value_text(*v), None))
        .collect();
    subtitle.push(format!(
        "{} at the last sample time, t = {t_last} sweeps",
        column.name()
    ));
    Ok(Figure {
        stem: format!("heatmap-{}", column.name()),
        title: None,
        notes: Vec::new(),
        panels: vec![Panel {
            letter: None,
            title: format!("{} over {x} × {y}", column.name()),
            subtitle,
            body: Body::Heatmap(Heatmap {
                x: label(x, &xs),
                y: label(y, &ys),
                values,
                value_label: column.name().to_owned(),
            }),
            insets: Vec::new(),
        }],
        columns: 1,
        panel_size: (900, 700),
    })
}
