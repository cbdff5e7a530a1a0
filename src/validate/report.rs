//! Reports of a suite run: `summary.json` (INTERFACE.md), `tests.csv` (every
//! test), `report.md` (tables and figures) and `figures/*.png`.
//!
//! `summary.json` holds one entry per faithful comparison (`comparisons`)
//! and one per control (`controls`), each with `name` and `pass` or
//! `rejected` as INTERFACE.md requires, plus the levels, bounds, effect sizes
//! (relative differences of means) and p-values of its most significant
//! tests. `tests.csv` has one row per test of every comparison, control
//! comparisons included.
//!
//! Figures: one PNG per faithful comparison (and per control, for its first
//! comparison): a grid with one panel per observable, both engines' means
//! against time with bands of one standard error, on a logarithmic time
//! axis; for strict comparisons also one row of panels against the number
//! of accepted actions. PNGs are 8-bit indexed (a colour cube and grey
//! levels) to keep the committed report small. Text
//! uses the crate's embedded font ([`crate::io::plot`]); no system font is
//! needed.
//!
//! Cost: linear in the number of tests; drawing a figure takes a few tens
//! of milliseconds.

use super::compare::{Band, Comparison, TEST_KINDS, Test, TestKind};
use super::{BOUND_FROM, BOUNDS, CUMULATIVE, EQUAL_FROM, SuiteResult, order_name};
use crate::io::style::{FONT, ensure_font, format_tick as tick, series_colour};
use plotters::coord::Shift;
use plotters::prelude::*;
use serde_json::json;
use std::fmt::Write as _;
use std::fs;
use std::path::{Path, PathBuf};

/// Font family registered by [`crate::io::plot`].

/// Failure writing a report; names the file.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// A file could not be written.
    #[error("writing {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// A figure could not be drawn or encoded.
    #[error("drawing {path}: {message}")]
    Figure {
        /// The file.
        path: PathBuf,
        /// Why.
        message: String,
    },
}

/// Where and how a suite was run, for the report's header.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct RunInfo {
    /// `git rev-parse HEAD` of the checkout, when known.
    pub commit: Option<String>,
    /// Whether the checkout had uncommitted changes to tracked files.
    pub dirty: Option<bool>,
    /// The command line.
    pub command: String,
    /// Worker threads (0 = rayon's default).
    pub threads: usize,
    /// Crate version.
    pub version: String,
}

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> ReportError + '_ {
    move |source| ReportError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// A file-name-safe version of a comparison name.
pub fn slug(name: &str) -> String {
    let s: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '.' || c == '-' {
                c
            } else {
                '_'
            }
        })
        .collect();
    s.split('_')
        .filter(|p| !p.is_empty())
        .collect::<Vec<_>>()
        .join("_")
}

/// Finite f64 for JSON (serde_json writes NaN and infinities as null).
fn num(x: f64) -> serde_json::Value {
    if x.is_finite() {
        json!(x)
    } else {
        serde_json::Value::Null
    }
}

fn test_json(t: &Test) -> serde_json::Value {
    json!({
        "kind": t.kind.name(),
        "observable": t.observable,
        "at": t.at,
        "axis": if t.kind.by_events() { "accepted_actions" } else { "t" },
        "reference_mean": num(t.reference_mean),
        "candidate_mean": num(t.candidate_mean),
        "rel_diff": num(t.rel_diff),
        "z": num(t.z),
        "p_value": num(t.p_value),
        "p_holm": num(t.p_holm),
        "rejected": t.rejected,
    })
}

/// The most significant tests of a comparison (smallest raw p first).
fn top_tests(c: &Comparison, k: usize) -> Vec<&Test> {
    let mut v: Vec<&Test> = c.tests.iter().collect();
    v.sort_by(|a, b| a.p_value.total_cmp(&b.p_value));
    v.truncate(k);
    v
}

/// The largest |relative difference of means| of `name` at t >= BOUND_FROM,
/// as (t, relative difference, its standard error).
pub fn largest_rel_diff(c: &Comparison, name: &str) -> Option<(f64, f64, f64)> {
    c.series
        .get(name)?
        .iter()
        .filter(|p| p.0 >= BOUND_FROM as f64)
        .map(|&(t, rm, rs, cm, cs)| {
            let scale = 0.5 * (rm.abs() + cm.abs());
            let rel = if scale > 0.0 { (cm - rm) / scale } else { 0.0 };
            let se = if scale > 0.0 {
                rs.hypot(cs) / scale
            } else {
                0.0
            };
            (t, rel, se)
        })
        .max_by(|a, b| a.1.abs().total_cmp(&b.1.abs()))
}

