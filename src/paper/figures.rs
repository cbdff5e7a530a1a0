//! The figures of the paper reproduction, laid out like the paper's (panels
//! (a), (b), ..., insets where the paper has them), each with its
//! parameters, replica count and standard-error bands, drawn by
//! [`crate::io::plot::chart`] as PNG and SVG ([`figures`]).
//!
//! Conventions: time on a log axis (t > 0); means over aggregates are drawn
//! only where the replicas hold on average at least
//! [`super::claims::MIN_AGGREGATES`] aggregates together; D_ens with the cut of
//! [`super::claims::d_ens_curve`]; theory curves dotted (the fits that work)
//! or dashed (the paper's procedure), only over the times they were fitted
//! on (Eq. 3 only inside its window).
//!
//! Cost: tens of milliseconds a figure.

use plotters::style::{BLACK, RGBColor};

use super::Analysis;
use super::claims::{D_DLA, D_MIN_CLUSTERS, MIN_AGGREGATES, d_ens_curve, well_measured};
use super::dimension::rg_by_size;
use super::runs::Ensemble;
use crate::io::plot::runs::param_text;
use crate::io::plot::{AxisSpec, Body, Chart, Figure, Inset, Line, Panel, Scale, Stroke};
use crate::io::snapshot::{LatticeView, SnapshotCell, cluster_window};
use crate::io::style::series_colour;
use crate::observe::series::Column;

/// Size of one chart panel, pixels.
const PANEL: (u32, u32) = (780, 580);

/// Size of one lattice panel, pixels.
const LATTICE_PANEL: (u32, u32) = (560, 640);

/// The parameters of `e` that `others` share, as a subtitle line, with the
/// engine and replicas.
fn subtitle(list: &[&Ensemble]) -> Vec<String> {
    let first = &list[0].spec;
    let l = Some(first.params.l as f64);
    let shared = |key: &str, value: String| {
        list.iter()
            .all(|e| param_value(e, key) == value)
            .then(|| param_text(key, &value, l))
    };
    let keys = ["L", "n0", "beta", "n_c", "deposition"];
    let mut parts: Vec<String> = keys
        .iter()
        .filter_map(|k| shared(k, param_value(list[0], k)))
        .collect();
    if list.iter().all(|e| e.spec.engine == first.engine) {
        parts.push(format!("{} engine", first.engine));
    }
    let replicas = if list.iter().all(|e| e.spec.replicas == first.replicas) {
        format!("{} replicas each, mean ± 1 s.e.", first.replicas)
    } else {
        "mean ± 1 s.e.".to_owned()
    };
    vec![parts.join(", "), replicas]
}

fn param_value(e: &Ensemble, key: &str) -> String {
    let p = &e.spec.params;
    match key {
        "L" => p.l.to_string(),
        "n0" => p.n0.to_string(),
        "beta" => p.beta.to_string(),
        "n_c" => p.n_c.to_string(),
        "deposition" => super::plan::deposition_name(p.deposition),
        _ => String::new(),
    }
}

/// Whether `c` is a mean over aggregates (drawn where there are enough).
fn over_aggregates(c: Column) -> bool {
    !matches!(c, Column::Clusters | Column::Largest | Column::Aggregates)
}

/// The mean of `c` over replicas as a line, divided by `divisor`.
fn mean_line(
    e: &Ensemble,
    c: Column,
    label: Option<String>,
    colour: RGBColor,
    stroke: Stroke,
    divisor: f64,
) -> Line {
    let mut line = Line::new(label, colour, stroke);
    let aggregates = e.moments(Column::Aggregates);
    for ((&t, m), a) in e.t().iter().zip(e.moments(c)).zip(aggregates) {
        let shown = !over_aggregates(c) || well_measured(a.mean, e.spec.replicas);
        if !shown || !m.mean.is_finite() {
            line.points.push((t, f64::NAN));
            continue;
        }
        let (v, se) = (m.mean / divisor, m.se / divisor);
        if m.n == 1 && e.spec.replicas > 1 {
            line.points.push((t, f64::NAN));
            line.hollow.push((t, v));
        } else {
            line.points.push((t, v));
            if se.is_finite() {
                line.band.push((t, v - se, v + se));
            }
        }
    }
    line
}

