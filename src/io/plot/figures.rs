//! The figures of `cellagg plot` ([`standard_figures`]) and the pieces the
//! paper's figures are made of: an observable of a dataset as a [`Line`]
//! ([`observable_line`], with the replica and cluster cuts of
//! [`Cuts`]), a theory curve as a line ([`theory_line`]), and the labels
//! and subtitles taken from the datasets' parameters ([`labels`],
//! [`subtitle`]).
//!
//! The four figures, each `<stem>.png` and `<stem>.svg`:
//! - `clusters`: N(t) (or N/N0), with the Eq. 3 fit dotted inside its
//!   window and the plateau model long-dashed when `theory.csv` has them;
//! - `area`: the mean aggregate area, A_P solid and A_g dashed, the Eq. 4
//!   fits dotted;
//! - `compactness`: (a) C_r and (b) C_nr;
//! - `fractal_dimension`: D_ens solid and the mean D_mr dashed.
//!
//! Cuts: a point whose mean rests on fewer than `min_replicas` replicas is
//! left out; one that rests on a single replica (no standard error) is
//! drawn as a hollow circle, not joined; a D_ens point whose replicas used
//! fewer than `min_clusters` clusters on average is left out (a fit on
//! three clusters can give any slope).

use plotters::style::RGBColor;

use super::axis::{AxisSpec, Scale};
use super::chart::{Body, Chart, Figure, Line, Panel, Stroke};
use super::runs::{Dataset, param_text};
use super::{Key, PlotOptions};
use crate::io::style::series_colour;
use crate::observe::series::Column;

/// Size of a single-panel figure of `cellagg plot`, pixels.
pub const FIGURE_SIZE: (u32, u32) = (1000, 700);

/// Which points of an observable are drawn.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cuts {
    /// Fewest replicas behind a drawn mean.
    pub min_replicas: usize,
    /// For D_ens: fewest clusters (mean over replicas) behind a point.
    pub min_clusters: f64,
}

/// `column` of `ds` as a line: values divided by `divisor`, the band of
/// ± 1 standard error, the cuts of the module docs.
pub fn observable_line(
    ds: &Dataset,
    column: Column,
    label: Option<String>,
    colour: RGBColor,
    stroke: Stroke,
    divisor: f64,
    cuts: Cuts,
) -> Line {
    let mut line = Line::new(label, colour, stroke);
    let Some(obs) = ds.columns.get(&column) else {
        return line;
    };
    let clusters = ds
        .columns
        .get(&Column::FractalDimensionClusters)
        .map(|o| &o.value);
    for (i, &t) in ds.t.iter().enumerate() {
        let v = obs.value[i] / divisor;
        // Columns that cannot be undefined have no `_n`: every replica.
        let n = obs
            .n
            .as_ref()
            .map(|n| n[i])
            .or(ds.replicas.map(|r| r as f64));
        let se = obs.se.as_ref().map(|se| se[i] / divisor);
        let too_few_clusters = column == Column::FractalDimension
            && clusters.is_some_and(|c| c[i].is_nan() || c[i] < cuts.min_clusters);
        let kept = !too_few_clusters && n.is_none_or(|n| n >= cuts.min_replicas as f64);
        let single = n == Some(1.0) && ds.replicas.is_some_and(|r| r > 1);
        if !kept || !v.is_finite() {
            line.points.push((t, f64::NAN));
        } else if single {
            line.points.push((t, f64::NAN));
            line.hollow.push((t, v));
        } else {
            line.points.push((t, v));
            if let Some(se) = se {
                line.band.push((t, v - se, v + se));
            }
        }
    }
    line
}

/// The theory curve `name` of `ds` (if its `theory.csv` has one) as a line.
pub fn theory_line(
    ds: &Dataset,
    name: &str,
    colour: RGBColor,
    stroke: Stroke,
    divisor: f64,
) -> Option<Line> {
    let points = ds.theory.as_ref()?.get(name)?;
    let mut line = Line::new(None, colour, stroke);
    line.points = points.iter().map(|&(t, v)| (t, v / divisor)).collect();
    Some(line)
}

