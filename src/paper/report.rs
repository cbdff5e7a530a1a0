//! The files of a reproduction: `report.md` (what ran, the claim table,
//! the fits, the fractal dimension, the deposition, the engines, the
//! figures and the decisions the paper leaves open) and `summary.json` (the
//! same numbers for programs) ([`write()`]).
//!
//! Every verdict and every sentence that depends on the data is computed
//! here from [`Claim`]s and fits; the fixed text only explains.
//!
//! Cost: milliseconds.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use serde::Serialize;

use super::claims::{ALPHA, BOOTSTRAP, Claim, D_MIN_CLUSTERS, MIN_AGGREGATES, STEADY, Verdict, pm};
use super::fits::AcrossBeta;
use super::{Analysis, PaperError};
use crate::analysis::report::FitReport;
use crate::observe::series::Column;

/// `summary.json`.
#[derive(Serialize)]
struct Summary<'a> {
    version: &'static str,
    git_commit: Option<&'static str>,
    full_size: bool,
    replicas: u64,
    lattice: usize,
    time_scale: f64,
    wall_seconds: f64,
    simulation_seconds: f64,
    claims: &'a [Claim],
    counts: Counts,
    fits: Vec<(&'a str, Option<&'a FitReport>)>,
    across_beta: &'a [Result<AcrossBeta, String>],
}

#[derive(Serialize, Default)]
struct Counts {
    holds: usize,
    fails: usize,
    undetermined: usize,
    not_checkable: usize,
}

fn counts(claims: &[Claim]) -> Counts {
    let mut c = Counts::default();
    for claim in claims {
        match claim.verdict {
            Verdict::Holds => c.holds += 1,
            Verdict::Fails => c.fails += 1,
            Verdict::Undetermined => c.undetermined += 1,
            Verdict::NotCheckable => c.not_checkable += 1,
        }
    }
    c
}

/// A table cell: pipes escaped, no line breaks.
fn cell(s: &str) -> String {
    s.replace('|', "\\|").replace('\n', " ")
}

fn verdict_cell(v: Verdict) -> String {
    match v {
        Verdict::Holds => "**holds**".to_owned(),
        Verdict::Fails => "**fails**".to_owned(),
        other => other.word().to_owned(),
    }
}

fn find<'a>(claims: &'a [Claim], id: &str) -> Option<&'a Claim> {
    claims.iter().find(|c| c.id == id)
}