/// A curve `(t, value, se)` as a line with its band.
fn curve_line(
    curve: &[(f64, f64, f64)],
    label: Option<String>,
    colour: RGBColor,
    stroke: Stroke,
) -> Line {
    let mut line = Line::new(label, colour, stroke);
    line.points = curve.iter().map(|p| (p.0, p.1)).collect();
    line.band = curve.iter().map(|p| (p.0, p.1 - p.2, p.1 + p.2)).collect();
    line
}

fn chart(x_label: &str, y: AxisSpec, lines: Vec<Line>, key: Vec<(String, Stroke)>) -> Body {
    Body::Chart(Chart {
        x: AxisSpec::new(x_label, Scale::Log),
        y,
        lines,
        key,
        legend: true,
    })
}

fn panel(letter: char, title: &str, subtitle: Vec<String>, body: Body) -> Panel {
    Panel {
        letter: Some(letter),
        title: title.to_owned(),
        subtitle,
        body,
        insets: Vec::new(),
    }
}

fn figure(
    stem: &str,
    title: &str,
    panels: Vec<Panel>,
    columns: usize,
    notes: Vec<String>,
) -> Figure {
    Figure {
        stem: stem.to_owned(),
        title: Some(title.to_owned()),
        notes,
        panels,
        columns,
        panel_size: PANEL,
    }
}

const T: &str = "t (sweeps)";

/// One line per ensemble of `list` of column `c`, labelled by `label`.
fn family(
    list: &[&Ensemble],
    c: Column,
    label: fn(&Ensemble) -> String,
    stroke: Stroke,
    divisor: fn(&Ensemble) -> f64,
) -> Vec<Line> {
    list.iter()
        .enumerate()
        .map(|(i, e)| mean_line(e, c, Some(label(e)), series_colour(i), stroke, divisor(e)))
        .collect()
}

fn by_rho(e: &Ensemble) -> String {
    format!("ρ = {}", e.spec.params.density())
}

fn by_beta(e: &Ensemble) -> String {
    format!("β = {}", e.spec.params.beta)
}

fn by_nc(e: &Ensemble) -> String {
    format!("n_c = {}", e.spec.params.n_c)
}

fn one(_: &Ensemble) -> f64 {
    1.0
}

fn per_n0(e: &Ensemble) -> f64 {
    e.spec.params.n0 as f64
}

/// The largest cluster of `cells` whose window fits in a third of the
/// lattice, framed with a margin of 2 sites.
fn zoom(l: usize, cells: &[SnapshotCell]) -> Option<crate::io::snapshot::Window> {
    let mut sizes: std::collections::HashMap<u32, usize> = Default::default();
    for c in cells {
        *sizes.entry(c.cluster).or_default() += 1;
    }
    let mut by_size: Vec<(u32, usize)> = sizes.into_iter().collect();
    by_size.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(&b.0)));
    by_size
        .into_iter()
        .filter_map(|(id, _)| cluster_window(l, cells, id, 2))
        .find(|w| w.side as usize <= l / 3)
}

/// Snapshot panels of `e` at its snapshot times, insets zooming into one
/// aggregate in the panels `zoomed` (indices).
fn snapshots(e: &Ensemble, zoomed: &[usize]) -> Vec<Panel> {
    let l = e.spec.params.l;
    e.snapshots
        .iter()
        .enumerate()
        .map(|(i, (t, cells))| {
            let window = if zoomed.contains(&i) {
                zoom(l, cells)
            } else {
                None
            };
            let mut p = Panel {
                letter: Some((b'a' + i as u8) as char),
                title: format!("T = {t}"),
                subtitle: vec![format!("{} clusters; replica 0", count_clusters(cells))],
                body: Body::Lattice(LatticeView {
                    l,
                    cells: cells.clone(),
                    window: None,
                    frame: window,
                }),
                insets: Vec::new(),
            };
            if let Some(w) = window {
                p.insets.push(Inset {
                    title: "zoom".to_owned(),
                    body: Body::Lattice(LatticeView {
                        l,
                        cells: cells.clone(),
                        window: Some(w),
                        frame: None,
                    }),
                    fraction: 0.36,
                });
            }
            p
        })
        .collect()
}