fn comparison_json(c: &Comparison) -> serde_json::Value {
    let max = c
        .max_rel_diff
        .as_ref()
        .map(|(o, t, r, se)| json!({"observable": o, "t": t, "rel_diff": num(*r), "se": num(*se)}));
    let mut max_per_observable = serde_json::Map::new();
    for name in c.series.keys() {
        if let Some((t, r, se)) = largest_rel_diff(c, name) {
            max_per_observable.insert(
                name.clone(),
                json!({"t": t, "rel_diff": num(r), "se": num(se)}),
            );
        }
    }
    json!({
        "name": c.name,
        "pass": c.pass,
        "case": c.case,
        "description": c.description,
        "reference": c.reference,
        "candidate": c.candidate,
        "agreement": c.agreement,
        "replicas": [c.replicas.0, c.replicas.1],
        "alpha": c.alpha,
        "tests": c.n_tests,
        "rejected": c.n_rejected,
        "by_kind": c.by_kind,
        "min_p_holm": num(c.min_p_holm),
        "max_rel_diff": max,
        "max_rel_diff_by_observable": max_per_observable,
        "most_significant": top_tests(c, 3).into_iter().map(test_json).collect::<Vec<_>>(),
        "notes": c.notes,
        "wall_seconds": c.wall_seconds,
    })
}

/// The contents of `summary.json`.
pub fn summary(result: &SuiteResult, info: &RunInfo) -> serde_json::Value {
    let suite = &result.suite;
    let controls: Vec<serde_json::Value> = result
        .control_summaries()
        .into_iter()
        .map(|s| {
            let mut v = serde_json::to_value(&s).expect("control summaries serialize");
            v["cases"] = s
                .cases
                .iter()
                .map(|(name, rej, n_rej, n, p, most)| {
                    json!({"name": name, "rejected": rej, "tests_rejected": n_rej, "tests": n,
                           "min_p_holm": num(*p), "most_significant": most})
                })
                .collect();
            v
        })
        .collect();
    json!({
        "suite": suite.name,
        "ok": result.ok(),
        "alpha_suite": suite.alpha,
        "alpha_per_comparison": suite.alpha_comparison(),
        "bounds": BOUNDS,
        "equality_from_t_bounded": EQUAL_FROM,
        "cumulative_bound_only": CUMULATIVE,
        "cases": suite.cases.iter().map(|c| json!({
            "name": c.name, "description": c.describe(), "replicas": c.replicas,
            "orders": c.orders.iter().map(|(o, _)| order_name(*o)).collect::<Vec<_>>(),
            "dist_times": c.dist_times, "accepted_action_thresholds": c.thresholds(),
            "clock_test": c.clock_test,
            "controls": c.controls.iter().map(|x| x.name()).collect::<Vec<_>>(),
        })).collect::<Vec<_>>(),
        "run": info,
        "wall_seconds": result.wall_seconds,
        "comparisons": result.comparisons.iter().map(comparison_json).collect::<Vec<_>>(),
        "controls": controls,
    })
}

/// A number for `tests.csv`: 7 significant digits, empty for NaN.
fn csv_num(x: f64) -> String {
    if x.is_nan() {
        String::new()
    } else if x == 0.0 || !x.is_finite() {
        format!("{x}")
    } else if (1e-4..1e9).contains(&x.abs()) {
        let digits = (6 - x.abs().log10().floor() as i32).max(0) as usize;
        let s = format!("{x:.digits$}");
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    } else {
        format!("{x:.6e}")
    }
}