/// Writes `out/report.md` and `out/summary.json`; returns the report's path.
pub fn write(
    out: &Path,
    a: &Analysis,
    claims: &[Claim],
    figures: &[PathBuf],
    wall_seconds: f64,
) -> Result<PathBuf, PaperError> {
    let size = a.plan.size;
    let simulation_seconds: f64 = a
        .ensembles
        .iter()
        .map(|e| e.timing.wall_seconds)
        .filter(|s| s.is_finite())
        .sum();
    let c = counts(claims);
    let mut md = String::new();
    let w = &mut md;
    let _ = writeln!(
        w,
        "# Reproduction of Mukhopadhyay & De, \"Aggregation dynamics of active cells on non-adhesive substrate\" (arXiv 1902.02303)\n"
    );
    let _ = writeln!(
        w,
        "Made by `cellagg paper` (cellagg {}, commit {}). Every figure, number and verdict below is computed from the ensembles in `runs/`; \
         the verdicts follow the criteria stated in each row, at significance level {ALPHA}.\n",
        crate::VERSION,
        crate::git_commit().unwrap_or("unknown")
    );
    let scale = if size.is_full_size() {
        format!(
            "**full size**: the paper's lattice L = {}, its times, {} replicas per ensemble",
            size.l, size.replicas
        )
    } else {
        format!(
            "**reduced size** (not the paper's): L = {} (densities kept), times above 100 sweeps scaled by {}, {} replicas per ensemble",
            size.l, size.time_scale, size.replicas
        )
    };
    let _ = writeln!(w, "Size: {scale}.\n");
    let _ = writeln!(
        w,
        "**{} claims hold, {} fail, {} undetermined, {} not checkable** (of {}).\n",
        c.holds,
        c.fails,
        c.undetermined,
        c.not_checkable,
        claims.len()
    );

    let _ = writeln!(w, "## What ran\n");
    let _ = writeln!(
        w,
        "| ensemble | engine | L | N0 | ρ | β | n_c | deposition | t_max | replicas | seed | wall s (threads) | made by commit |"
    );
    let _ = writeln!(w, "|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for e in &a.ensembles {
        let p = &e.spec.params;
        let _ = writeln!(
            w,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {:.1} ({}){} | {} |",
            e.spec.name,
            e.spec.engine,
            p.l,
            p.n0,
            p.density(),
            p.beta,
            p.n_c,
            super::plan::deposition_name(p.deposition),
            p.t_max,
            e.spec.replicas,
            p.seed,
            e.timing.wall_seconds,
            e.timing.threads,
            if e.reused { ", read back" } else { "" },
            e.made_by
                .as_deref()
                .map_or("unknown", |c| &c[..c.len().min(7)])
        );
    }
    let reused = a.ensembles.iter().filter(|e| e.reused).count();
    let _ = writeln!(
        w,
        "\nSimulation wall time, summed over the ensembles as they were made: **{simulation_seconds:.0} s**. \
         This run: {wall_seconds:.0} s ({reused} of {} ensembles read back from `runs/`). \
         An interrupted run resumes at the first unfinished ensemble (`cellagg paper --out DIR` again); `--fresh` runs every ensemble again (after a change of an engine).\n",
        a.ensembles.len()
    );

    let _ = writeln!(w, "## Claims\n");
    let _ = writeln!(
        w,
        "| # | where | the paper says | measured | criterion | verdict |"
    );
    let _ = writeln!(w, "|---|---|---|---|---|---|");
    for (i, claim) in claims.iter().enumerate() {
        let _ = writeln!(
            w,
            "| {} `{}` | {} | {} | {} | {} | {} |",
            i + 1,
            claim.id,
            cell(&claim.figure),
            cell(&claim.statement),
            cell(&claim.measured),
            cell(&claim.criterion),
            verdict_cell(claim.verdict)
        );
    }

    write_fits(w, a);
    write_long_times(w, a);
    write_dimension(w, a, claims);
    write_deposition(w, claims);
    if let Some(claim) = find(claims, "3-5b-engines") {
        let _ = writeln!(w, "## Both engines\n");
        let _ = writeln!(
            w,
            "The paper's sweep algorithm was run for Figs. 3 and 5b (β = 0.05, 0.005, 0.0005 at ρ = 0.05, to t = {}) beside the event-driven engine: {} — verdict: {}. See `figures/fig-engines.png`.\n",
            a.ensemble("sweep-beta-0.05").spec.params.t_max,
            claim.measured,
            claim.verdict.word()
        );
    }

    let _ = writeln!(w, "## Figures\n");
    for f in figures
        .iter()
        .filter(|f| f.extension().is_some_and(|e| e == "png"))
    {
        let name = f
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let _ = writeln!(w, "![{name}](figures/{name})\n");
    }
    let _ = writeln!(w, "Each figure is also in `figures/` as SVG.\n");

    let _ = writeln!(w, "## Decisions where the paper is silent\n");
    for line in DECISIONS {
        let _ = writeln!(w, "- {line}");
    }
    let _ = writeln!(
        w,
        "- Criteria: significance level {ALPHA} (one-sided for stated directions); aggregate means used where the replicas hold ≥ {MIN_AGGREGATES} aggregates together; \
         peak times from a running mean over 5 samples, ordered in ≥ 99 % of {BOOTSTRAP} bootstrap resamples; steady: change < {}% over the last decade; \
         D_ens points from replicas whose fit used ≥ {D_MIN_CLUSTERS} clusters, in at least half the replicas.",
        STEADY * 100.0
    );
    let report = out.join("report.md");
    std::fs::write(&report, md).map_err(|error| PaperError::Write {
        path: report.clone(),
        error,
    })?;
    let summary = Summary {
        version: crate::VERSION,
        git_commit: crate::git_commit(),
        full_size: size.is_full_size(),
        replicas: size.replicas,
        lattice: size.l,
        time_scale: size.time_scale,
        wall_seconds,
        simulation_seconds,
        claims,
        counts: c,
        fits: a
            .ensembles
            .iter()
            .map(|e| (e.spec.name.as_str(), a.fit(&e.spec.name).report.as_ref()))
            .collect(),
        across_beta: &a.beta.methods,
    };
    let path = out.join("summary.json");
    let mut text = serde_json::to_string_pretty(&summary).expect("the summary serialises");
    text.push('\n');
    std::fs::write(&path, text).map_err(|error| PaperError::Write { path, error })?;
    Ok(report)
}