fn count_clusters(cells: &[SnapshotCell]) -> usize {
    let mut ids: Vec<u32> = cells.iter().map(|c| c.cluster).collect();
    ids.sort_unstable();
    ids.dedup();
    ids.len()
}

fn snapshot_figure(stem: &str, title: &str, e: &Ensemble, zoomed: &[usize]) -> Option<Figure> {
    if e.snapshots.is_empty() {
        return None;
    }
    let p = &e.spec.params;
    Some(Figure {
        stem: stem.to_owned(),
        title: Some(title.to_owned()),
        notes: vec![format!(
            "L = {}, N0 = {}, β = {}, n_c = {}, {} deposition, {} engine. Each cluster in its colour; mobile clusters (n < n_c) light; aggregates outlined in the zooms.",
            p.l,
            p.n0,
            p.beta,
            p.n_c,
            super::plan::deposition_name(p.deposition),
            e.spec.engine
        )],
        panels: snapshots(e, zoomed),
        columns: 3,
        panel_size: LATTICE_PANEL,
    })
}

/// Every figure of the reproduction.
pub fn figures(a: &Analysis) -> Vec<Figure> {
    let e = |n: &str| a.ensemble(n);
    let mut out = Vec::new();
    out.extend(snapshot_figure(
        "fig2-diffusion",
        "Fig. 2: aggregation by diffusion alone (β = 0)",
        e("diffusion-nc10"),
        &[2],
    ));
    out.extend(snapshot_figure(
        "fig3-rolling",
        "Fig. 3: aggregation with rolling (β = 0.05)",
        e("beta-0.05"),
        &[1, 2],
    ));
    out.push(fig4(a));
    out.push(fig5(a));
    out.push(fig6(a));
    out.push(fig7(a));
    out.push(dimension_figure(a));
    out.push(critical_size_figure(a));
    out.push(high_density_figure(a));
    out.push(engines_figure(a));
    out
}

/// Eq. 3 inside its window (dotted) and the plateau model (long dashes) of
/// the ensemble `name`.
fn n_theory(a: &Analysis, name: &str, colour: RGBColor, divisor: f64) -> Vec<Line> {
    let mut out = Vec::new();
    if let Some(grid) = &a.fit(name).theory {
        for (column, stroke) in [
            ("clusters", Stroke::Dotted),
            ("clusters_plateau", Stroke::LongDash),
        ] {
            if let Some((_, v)) = grid.columns.iter().find(|(n, _)| n == column) {
                let mut line = Line::new(None, colour, stroke);
                line.points = grid
                    .t
                    .iter()
                    .zip(v)
                    .map(|(&t, &v)| (t, v / divisor))
                    .collect();
                out.push(line);
            }
        }
    }
    out
}