/// `tests.csv`: one row per test of every comparison.
pub fn tests_csv(result: &SuiteResult) -> String {
    let mut s = String::from(
        "comparison,control,kind,observable,at,reference_mean,reference_se,candidate_mean,candidate_se,\
         rel_diff,z,statistic,p_value,p_holm,rejected,ks_p,sd_ratio,df,design_effect\n",
    );
    for c in result.comparisons.iter().chain(&result.controls) {
        for t in &c.tests {
            let _ = writeln!(
                s,
                "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
                c.name,
                c.control.map_or("", |x| x.name()),
                t.kind.name(),
                t.observable,
                t.at,
                csv_num(t.reference_mean),
                csv_num(t.reference_se),
                csv_num(t.candidate_mean),
                csv_num(t.candidate_se),
                csv_num(t.rel_diff),
                csv_num(t.z),
                csv_num(t.statistic),
                csv_num(t.p_value),
                csv_num(t.p_holm),
                t.rejected,
                t.ks_p.map_or(String::new(), csv_num),
                t.sd_ratio.map_or(String::new(), csv_num),
                t.df.map_or(String::new(), |d| d.to_string()),
                t.design_effect.map_or(String::new(), csv_num),
            );
        }
    }
    s
}

fn pct(x: f64) -> String {
    if x.is_finite() {
        format!("{:+.2}%", 100.0 * x)
    } else {
        "-".into()
    }
}

fn sci(x: f64) -> String {
    if x.is_finite() {
        format!("{x:.1e}")
    } else {
        "-".into()
    }
}

fn pass_word(ok: bool) -> &'static str {
    if ok { "pass" } else { "**FAIL**" }
}

/// Table of mean differences against time: one row per time, one column per
/// observable, cell "relative difference (z)"; rejected tests in bold.
fn z_table(out: &mut String, c: &Comparison) {
    let names: Vec<&String> = c.series.keys().collect();
    if names.is_empty() {
        return;
    }
    let mut times: Vec<f64> = c
        .series
        .values()
        .flatten()
        .map(|p| p.0)
        .filter(|&t| t >= 1.0)
        .collect();
    times.sort_by(f64::total_cmp);
    times.dedup();
    let _ = writeln!(
        out,
        "| t |{}|",
        names
            .iter()
            .map(|n| format!(" {n} "))
            .collect::<Vec<_>>()
            .join("|")
    );
    let _ = writeln!(
        out,
        "|---:|{}|",
        names.iter().map(|_| "---:").collect::<Vec<_>>().join("|")
    );
    for t in times {
        let mut row = format!("| {t} |");
        for n in &names {
            let cell = c.series[*n]
                .iter()
                .find(|p| p.0 == t)
                .map(|&(_, rm, rs, cm, cs)| {
                    let scale = 0.5 * (rm.abs() + cm.abs());
                    let rel = if scale > 0.0 { (cm - rm) / scale } else { 0.0 };
                    let se = rs.hypot(cs);
                    let z = if se > 0.0 { (cm - rm) / se } else { 0.0 };
                    let rejected = c.tests.iter().any(|x| {
                        x.rejected && !x.kind.by_events() && x.observable == **n && x.at as f64 == t
                    });
                    let text = format!("{} ({:+.1})", pct(rel), z);
                    if rejected {
                        format!("**{text}**")
                    } else {
                        text
                    }
                });
            let _ = write!(row, " {} |", cell.unwrap_or_else(|| "-".into()));
        }
        let _ = writeln!(out, "{row}");
    }
}

/// Table of the distribution, size-distribution and event-count tests.
fn other_tests_table(out: &mut String, c: &Comparison) {
    let rows: Vec<&Test> = c
        .tests
        .iter()
        .filter(|t| !matches!(t.kind, TestKind::Mean | TestKind::Bound))
        .collect();
    if rows.is_empty() {
        return;
    }
    let _ = writeln!(
        out,
        "| test | observable | at | rel. diff of means | sd ratio | z / T | p | KS p | Holm p | |\n|---|---|---:|---:|---:|---:|---:|---:|---:|---|"
    );
    for t in rows {
        let at = if t.kind.by_events() {
            format!("K = {}", t.at)
        } else {
            format!("t = {}", t.at)
        };
        let _ = writeln!(
            out,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            t.kind.name(),
            t.observable,
            at,
            pct(t.rel_diff),
            t.sd_ratio.map_or("-".into(), |r| format!("{r:.3}")),
            if t.z.is_finite() {
                format!("{:+.2}", t.z)
            } else {
                "-".into()
            },
            sci(t.p_value),
            t.ks_p.map_or("-".into(), sci),
            sci(t.p_holm),
            if t.rejected { "**rejected**" } else { "" },
        );
    }
}