/// Legend labels of `datasets`: the given ones, else the parameters that
/// differ between them (`β = 0.005`), else their origins' last names.
pub fn labels(datasets: &[Dataset], given: Option<&[String]>) -> Vec<String> {
    if let Some(given) = given {
        return given.to_vec();
    }
    let l = |ds: &Dataset| ds.param("L").and_then(|v| v.parse::<f64>().ok());
    let differing: Vec<&str> = datasets
        .first()
        .map(|first| {
            first
                .params
                .iter()
                .filter(|(k, v)| datasets.iter().any(|d| d.param(k).is_some_and(|w| w != v)))
                .map(|(k, _)| k.as_str())
                .collect()
        })
        .unwrap_or_default();
    let with_engines = datasets.iter().any(|d| d.engine != datasets[0].engine);
    datasets
        .iter()
        .map(|ds| {
            let mut parts: Vec<String> = differing
                .iter()
                .filter_map(|k| ds.param(k).map(|v| param_text(k, v, l(ds))))
                .collect();
            if with_engines && let Some(e) = &ds.engine {
                parts.push(e.clone());
            }
            if parts.is_empty() {
                let origin = std::path::Path::new(&ds.origin);
                origin
                    .file_name()
                    .map(|n| n.to_string_lossy().into_owned())
                    .unwrap_or_else(|| ds.origin.clone())
            } else {
                parts.join(", ")
            }
        })
        .collect()
}

/// The subtitle lines of a panel of `datasets`: the parameters they share,
/// the engine and the replicas.
pub fn subtitle(datasets: &[Dataset]) -> Vec<String> {
    let Some(first) = datasets.first() else {
        return Vec::new();
    };
    let l = first.param("L").and_then(|v| v.parse::<f64>().ok());
    let mut shared: Vec<String> = first
        .params
        .iter()
        .filter(|(k, v)| datasets.iter().all(|d| d.param(k) == Some(v.as_str())))
        .filter(|(k, v)| {
            !matches!(
                (k.as_str(), v.as_str()),
                ("n_min", _)
                    | ("order", "cells")
                    | ("neighbourhood", "rings")
                    | ("boundary", "periodic")
                    | ("eps", "(3, 2, 1)")
                    | ("mu", "1")
            )
        })
        .map(|(k, v)| param_text(k, v, l))
        .collect();
    if datasets.iter().all(|d| d.engine == first.engine)
        && let Some(e) = &first.engine
    {
        shared.push(format!("{e} engine"));
    }
    let replicas: Vec<String> = datasets
        .iter()
        .map(|d| {
            d.replicas
                .map_or("1 trajectory".to_owned(), |r| format!("{r} replicas"))
        })
        .collect();
    let replicas = if replicas.iter().all(|r| *r == replicas[0]) {
        format!("{}, mean ± 1 s.e.", replicas[0])
    } else {
        replicas.join(" / ")
    };
    let replicas = if first.replicas.is_none() && datasets.len() == 1 {
        "1 trajectory".to_owned()
    } else {
        replicas
    };
    vec![shared.join(", "), replicas]
}

/// The time axis of the figures.
fn time_axis(opts: &PlotOptions) -> AxisSpec {
    AxisSpec::new("t (sweeps)", opts.time_scale)
}

/// The value axis of the panel `key`.
fn value_axis(opts: &PlotOptions, key: Key, label: &str) -> AxisSpec {
    AxisSpec {
        label: label.to_owned(),
        scale: if opts.log_y.contains(&key) {
            Scale::Log
        } else {
            Scale::Linear
        },
        limits: opts.limits.iter().find(|(k, _)| *k == key).map(|&(_, l)| l),
    }
}

/// One curve of a panel: a column and how it is stroked, and the theory
/// curves of `theory.csv` drawn with it.
struct Curve {
    column: Column,
    stroke: Stroke,
    key: &'static str,
    theory: &'static [(&'static str, Stroke)],
}

/// A panel of the curves of every dataset.
fn panel(
    datasets: &[Dataset],
    names: &[String],
    opts: &PlotOptions,
    (letter, title, key, y_label): (Option<char>, &str, Key, &str),
    curves: &[Curve],
) -> Panel {
    let cuts = Cuts {
        min_replicas: opts.min_replicas,
        min_clusters: opts.min_clusters,
    };
    let mut lines = Vec::new();
    let mut theory_drawn: Vec<(&str, Stroke)> = Vec::new();
    for (i, ds) in datasets.iter().enumerate() {
        let colour = series_colour(i);
        let divisor = if key == Key::Clusters && opts.per_n0 {
            ds.param("n0")
                .and_then(|v| v.parse::<f64>().ok())
                .or_else(|| ds.columns[&Column::Clusters].value.first().copied())
                .unwrap_or(1.0)
        } else {
            1.0
        };
        for (j, curve) in curves.iter().enumerate() {
            let label = (j == 0).then(|| names[i].clone());
            lines.push(observable_line(
                ds,
                curve.column,
                label,
                colour,
                curve.stroke,
                divisor,
                cuts,
            ));
            for &(name, stroke) in curve.theory {
                if let Some(line) = theory_line(ds, name, colour, stroke, divisor) {
                    lines.push(line);
                    if !theory_drawn.iter().any(|(n, _)| *n == name) {
                        theory_drawn.push((name, stroke));
                    }
                }
            }
        }
    }
    let mut key_entries: Vec<(String, Stroke)> = Vec::new();
    if curves.len() > 1 {
        key_entries.extend(curves.iter().map(|c| (c.key.to_owned(), c.stroke)));
    }
    for &(name, stroke) in &theory_drawn {
        let text = theory_name(name);
        if !key_entries.iter().any(|(t, _)| *t == text) {
            key_entries.push((text, stroke));
        }
    }
    Panel {
        letter,
        title: title.to_owned(),
        subtitle: subtitle(datasets),
        body: Body::Chart(Chart {
            x: time_axis(opts),
            y: value_axis(opts, key, y_label),
            lines,
            key: key_entries,
            legend: true,
        }),
        insets: Vec::new(),
    }
}