fn fig4(a: &Analysis) -> Figure {
    let mut panels = Vec::new();
    for (i, (suffix, dep)) in [("", "uniform"), ("-nt", "non-touching")]
        .into_iter()
        .enumerate()
    {
        let low = a.ensemble(&format!("density-500{suffix}"));
        let mut lines = vec![mean_line(
            low,
            Column::Clusters,
            Some("simulation".to_owned()),
            BLACK,
            Stroke::Solid,
            1.0,
        )];
        lines.extend(n_theory(a, &low.spec.name, RGBColor(214, 39, 40), 1.0));
        let window = a
            .fit(&low.spec.name)
            .report
            .as_ref()
            .map_or(String::new(), |r| {
                format!(
                    "Eq. 3 fitted on t in [0, {}]: K = {:.3e}",
                    r.k.data.window.1, r.k.k
                )
            });
        let mut sub = subtitle(&[low]);
        sub.push(window);
        panels.push(panel(
            (b'a' + 2 * i as u8) as char,
            &format!("N(t), ρ = 0.0125, {dep} deposition"),
            sub,
            chart(
                T,
                AxisSpec::new("N (clusters)", Scale::Log),
                lines,
                vec![
                    ("Eq. 3 fit (inside its window)".to_owned(), Stroke::Dotted),
                    ("plateau model (our addition)".to_owned(), Stroke::LongDash),
                ],
            ),
        ));
        let list: Vec<&Ensemble> = ["density-500", "density-1000", "density-2000"]
            .iter()
            .map(|n| a.ensemble(&format!("{n}{suffix}")))
            .collect();
        panels.push(panel(
            (b'b' + 2 * i as u8) as char,
            &format!("N(t)/N0 for three densities, {dep} deposition"),
            subtitle(&list),
            chart(
                T,
                AxisSpec::new("N / N0", Scale::Log),
                family(&list, Column::Clusters, by_rho, Stroke::Solid, per_n0),
                Vec::new(),
            ),
        ));
    }
    figure(
        "fig4-clusters",
        "Fig. 4: number of clusters",
        panels,
        2,
        vec!["Top row: the model's default deposition (cells that touch are one cluster at t = 0); bottom row: non-touching deposition, N(0) = N0.".to_owned()],
    )
}

fn fig5(a: &Analysis) -> Figure {
    let dens = ensembles(a, &["density-500", "density-1000", "density-2000"]);
    let mut left = panels_of(
        &dens,
        by_rho,
        &[(
            "Mean aggregate area A_P, three densities",
            Column::AreaPerimeter,
            "A_P (lattice sites)",
            Scale::Linear,
            one,
        )],
    )
    .remove(0);
    let b05 = a.ensemble("beta-0.05");
    for (k, (t, cells)) in b05.snapshots.iter().enumerate().skip(1) {
        if let Some(w) = zoom(b05.spec.params.l, cells) {
            left.insets.push(Inset {
                title: format!(
                    "{} at T = {t}",
                    if k == 1 { "irregular" } else { "compact" }
                ),
                body: Body::Lattice(LatticeView {
                    l: b05.spec.params.l,
                    cells: cells.clone(),
                    window: Some(w),
                    frame: None,
                }),
                fraction: 0.26,
            });
        }
    }
    let betas = ensembles(a, &["beta-0.0005", "beta-0.005", "beta-0.05"]);
    let mut lines = family(&betas, Column::AreaPerimeter, by_beta, Stroke::Solid, one);
    for (i, curve) in a.beta.joint_curves.iter().enumerate() {
        let mut l = Line::new(None, series_colour(i), Stroke::Dotted);
        l.points = curve.clone();
        lines.push(l);
    }
    for (i, curve) in a.beta.paper_curves.iter().enumerate() {
        let mut l = Line::new(None, series_colour(i), Stroke::Dashed);
        l.points = curve.clone();
        lines.push(l);
    }
    let mut sub = subtitle(&betas);
    if let Some(Ok(j)) = a.beta.methods.get(1) {
        let taus: Vec<String> = j
            .beta
            .iter()
            .zip(&j.tau_c)
            .map(|(b, t)| format!("{b}: {t:.0}"))
            .collect();
        sub.push(format!(
            "joint Eq. 4 fit, tau_c (sweeps) per β: {}",
            taus.join(", ")
        ));
    }
    let right = panel(
        'b',
        "Mean aggregate area A_P, three rolling coefficients",
        sub,
        chart(
            T,
            AxisSpec::new("A_P (lattice sites)", Scale::Linear),
            lines,
            vec![
                (
                    "Eq. 4, simulated N(t), one rate (joint fit)".to_owned(),
                    Stroke::Dotted,
                ),
                (
                    "Eq. 4, Eq. 3's N(t), K fixed (the paper's)".to_owned(),
                    Stroke::Dashed,
                ),
            ],
        ),
    );
    figure(
        "fig5-area",
        "Fig. 5: evolution of the aggregate area",
        vec![left, right],
        2,
        vec![format!(
            "A_P = P²/(4π), mean over aggregates, drawn where the replicas hold ≥ {MIN_AGGREGATES} aggregates together. Insets of (a): the largest aggregate of Fig. 3's replica 0."
        )],
    )
}