/// The fixed decisions, stated in the report.
const DECISIONS: [&str; 8] = [
    "Time ranges: the paper's figures have no axes in the text; figures of N, A and C run to t = 10^4 (beyond the T = 4000/5000 of the snapshots), the β runs to 10^6 (β = 0.05, 0.005) and 10^7 (β = 0.0005) for the long compaction; Fig. 2 and the n_c runs to T = 5000.",
    "Lattice L = 200 with periodic boundaries, ring neighbourhoods, ε = (3, 2, 1), μ = 1, n_c = 10 unless stated: the paper's values or the model's defaults (docs/model.md).",
    "Deposition: the model's default `uniform` (touching cells are one cluster, N(0) < N0) everywhere, and `non-touching` beside it for the figures that depend on N(0) (Fig. 4).",
    "Replicas: 32 per ensemble (the paper says \"averaging over many simulations\"); every ensemble has its own seed, so ensembles are independent.",
    "N0 of the \"time to N0/2\" is the number of cells deposited, the paper's N0.",
    "Fits: Eq. 3 on its early window (until N ≤ N0/4), never drawn past it; the plateau model N∞ + (N0 − N∞)/(1 + K N0 t) added on the whole decay. Eq. 4 with the simulated N(t) (linear between samples) and a fitted rate constant, and the paper's Eq. 4 with Eq. 3's N(t) and K fixed; A0 is the first area with aggregates; tau_c searched between the smallest sample gap and ten times the time span.",
    "\"β plays the role of 1/tau_c\" is tested as a slope of −1 of ln tau_c against ln β.",
    "D: D_ens with n_min = n_c (10), the mean mass-radius D_mr, and D by size band with all replicas' clusters pooled (our addition, to explain the dip).",
];

fn opt_fit<'a>(a: &'a Analysis, name: &str) -> Option<&'a FitReport> {
    a.fit(name).report.as_ref()
}

fn write_fits(w: &mut String, a: &Analysis) {
    let _ = writeln!(w, "\n## Fits\n");
    let _ = writeln!(w, "### Eq. 3 and the plateau model (N(t))\n");
    let _ = writeln!(
        w,
        "| ensemble | N(0) | Eq. 3 window | K (per sweep per cluster) | rms ln N | plateau: K | plateau: N∞ | rms ln N |"
    );
    let _ = writeln!(w, "|---|---|---|---|---|---|---|---|");
    for e in &a.ensembles {
        if let Some(r) = opt_fit(a, &e.spec.name) {
            let (pk, pn, pr) = match r.plateau.fitted() {
                Some(p) => (
                    format!("{:.3e} ± {:.1e}", p.k, p.k_se),
                    pm(p.n_inf, p.n_inf_se),
                    format!("{:.3}", p.data.rms_log_residual),
                ),
                None => ("–".into(), "–".into(), "–".into()),
            };
            let _ = writeln!(
                w,
                "| {} | {:.1} | [0, {}] | {:.3e} ± {:.1e} | {:.3} | {pk} | {pn} | {pr} |",
                e.spec.name, r.k.n0, r.k.data.window.1, r.k.k, r.k.k_se, r.k.data.rms_log_residual
            );
        }
    }
    let _ = writeln!(
        w,
        "\n### Eq. 4: tau_c and A_final against β (A_P, ρ = 0.05)\n"
    );
    let _ = writeln!(
        w,
        "| method | β | tau_c (sweeps) | A_final (sites) | late relaxation time tau_eff (sweeps) | rms ln A | at bound |"
    );
    let _ = writeln!(w, "|---|---|---|---|---|---|---|");
    for m in &a.beta.methods {
        match m {
            Ok(m) => {
                for i in 0..m.beta.len() {
                    let _ = writeln!(
                        w,
                        "| {} | {} | {} | {} | {:.0} | {:.3} | {} |",
                        cell(&m.method),
                        m.beta[i],
                        pm(m.tau_c[i], m.tau_c_se[i]),
                        pm(m.a_final[i], m.a_final_se[i]),
                        m.tau_eff[i],
                        m.rms_log_residual[i],
                        if m.at_bound[i].is_empty() {
                            "–".to_owned()
                        } else {
                            m.at_bound[i].join(", ")
                        }
                    );
                }
            }
            Err(e) => {
                let _ = writeln!(w, "| failed: {} | | | | | | |", cell(e));
            }
        }
    }
    let _ = writeln!(
        w,
        "\n| method | shared rate constant | d ln tau_c / d ln β | χ²/dof | d ln tau_eff / d ln β |"
    );
    let _ = writeln!(w, "|---|---|---|---|---|");
    for m in a.beta.methods.iter().flatten() {
        let rate = m.rate.map_or("– (one per β)".to_owned(), |(r, s)| {
            if s.is_nan() {
                format!("{r:.3e} (fixed: K)")
            } else {
                format!("{r:.3e} ± {s:.1e}")
            }
        });
        // Equal weights: the covariance of tau_c and the rate is not
        // propagated, so tau_eff has no error.
        let weights: Vec<f64> = m.tau_eff.iter().map(|t| 0.1 * t).collect();
        let eff = crate::analysis::joint::log_slope(&m.beta, &m.tau_eff, &weights)
            .map_or("–".to_owned(), |s| format!("{:.3}", s.slope));
        let slope = m.slope.as_ref().map_or("–".to_owned(), |s| {
            let se = if s.slope_se_scaled.is_finite() {
                s.slope_se_scaled
            } else {
                s.slope_se
            };
            format!("{:.3} ± {:.3}", s.slope, se)
        });
        let chi = m.slope.as_ref().map_or("–".to_owned(), |s| {
            format!("{:.1}", s.chi2 / s.dof.max(1) as f64)
        });
        let _ = writeln!(
            w,
            "| {} | {rate} | {slope} | {chi} | {eff} |",
            cell(&m.method)
        );
    }
    let _ = writeln!(
        w,
        "\nA_final is Eq. 4's parameter. With the simulated N(t), which levels off at N∞, the growth term κ N∞ A never ends: the model's long-time area is \
         A_final / (1 − κ N∞ tau_c) and its late relaxation time tau_eff = tau_c / (1 − κ N∞ tau_c), so tau_c alone is not the compaction time of that model. \
         The slope of ln tau_eff is fitted with equal weights and given without an error (the covariance of tau_c and κ is not propagated).\n"
    );
    let _ = writeln!(w, "### Eq. 4 per ensemble (A_P)\n");
    let _ = writeln!(
        w,
        "| ensemble | N(t) | tau_c | A_final | rate | rms ln A | at bound |"
    );
    let _ = writeln!(w, "|---|---|---|---|---|---|---|");
    for e in &a.ensembles {
        if let Some(r) = opt_fit(a, &e.spec.name) {
            for (name, label) in [
                ("area_perimeter", "simulated"),
                ("area_perimeter_eq3", "Eq. 3 (K fixed)"),
            ] {
                match r.area(name) {
                    Some(f) => {
                        let _ = writeln!(
                            w,
                            "| {} | {label} | {} | {} | {:.3e} | {:.3} | {} |",
                            e.spec.name,
                            pm(f.tau_c, f.tau_c_se),
                            pm(f.a_final, f.a_final_se),
                            f.rate,
                            f.data.rms_log_residual,
                            if f.at_bound.is_empty() {
                                "–".to_owned()
                            } else {
                                f.at_bound.join(", ")
                            }
                        );
                    }
                    None => {
                        let _ = writeln!(w, "| {} | {label} | not fitted | | | | |", e.spec.name);
                    }
                }
            }
        }
    }
}