fn bound_lines(out: &mut String, c: &Comparison) {
    let bounds: Vec<&Test> = c
        .tests
        .iter()
        .filter(|t| t.kind == TestKind::Bound)
        .collect();
    if bounds.is_empty() {
        return;
    }
    let _ = writeln!(
        out,
        "Bounds on the relative difference of means: largest measured value, its standard error, and the bound test:\n"
    );
    let _ = writeln!(
        out,
        "| observable | bound | from t | largest measured | at t | se | bound-test Holm p |\n|---|---:|---:|---:|---:|---:|---:|"
    );
    for b in BOUNDS {
        let of: Vec<&&Test> = bounds
            .iter()
            .filter(|t| t.observable == b.observable)
            .collect();
        let Some(worst) = of
            .iter()
            .max_by(|a, b| a.rel_diff.abs().total_cmp(&b.rel_diff.abs()))
        else {
            continue;
        };
        let min_p = of.iter().map(|t| t.p_holm).fold(1.0, f64::min);
        let _ = writeln!(
            out,
            "| {} | {:.0}% | {} | {} | {} | {:.2}% | {} |",
            b.observable,
            100.0 * b.bound,
            b.from,
            pct(worst.rel_diff),
            worst.at,
            100.0 * super::compare::rel_se(worst),
            sci(min_p)
        );
    }
    let _ = writeln!(out);
}