fn fig6(a: &Analysis) -> Figure {
    let dens = ensembles(a, &["density-500", "density-1000", "density-2000"]);
    let c_r = |title| {
        [(
            title,
            Column::Bonds,
            "C_r (bonds per aggregate)",
            Scale::Linear,
            one as fn(&Ensemble) -> f64,
        )]
    };
    let mut left = panels_of(&dens, by_rho, &c_r("Compactness C_r, three densities")).remove(0);
    left.insets.push(Inset {
        title: "C_nr = C_r/(n − 1)".to_owned(),
        body: Body::Chart(Chart {
            x: AxisSpec::new("t", Scale::Log),
            y: AxisSpec::new("C_nr", Scale::Linear),
            lines: family(&dens, Column::BondsNormalized, by_rho, Stroke::Solid, one),
            key: Vec::new(),
            legend: false,
        }),
        fraction: 0.42,
    });
    let betas = ensembles(a, &["beta-0.0005", "beta-0.005", "beta-0.05"]);
    let mut right = panels_of(
        &betas,
        by_beta,
        &c_r("Compactness C_r, three rolling coefficients"),
    )
    .remove(0);
    right.letter = Some('b');
    figure(
        "fig6-compactness",
        "Fig. 6: compactness of the aggregates",
        vec![left, right],
        2,
        Vec::new(),
    )
}

fn fig7(a: &Analysis) -> Figure {
    let betas = ensembles(a, &["beta-0.0005", "beta-0.005", "beta-0.05"]);
    let mut lines = Vec::new();
    for (i, e) in betas.iter().enumerate() {
        lines.push(curve_line(
            &d_ens_curve(e, D_MIN_CLUSTERS),
            Some(by_beta(e)),
            series_colour(i),
            Stroke::Solid,
        ));
        lines.push(mean_line(
            e,
            Column::DMr,
            None,
            series_colour(i),
            Stroke::Dashed,
            1.0,
        ));
    }
    let p = panel(
        'a',
        "Fractal dimension of the aggregates",
        subtitle(&betas),
        chart(
            T,
            AxisSpec {
                label: "D".to_owned(),
                scale: Scale::Linear,
                limits: Some((1.0, 2.2)),
            },
            lines,
            vec![
                (
                    "D_ens: Rg ~ n^(1/D) across clusters".to_owned(),
                    Stroke::Solid,
                ),
                (
                    "D_mr: mass-radius, mean over aggregates".to_owned(),
                    Stroke::Dashed,
                ),
            ],
        ),
    );
    figure(
        "fig7-fractal-dimension",
        "Fig. 7: fractal dimension",
        vec![p],
        1,
        vec![format!(
            "D_ens: mean over the replicas whose fit used ≥ {D_MIN_CLUSTERS} clusters (n ≥ n_min = n_c), where at least half the replicas qualify. DLA: D = {D_DLA}."
        )],
    )
}