/// The long compaction runs decade by decade: N, aggregates, their mean
/// size and A_P.
fn write_long_times(w: &mut String, a: &Analysis) {
    let _ = writeln!(w, "## Long-time compaction\n");
    let _ = writeln!(
        w,
        "| ensemble | t | N | aggregates | mean aggregate size | A_P |"
    );
    let _ = writeln!(w, "|---|---|---|---|---|---|");
    let mut notes = Vec::new();
    for name in ["beta-0.05", "beta-0.005", "beta-0.0005"] {
        let e = a.ensemble(name);
        let end = e.t().last().copied().unwrap_or(f64::NAN);
        let mut t = 1000.0;
        let mut times = Vec::new();
        while t < end {
            times.push(t);
            t *= 10.0;
        }
        times.push(end);
        let at = |c: Column, t: f64| {
            let s = crate::validate::stats::Summary::of(&e.at(c, t)).ok();
            s.map_or("n/a".to_owned(), |s| pm(s.mean, s.se))
        };
        for &t in &times {
            let _ = writeln!(
                w,
                "| {name} | {t} | {} | {} | {} | {} |",
                at(Column::Clusters, t),
                at(Column::Aggregates, t),
                at(Column::Size, t),
                at(Column::AreaPerimeter, t)
            );
        }
        let mean = |t: f64| {
            let v = e.at(Column::Aggregates, t);
            v.iter().sum::<f64>() / v.len() as f64
        };
        let drop = 1.0 - mean(end) / mean(end / 10.0);
        notes.push((
            format!("β = {}: {:.1} %", e.spec.params.beta, 100.0 * drop),
            e.spec.params.beta,
            drop,
        ));
    }
    let fastest = notes
        .iter()
        .fold(None, |acc: Option<&(String, f64, f64)>, n| match acc {
            Some(a) if a.2 >= n.2 => Some(a),
            _ => Some(n),
        });
    let _ = writeln!(
        w,
        "\nAggregates never translate (n ≥ n_c), but the cells of two neighbouring aggregates roll and can come into contact, and then they merge. \
         Over the last decade of each run the number of aggregates fell by {}: the \"steady state\" keeps coarsening slowly, fastest at β = {}.\n",
        notes
            .iter()
            .map(|n| n.0.as_str())
            .collect::<Vec<_>>()
            .join(", "),
        fastest.map_or(f64::NAN, |n| n.1)
    );
}