/// `report.md`, referring to the figures under `figures/`.
pub fn markdown(result: &SuiteResult, info: &RunInfo, figures: &[(String, Vec<String>)]) -> String {
    let suite = &result.suite;
    let mut out = String::new();
    let _ = writeln!(out, "# Validation report: `{}` suite\n", suite.name);
    let _ = writeln!(
        out,
        "- Result: **{}** ({} of {} comparisons pass; {} of {} controls rejected)",
        if result.ok() { "OK" } else { "FAILED" },
        result.comparisons.iter().filter(|c| c.pass).count(),
        result.comparisons.len(),
        result
            .control_summaries()
            .iter()
            .filter(|c| c.rejected)
            .count(),
        result.control_summaries().len()
    );
    let _ = writeln!(
        out,
        "- Commit: `{}`{}",
        info.commit.as_deref().unwrap_or("unknown"),
        match info.dirty {
            Some(true) => " (with uncommitted changes)",
            Some(false) => " (clean)",
            None => "",
        }
    );
    let _ = writeln!(
        out,
        "- Command: `{}` (threads: {}, crate {})",
        info.command, info.threads, info.version
    );
    let _ = writeln!(
        out,
        "- Run time: {:.0} s ({:.1} min)",
        result.wall_seconds,
        result.wall_seconds / 60.0
    );
    let _ = writeln!(
        out,
        "- Levels: family-wise alpha {} for the whole suite; Holm-Bonferroni inside each comparison at alpha / {} = {:.2e}.",
        suite.alpha,
        suite.faithful_comparisons(),
        suite.alpha_comparison()
    );
    let _ = writeln!(
        out,
        "- Strict comparisons (kmc vs `random` order): equality of means (Welch), of per-replica distributions \
         (Anderson-Darling; KS shown), of pooled cluster sizes (chi-square, Rao-Scott corrected) at t >= 1, and \
         the same by number of accepted actions."
    );
    let _ = writeln!(
        out,
        "- Bounded comparisons (kmc vs `cells` / `clusters` order): the same equality tests from t >= {EQUAL_FROM} \
         (cumulative counts {CUMULATIVE:?} excluded), plus one-sided tests that the relative difference of means \
         exceeds its bound: {}.",
        BOUNDS
            .iter()
            .map(|b| format!(
                "{} {:.0}% from t = {}",
                b.observable,
                100.0 * b.bound,
                b.from
            ))
            .collect::<Vec<_>>()
            .join(", ")
    );
    let _ = writeln!(
        out,
        "- Effect size everywhere: relative difference of means (kmc - sweep) / mean of both.\n"
    );

    let _ = writeln!(out, "## Comparisons\n");
    let _ = writeln!(
        out,
        "| comparison | agreement | replicas | tests | rejected | min Holm p | N(t): largest rel. diff (t >= {BOUND_FROM}) | energy: largest rel. diff | result |\n|---|---|---:|---:|---:|---:|---|---|---|"
    );
    for c in &result.comparisons {
        let agreement = if c.agreement == super::Agreement::Strict {
            "strict"
        } else {
            "bounded"
        };
        let max = |name: &str| {
            largest_rel_diff(c, name).map_or("-".into(), |(t, r, se)| {
                format!("{} ± {:.2}% (t = {t})", pct(r), 100.0 * se)
            })
        };
        let _ = writeln!(
            out,
            "| {} | {agreement} | {} + {} | {} | {} | {} | {} | {} | {} |",
            c.name,
            c.replicas.0,
            c.replicas.1,
            c.n_tests,
            c.n_rejected,
            sci(c.min_p_holm),
            max("clusters"),
            max("energy"),
            pass_word(c.pass)
        );
    }

    let _ = writeln!(out, "\n## Positive controls\n");
    let kinds: Vec<&str> = TEST_KINDS
        .iter()
        .map(|k| k.name())
        .filter(|k| *k != "bound")
        .collect();
    let _ = writeln!(
        out,
        "| control | what is wrong | rejected | comparisons flagging | tests flagged |{}|\n|---|---|---|---:|---:|{}|",
        kinds
            .iter()
            .map(|k| format!(" {k} "))
            .collect::<Vec<_>>()
            .join("|"),
        kinds.iter().map(|_| "---:").collect::<Vec<_>>().join("|")
    );
    for s in result.control_summaries() {
        let cells: Vec<String> = kinds
            .iter()
            .map(|k| {
                s.by_kind
                    .get(*k)
                    .map_or("-".into(), |n| format!("{}/{}", n.rejected, n.tests))
            })
            .collect();
        let _ = writeln!(
            out,
            "| {} | {} | {} | {}/{} | {:.1}% |{}|",
            s.name,
            s.description,
            if s.rejected { "yes" } else { "**NO**" },
            s.comparisons_rejected,
            s.comparisons,
            100.0 * s.fraction_flagged,
            cells
                .iter()
                .map(|c| format!(" {c} "))
                .collect::<Vec<_>>()
                .join("|")
        );
    }
    let _ = writeln!(out, "\nMost significant test of each control comparison:\n");
    let _ = writeln!(
        out,
        "| comparison | rejected | tests rejected | most significant test |\n|---|---|---:|---|"
    );
    for c in &result.controls {
        let _ = writeln!(
            out,
            "| {} | {} | {}/{} | {} |",
            c.name,
            if c.pass { "no" } else { "yes" },
            c.n_rejected,
            c.n_tests,
            c.most_significant()
        );
    }
    for (name, files) in figures {
        if result.controls.iter().any(|c| &c.name == name) {
            for f in files {
                let _ = writeln!(out, "\n![{name}]({f})");
            }
        }
    }

    let _ = writeln!(out, "\n## Details per comparison\n");
    for c in &result.comparisons {
        let _ = writeln!(out, "### {}\n", c.name);
        let _ = writeln!(
            out,
            "{}. Reference `{}` ({} replicas), candidate `{}` ({} replicas). **{}**: {} of {} tests rejected, smallest Holm p = {}.\n",
            c.description,
            c.reference,
            c.replicas.0,
            c.candidate,
            c.replicas.1,
            pass_word(c.pass),
            c.n_rejected,
            c.n_tests,
            sci(c.min_p_holm)
        );
        if let Some((_, files)) = figures.iter().find(|(n, _)| n == &c.name) {
            for f in files {
                let _ = writeln!(out, "![{}]({f})\n", c.name);
            }
        }
        bound_lines(&mut out, c);
        let _ = writeln!(
            out,
            "Means: relative difference (kmc - sweep) and Welch z per time; bold where a test (equality or bound) at that time was rejected.\n"
        );
        z_table(&mut out, c);
        let _ = writeln!(out);
        other_tests_table(&mut out, c);
        if !c.notes.is_empty() {
            let _ = writeln!(out, "\nNotes:\n");
            for n in &c.notes {
                let _ = writeln!(out, "- {n}");
            }
        }
        let _ = writeln!(out);
    }
    out
}

/// (x, mean, standard error) of one curve.
type Point = (f64, f64, f64);