fn dimension_figure(a: &Analysis) -> Figure {
    let mut panels = Vec::new();
    for (i, name) in ["beta-0.05", "beta-0.005"].into_iter().enumerate() {
        let e = a.ensemble(name);
        let mut lines = vec![curve_line(
            &d_ens_curve(e, D_MIN_CLUSTERS),
            Some("D_ens (replica mean)".to_owned()),
            BLACK,
            Stroke::Dashed,
        )];
        if let Some(bands) = a.bands.get(name) {
            for (j, (label, curve)) in bands.iter().enumerate() {
                let stroke = if j == bands.len() - 1 {
                    Stroke::Dotted
                } else {
                    Stroke::Solid
                };
                let mut line = curve_line(curve, Some(label.clone()), series_colour(j), stroke);
                line.markers = true;
                lines.push(line);
            }
        }
        panels.push(panel(
            (b'a' + i as u8) as char,
            &format!("D by size band, β = {}", e.spec.params.beta),
            subtitle(&[e]),
            chart(
                T,
                AxisSpec {
                    label: "D".to_owned(),
                    scale: Scale::Linear,
                    limits: Some((1.0, 2.4)),
                },
                lines,
                Vec::new(),
            ),
        ));
    }
    let e = a.ensemble("beta-0.05");
    let mut lines = Vec::new();
    let times: Vec<u64> = {
        let want = [10u64, 400, 10000].map(|t| a.plan.size.time(t));
        want.iter()
            .filter_map(|&w| {
                e.shapes
                    .iter()
                    .map(|(t, _)| *t)
                    .min_by_key(|t| t.abs_diff(w))
            })
            .collect()
    };
    for (i, t) in times.iter().enumerate() {
        if let Some((_, shapes)) = e.shapes.iter().find(|(s, _)| s == t) {
            let mut line = Line::new(Some(format!("t = {t}")), series_colour(i), Stroke::Solid);
            line.points = rg_by_size(shapes, 3);
            line.markers = true;
            lines.push(line);
        }
    }
    // Reference slopes through Rg = 1.2 at n = 10.
    for (d, stroke, label) in [
        (2.0, Stroke::Dashed, "Rg ∝ n^(1/2), compact"),
        (D_DLA, Stroke::Dotted, "Rg ∝ n^(1/1.71), DLA"),
    ] {
        let mut line = Line::new(Some(label.to_owned()), BLACK, stroke);
        line.points = [10.0, 300.0]
            .iter()
            .map(|&n: &f64| (n, 1.2 * (n / 10.0).powf(1.0 / d)))
            .collect();
        lines.push(line);
    }
    let scatter = panel(
        'c',
        "Mean Rg against size, β = 0.05",
        vec!["clusters of all replicas pooled; sizes with ≥ 3 clusters".to_owned()],
        Body::Chart(Chart {
            x: AxisSpec::new("n (cells)", Scale::Log),
            y: AxisSpec::new("mean Rg (sites)", Scale::Log),
            lines,
            key: Vec::new(),
            legend: true,
        }),
    );
    panels.push(scatter);
    figure(
        "fig-dimension-bands",
        "Why D_ens dips: a slope across a mixed population",
        panels,
        3,
        vec![format!(
            "(a), (b): D from ln Rg against ln n over the clusters of one size band, all replicas pooled (≥ {} clusters a point); dotted: all n ≥ n_min pooled. (c): mean Rg against n at three times; where it rises faster than the DLA line, the slope across sizes gives a D below that of any one aggregate.",
            super::dimension::MIN_POOLED
        )],
    )
}

/// The ensembles `names` of `a`.
fn ensembles<'a>(a: &'a Analysis, names: &[&str]) -> Vec<&'a Ensemble> {
    names.iter().map(|n| a.ensemble(n)).collect()
}

/// One panel of a family of ensembles: title, column, value axis label and
/// scale, and what the values are divided by.
type PanelOf = (
    &'static str,
    Column,
    &'static str,
    Scale,
    fn(&Ensemble) -> f64,
);

/// Panels (a), (b), ... of `list` labelled by `label`, one per entry of
/// `specs`.
fn panels_of(list: &[&Ensemble], label: fn(&Ensemble) -> String, specs: &[PanelOf]) -> Vec<Panel> {
    specs
        .iter()
        .enumerate()
        .map(|(i, &(title, column, y, scale, divisor))| {
            panel(
                (b'a' + i as u8) as char,
                title,
                subtitle(list),
                chart(
                    T,
                    AxisSpec::new(y, scale),
                    family(list, column, label, Stroke::Solid, divisor),
                    Vec::new(),
                ),
            )
        })
        .collect()
}

