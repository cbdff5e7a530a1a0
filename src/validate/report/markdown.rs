//! `report.md`: the verdict, the levels, a table of the comparisons and of
//! the controls, then per comparison its figures, bounds, the mean
//! differences against time and the other tests.
//!
//! Rejected tests are in bold. Cost: linear in the number of tests.

use super::super::compare::{Comparison, Test, TestKind, rel_se};
use super::super::observables::{BOUNDS, CUMULATIVE};
use super::super::result::SuiteResult;
use super::super::suite::{Agreement, BOUND_FROM, EQUAL_FROM};
use super::RunInfo;
use crate::observe::series::Column;
use std::fmt::Write as _;
use strum::VariantArray;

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
    let names: Vec<Column> = c.series.keys().copied().collect();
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
            let cell = c.series[n]
                .iter()
                .find(|p| p.0 == t)
                .map(|&(_, rm, rs, cm, cs)| {
                    let scale = 0.5 * (rm.abs() + cm.abs());
                    let rel = if scale > 0.0 { (cm - rm) / scale } else { 0.0 };
                    let se = rs.hypot(cs);
                    let z = if se > 0.0 { (cm - rm) / se } else { 0.0 };
                    let rejected = c.tests.iter().any(|x| {
                        x.rejected
                            && !x.kind.by_events()
                            && x.observable == n.name()
                            && x.at as f64 == t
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
            .filter(|t| t.observable == b.observable.name())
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
            100.0 * rel_se(worst),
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
         (cumulative counts {:?} excluded), plus one-sided tests that the relative difference of means \
         exceeds its bound: {}.",
        CUMULATIVE.map(Column::name),
        BOUNDS
            .iter()
            .map(|b| format!(
                "{} {:.0}% from t = {}",
                b.observable,
                100.0 * b.bound,
                b.from
            ))
            .collect::<Vec<_>>()
            .join(", "),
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
        let agreement = if c.agreement == Agreement::Strict {
            "strict"
        } else {
            "bounded"
        };
        let max = |column: Column| {
            c.largest_rel_diff(column).map_or("-".into(), |(t, r, se)| {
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
            max(Column::Clusters),
            max(Column::Energy),
            pass_word(c.pass)
        );
    }

    let _ = writeln!(out, "\n## Positive controls\n");
    let kinds: Vec<TestKind> = TestKind::VARIANTS
        .iter()
        .copied()
        .filter(|k| *k != TestKind::Bound)
        .collect();
    let _ = writeln!(
        out,
        "| control | what is wrong | rejected | comparisons flagging | tests flagged |{}|\n|---|---|---|---:|---:|{}|",
        kinds
            .iter()
            .map(|k| format!(" {} ", k.name()))
            .collect::<Vec<_>>()
            .join("|"),
        kinds.iter().map(|_| "---:").collect::<Vec<_>>().join("|")
    );
    for s in result.control_summaries() {
        let cells: Vec<String> = kinds
            .iter()
            .map(|k| {
                s.by_kind
                    .get(k)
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