fn write_dimension(w: &mut String, a: &Analysis, claims: &[Claim]) {
    let _ = writeln!(w, "\n## The fractal dimension\n");
    let _ = writeln!(
        w,
        "D_ens at one time is the slope 1/D of ln Rg against ln n across the clusters of that time (n ≥ n_min = n_c): a property of the population, \
         not of one cluster. Clusters of one size differ in age and in how far they have compacted, and the larger ones are on the whole the more recently merged \
         and the more branched, so across the population Rg grows faster with n than within any one cluster; the slope then falls below what any shape gives \
         (a connected cluster in the plane has D ≥ 1, and the narrow size bands below reach D < 1). D_ens dips while the population is most mixed and rises \
         as the large aggregates compact too. The mean mass-radius dimension D_mr, a property of each aggregate, is given beside it. \
         `figures/fig-dimension-bands.png` shows D within narrow size bands (all replicas pooled) and the mean Rg against n at three times.\n"
    );
    for name in ["beta-0.05", "beta-0.005", "beta-0.0005"] {
        let e = a.ensemble(name);
        let curve = super::claims::d_ens_curve(e, D_MIN_CLUSTERS);
        let Some(&(t_min, d_min, se)) = curve.iter().min_by(|x, y| x.1.total_cmp(&y.1)) else {
            continue;
        };
        let Some(bands) = a.bands.get(name) else {
            continue;
        };
        let near = |c: &super::dimension::BandCurve| {
            c.iter()
                .min_by(|x, y| {
                    (x.0.ln() - t_min.ln())
                        .abs()
                        .total_cmp(&(y.0.ln() - t_min.ln()).abs())
                })
                .copied()
        };
        let parts: Vec<String> = bands
            .iter()
            .filter_map(|(label, c)| {
                near(c).map(|(t, d, s)| format!("{label}: {} (t = {t})", pm(d, s)))
            })
            .collect();
        let dmr = crate::validate::stats::Summary::of(&e.at(Column::DMr, t_min))
            .map_or("n/a".to_owned(), |s| pm(s.mean, s.se));
        let _ = writeln!(
            w,
            "- β = {}: D_ens is lowest at t = {t_min}, {}; mean D_mr then {dmr}; D by size band near that time: {}.",
            e.spec.params.beta,
            pm(d_min, se),
            parts.join("; ")
        );
    }
    let _ = writeln!(w);
    let (hold, fail): (Vec<&Claim>, Vec<&Claim>) = claims
        .iter()
        .filter(|c| c.id.starts_with("7-"))
        .filter(|c| matches!(c.verdict, Verdict::Holds | Verdict::Fails))
        .partition(|c| c.verdict == Verdict::Holds);
    let list = |v: &[&Claim]| {
        v.iter()
            .map(|c| format!("`{}`", c.id))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let _ = writeln!(
        w,
        "Claims about D that hold: {}.\n",
        if hold.is_empty() {
            "none".to_owned()
        } else {
            list(&hold)
        }
    );
    let _ = writeln!(
        w,
        "Claims about D that fail: {}.\n",
        if fail.is_empty() {
            "none".to_owned()
        } else {
            list(&fail)
        }
    );
}

fn write_deposition(w: &mut String, claims: &[Claim]) {
    let _ = writeln!(w, "## Deposition\n");
    let rows: Vec<&Claim> = claims.iter().filter(|c| c.id.starts_with("n0-")).collect();
    for c in &rows {
        let _ = writeln!(w, "- `{}`: {} — {}", c.id, c.measured, c.verdict.word());
    }
    let matching: Vec<&str> = rows
        .iter()
        .filter(|c| c.verdict == Verdict::Holds)
        .map(|c| c.id.trim_start_matches("n0-"))
        .collect();
    let _ = writeln!(
        w,
        "\nThe paper's curves start from N(0) = N0; the deposition that gives it here: {}. Fig. 4 is drawn with both (top row uniform, bottom row non-touching), and the density ordering is checked with both (`4b-density-order`, `4b-density-order-nt`).\n",
        if matching.is_empty() {
            "none".to_owned()
        } else {
            matching.join(", ")
        }
    );
}