/// The legend text of a theory curve of `theory.csv`.
pub fn theory_name(name: &str) -> String {
    match name {
        "clusters" => "Eq. 3 fit (in its window)".to_owned(),
        "clusters_plateau" => "plateau model N∞ + (N0 − N∞)/(1 + K N0 t)".to_owned(),
        n if n.ends_with("_eq3") => "Eq. 4 with Eq. 3's N(t)".to_owned(),
        _ => "Eq. 4 fit (simulated N(t))".to_owned(),
    }
}

/// The figures of `cellagg plot` (module docs) for `datasets`, labelled
/// `names`.
pub fn standard_figures(datasets: &[Dataset], names: &[String], opts: &PlotOptions) -> Vec<Figure> {
    let single = |stem: &str, panel: Panel| Figure {
        stem: stem.to_owned(),
        title: None,
        notes: Vec::new(),
        panels: vec![panel],
        columns: 1,
        panel_size: FIGURE_SIZE,
    };
    let clusters_label = if opts.per_n0 {
        "N / N0"
    } else {
        "N (clusters)"
    };
    let clusters = panel(
        datasets,
        names,
        opts,
        (
            None,
            "Number of clusters N(t)",
            Key::Clusters,
            clusters_label,
        ),
        &[Curve {
            column: Column::Clusters,
            stroke: Stroke::Solid,
            key: "simulation",
            theory: &[
                ("clusters", Stroke::Dotted),
                ("clusters_plateau", Stroke::LongDash),
            ],
        }],
    );
    let area = panel(
        datasets,
        names,
        opts,
        (None, "Mean aggregate area", Key::Area, "A (lattice sites)"),
        &[
            Curve {
                column: Column::AreaPerimeter,
                stroke: Stroke::Solid,
                key: "A_P = P²/(4π)",
                theory: &[("area_perimeter", Stroke::Dotted)],
            },
            Curve {
                column: Column::AreaGyration,
                stroke: Stroke::Dashed,
                key: "A_g = 2π Rg²",
                theory: &[("area_gyration", Stroke::Dotted)],
            },
        ],
    );
    let bonds = panel(
        datasets,
        names,
        opts,
        (
            Some('a'),
            "Compactness C_r",
            Key::Bonds,
            "C_r (bonds per aggregate)",
        ),
        &[Curve {
            column: Column::Bonds,
            stroke: Stroke::Solid,
            key: "C_r",
            theory: &[],
        }],
    );
    let bonds_n = panel(
        datasets,
        names,
        opts,
        (
            Some('b'),
            "Normalised compactness C_nr",
            Key::BondsNormalized,
            "C_nr = C_r / (n − 1)",
        ),
        &[Curve {
            column: Column::BondsNormalized,
            stroke: Stroke::Solid,
            key: "C_nr",
            theory: &[],
        }],
    );
    let dimension = panel(
        datasets,
        names,
        opts,
        (None, "Fractal dimension D(t)", Key::FractalDimension, "D"),
        &[
            Curve {
                column: Column::FractalDimension,
                stroke: Stroke::Solid,
                key: "D_ens (Rg ~ n^(1/D) across clusters)",
                theory: &[],
            },
            Curve {
                column: Column::DMr,
                stroke: Stroke::Dashed,
                key: "D_mr (mass-radius, mean over aggregates)",
                theory: &[],
            },
        ],
    );
    let mut dimension = single("fractal_dimension", dimension);
    dimension.notes.push(format!(
        "D_ens points need at least {} replica(s) and {} clusters per replica on average; hollow circles: one replica only.",
        opts.min_replicas.max(1),
        opts.min_clusters
    ));
    vec![
        single("clusters", clusters),
        single("area", area),
        Figure {
            stem: "compactness".to_owned(),
            title: None,
            notes: Vec::new(),
            panels: vec![bonds, bonds_n],
            columns: 2,
            panel_size: (FIGURE_SIZE.0 * 7 / 10, FIGURE_SIZE.1),
        },
        dimension,
    ]
}