/// One panel: a title, the x-axis name and the band data.
struct Panel<'a> {
    title: &'a str,
    x_desc: &'a str,
    band: &'a Band,
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    panel: &Panel<'_>,
    labels: (&str, &str),
    legend: bool,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let pts: Vec<_> = panel.band.iter().filter(|p| p.0 > 0.0).copied().collect();
    if pts.is_empty() {
        return Ok(());
    }
    let (x0, x1) = pts
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
            (a.min(p.0), b.max(p.0))
        });
    let (x0, x1) = if x1 > x0 {
        (x0, x1)
    } else {
        (x0 / 2.0, x1 * 2.0)
    };
    let (mut y0, mut y1) = pts
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
            (
                a.min(p.1 - p.2).min(p.3 - p.4),
                b.max(p.1 + p.2).max(p.3 + p.4),
            )
        });
    if y1 <= y0 {
        y0 -= 1.0;
        y1 += 1.0;
    }
    let pad = 0.05 * (y1 - y0);
    let mut chart = ChartBuilder::on(area)
        .caption(panel.title, (FONT, 20))
        .margin(8)
        .x_label_area_size(36)
        .y_label_area_size(70)
        .build_cartesian_2d((x0..x1).log_scale(), (y0 - pad)..(y1 + pad))?;
    chart
        .configure_mesh()
        .x_desc(panel.x_desc)
        .label_style((FONT, 13))
        .axis_desc_style((FONT, 14))
        .x_label_formatter(&|v| tick(*v))
        .y_label_formatter(&|v| tick(*v))
        .bold_line_style(BLACK.mix(0.1))
        .light_line_style(BLACK.mix(0.03))
        .x_max_light_lines(0)
        .draw()?;
    let series: [(Vec<Point>, &str); 2] = [
        (pts.iter().map(|p| (p.0, p.1, p.2)).collect(), labels.0),
        (pts.iter().map(|p| (p.0, p.3, p.4)).collect(), labels.1),
    ];
    for (i, (s, _)) in series.iter().enumerate() {
        let colour = series_colour(i);
        let outline: Vec<(f64, f64)> = s
            .iter()
            .map(|&(t, m, e)| (t, m + e))
            .chain(s.iter().rev().map(|&(t, m, e)| (t, m - e)))
            .collect();
        chart.draw_series(std::iter::once(Polygon::new(
            outline,
            colour.mix(0.25).filled(),
        )))?;
    }
    for (i, (s, label)) in series.iter().enumerate() {
        let colour = series_colour(i);
        let style = colour.stroke_width(2);
        let anno = chart.draw_series(LineSeries::new(s.iter().map(|&(t, m, _)| (t, m)), style))?;
        if legend {
            anno.label(*label)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
        }
    }
    if legend {
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .label_font((FONT, 14))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK.mix(0.4))
            .draw()?;
    }
    Ok(())
}