fn critical_size_figure(a: &Analysis) -> Figure {
    let list = ensembles(a, &["diffusion-nc10", "diffusion-nc20", "diffusion-nc30"]);
    let panels = panels_of(
        &list,
        by_nc,
        &[
            ("N(t)", Column::Clusters, "N (clusters)", Scale::Log, one),
            (
                "Mean aggregate size",
                Column::Size,
                "n (cells)",
                Scale::Linear,
                one,
            ),
            (
                "Normalised compactness C_nr",
                Column::BondsNormalized,
                "C_nr",
                Scale::Linear,
                one,
            ),
        ],
    );
    figure(
        "fig-critical-size",
        "Diffusion alone with n_c = 10, 20, 30 (text of Sec. 3.1)",
        panels,
        3,
        Vec::new(),
    )
}

fn high_density_figure(a: &Analysis) -> Figure {
    let list = ensembles(a, &["density-2000", "density-10000"]);
    let panels = panels_of(
        &list,
        by_rho,
        &[
            ("N(t)/N0", Column::Clusters, "N / N0", Scale::Log, per_n0),
            (
                "Mean aggregate size",
                Column::Size,
                "n (cells)",
                Scale::Log,
                one,
            ),
            (
                "Normalised compactness C_nr",
                Column::BondsNormalized,
                "C_nr",
                Scale::Linear,
                one,
            ),
        ],
    );
    figure(
        "fig-high-density",
        "N0 = 10000 against N0 = 2000 (text of Sec. 3.2)",
        panels,
        3,
        vec!["Means over aggregates leave out aggregates that wrap around the torus (counted in `spanning`).".to_owned()],
    )
}

fn engines_figure(a: &Analysis) -> Figure {
    let mut panels = Vec::new();
    let t_end = a
        .ensemble("sweep-beta-0.05")
        .t()
        .last()
        .copied()
        .unwrap_or(1e4);
    for (i, (c, title, y)) in [
        (Column::Clusters, "N(t)", "N (clusters)"),
        (
            Column::AreaPerimeter,
            "Mean aggregate area A_P",
            "A_P (lattice sites)",
        ),
        (
            Column::BondsNormalized,
            "Normalised compactness C_nr",
            "C_nr",
        ),
    ]
    .into_iter()
    .enumerate()
    {
        let mut lines = Vec::new();
        for (j, b) in ["0.0005", "0.005", "0.05"].iter().enumerate() {
            let kmc = a.ensemble(&format!("beta-{b}"));
            let sweep = a.ensemble(&format!("sweep-beta-{b}"));
            let mut k = mean_line(
                kmc,
                c,
                Some(format!("β = {b}")),
                series_colour(j),
                Stroke::Solid,
                1.0,
            );
            let keep = |p: &(f64, f64)| p.0 <= t_end;
            k.points.retain(keep);
            k.band.retain(|p| p.0 <= t_end);
            lines.push(k);
            lines.push(mean_line(
                sweep,
                c,
                None,
                series_colour(j),
                Stroke::Dashed,
                1.0,
            ));
        }
        let list = ensembles(
            a,
            &[
                "beta-0.0005",
                "beta-0.005",
                "beta-0.05",
                "sweep-beta-0.0005",
                "sweep-beta-0.005",
                "sweep-beta-0.05",
            ],
        );
        let sub = subtitle(&list);
        panels.push(panel(
            (b'a' + i as u8) as char,
            title,
            sub,
            chart(
                T,
                AxisSpec::new(
                    y,
                    if c == Column::Clusters {
                        Scale::Log
                    } else {
                        Scale::Linear
                    },
                ),
                lines,
                vec![
                    ("kmc (event-driven)".to_owned(), Stroke::Solid),
                    ("sweep (the paper's algorithm)".to_owned(), Stroke::Dashed),
                ],
            ),
        ));
    }
    figure(
        "fig-engines",
        "Figs. 3 and 5b with both engines",
        panels,
        3,
        Vec::new(),
    )
}