/// Draws `panels` in a grid of `cols` columns into the PNG `path`.
fn grid_png(
    path: &Path,
    title: &str,
    labels: (&str, &str),
    panels: &[Panel<'_>],
    cols: usize,
) -> Result<(), ReportError> {
    let rows = panels.len().div_ceil(cols).max(1);
    let (w, h) = (400 * cols as u32, 300 * rows as u32 + 40);
    let mut pixels = vec![255u8; (w * h * 3) as usize];
    let fail = |e: String| ReportError::Figure {
        path: path.to_path_buf(),
        message: e,
    };
    {
        let root = BitMapBackend::with_buffer(&mut pixels, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| fail(e.to_string()))?;
        let root = root
            .titled(title, (FONT, 20))
            .map_err(|e| fail(e.to_string()))?;
        let areas = root.split_evenly((rows, cols));
        for (i, (area, panel)) in areas.iter().zip(panels).enumerate() {
            draw_panel(area, panel, labels, i == 0).map_err(|e| fail(e.to_string()))?;
        }
        root.present().map_err(|e| fail(e.to_string()))?;
    }
    encode_indexed_png(path, w, h, &pixels).map_err(|e| fail(e.to_string()))
}

/// Writes RGB pixels as an 8-bit indexed PNG: a 6 x 6 x 6 colour cube plus
/// 40 grey levels (for antialiased text), about a third of the size of RGB
/// for these figures at no visible loss.
fn encode_indexed_png(path: &Path, w: u32, h: u32, rgb: &[u8]) -> Result<(), png::EncodingError> {
    const GREYS: u32 = 40;
    let mut palette = Vec::with_capacity(3 * 256);
    for i in 0..216u32 {
        palette.extend([(i / 36) * 51, (i / 6 % 6) * 51, (i % 6) * 51].map(|c| c as u8));
    }
    for k in 0..GREYS {
        palette.extend([(k * 255 / (GREYS - 1)) as u8; 3]);
    }
    let index: Vec<u8> = rgb
        .chunks_exact(3)
        .map(|p| {
            let (r, g, b) = (p[0] as u32, p[1] as u32, p[2] as u32);
            if r.max(g).max(b) - r.min(g).min(b) < 12 {
                let grey = (r + g + b) / 3;
                (216 + (grey * (GREYS - 1) + 127) / 255) as u8
            } else {
                let q = |c: u32| (c * 5 + 127) / 255;
                (36 * q(r) + 6 * q(g) + q(b)) as u8
            }
        })
        .collect();
    let file = fs::File::create(path)?;
    let mut encoder = png::Encoder::new(std::io::BufWriter::new(file), w, h);
    encoder.set_color(png::ColorType::Indexed);
    encoder.set_depth(png::BitDepth::Eight);
    encoder.set_palette(palette);
    encoder.set_compression(png::Compression::High);
    let mut writer = encoder.write_header()?;
    writer.write_image_data(&index)?;
    writer.finish()
}

/// Writes the figures of comparison `c` into `dir/figures/` (against time,
/// and with `events` against accepted actions) and returns their paths
/// relative to `dir`.
fn comparison_figures(
    dir: &Path,
    c: &Comparison,
    events: bool,
) -> Result<Vec<String>, ReportError> {
    ensure_font();
    let labels = (c.reference.as_str(), c.candidate.as_str());
    let stem = slug(&c.name);
    let mut files = Vec::new();
    let panels: Vec<Panel<'_>> = c
        .series
        .iter()
        .map(|(name, band)| Panel {
            title: name,
            x_desc: "t (sweeps)",
            band,
        })
        .collect();
    if !panels.is_empty() {
        let rel = format!("figures/{stem}.png");
        grid_png(
            &dir.join(&rel),
            &format!("{} (mean ± 1 se)", c.name),
            labels,
            &panels,
            3,
        )?;
        files.push(rel);
    }
    let panels: Vec<Panel<'_>> = c
        .event_series
        .iter()
        .filter(|(_, b)| events && !b.is_empty())
        .map(|(name, band)| Panel {
            title: name,
            x_desc: "accepted actions",
            band,
        })
        .collect();
    if !panels.is_empty() {
        let rel = format!("figures/{stem}-events.png");
        grid_png(
            &dir.join(&rel),
            &format!("{} by accepted actions (mean ± 1 se)", c.name),
            labels,
            &panels,
            3,
        )?;
        files.push(rel);
    }
    Ok(files)
}

/// Writes `summary.json`, `tests.csv`, `report.md` and `figures/` into
/// `dir` (created if needed) and returns the paths written.
pub fn write(
    dir: &Path,
    result: &SuiteResult,
    info: &RunInfo,
) -> Result<Vec<PathBuf>, ReportError> {
    let figdir = dir.join("figures");
    fs::create_dir_all(&figdir).map_err(io_err(&figdir))?;
    let mut written = Vec::new();
    let mut figures = Vec::new();
    for c in &result.comparisons {
        let events = c.agreement == super::Agreement::Strict;
        figures.push((c.name.clone(), comparison_figures(dir, c, events)?));
    }
    // Controls: the figures of each control's first comparison.
    let mut seen = Vec::new();
    for c in &result.controls {
        if !seen.contains(&c.control) {
            seen.push(c.control);
            figures.push((c.name.clone(), comparison_figures(dir, c, false)?));
        }
    }
    written.extend(
        figures
            .iter()
            .flat_map(|(_, f)| f.iter().map(|f| dir.join(f))),
    );
    let path = dir.join("summary.json");
    let text = serde_json::to_string_pretty(&summary(result, info)).expect("summary serializes");
    fs::write(&path, text + "\n").map_err(io_err(&path))?;
    written.push(path);
    let path = dir.join("tests.csv");
    fs::write(&path, tests_csv(result)).map_err(io_err(&path))?;
    written.push(path);
    let path = dir.join("report.md");
    fs::write(&path, markdown(result, info, &figures)).map_err(io_err(&path))?;
    written.push(path);
    Ok(written)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slugs_are_file_names() {
        assert_eq!(
            slug("L50-rho0.05-beta0.05: kmc vs sweep-random"),
            "L50-rho0.05-beta0.05_kmc_vs_sweep-random"
        );
    }
}
