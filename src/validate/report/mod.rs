//! Reports of a suite run, written into one folder by [`write()`]:
//! `summary.json` ([`summary`], `json.rs`; INTERFACE.md), `tests.csv`
//! ([`tests_csv`], `tests_csv.rs`; every test), `report.md` ([`markdown`],
//! `markdown.rs`; tables and figures) and `figures/*.png` (`figures.rs`).
//!
//! `summary.json` holds one entry per faithful comparison (`comparisons`)
//! and one per control (`controls`), each with `name` and `pass` or
//! `rejected` as INTERFACE.md requires, plus the levels, bounds, effect sizes
//! (relative differences of means) and p-values of its most significant
//! tests. `tests.csv` has one row per test of every comparison, control
//! comparisons included.
//!
//! Cost: linear in the number of tests; drawing a figure takes a few tens
//! of milliseconds.

mod figures;
mod json;
mod markdown;
mod tests_csv;

pub use json::summary;
pub use markdown::markdown;
pub use tests_csv::tests_csv;

use super::result::SuiteResult;
use super::suite::Agreement;
use serde::Serialize;
use std::fs;
use std::path::{Path, PathBuf};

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
#[derive(Clone, Debug, Default, Serialize)]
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

/// Writes `summary.json`, `tests.csv`, `report.md` and `figures/` into
/// `dir` (created if needed) and returns the paths written: the figures of
/// every faithful comparison (by accepted actions too for strict ones) and
/// of each control's first comparison.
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
        let events = c.agreement == Agreement::Strict;
        figures.push((c.name.clone(), figures::comparison(dir, c, events)?));
    }
    let mut seen = Vec::new();
    for c in &result.controls {
        if !seen.contains(&c.control) {
            seen.push(c.control);
            figures.push((c.name.clone(), figures::comparison(dir, c, false)?));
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
    use super::super::ensemble::tests::tiny_case;
    use super::super::result::{RunSuiteOptions, run_suite};
    use super::super::suite::Suite;
    use super::super::{CONTROLS, Control};
    use super::*;

    /// A tiny suite (one case, 12 replicas, two controls) written to a
    /// folder: every file is there, `summary.json` has the keys of
    /// INTERFACE.md and one row per test is in `tests.csv`.
    #[test]
    fn a_tiny_suite_writes_every_file() {
        let mut case = tiny_case();
        case.controls = vec![Control::BetaScaled, Control::IgnoreVeto];
        let suite = Suite {
            name: "tiny".into(),
            alpha: 0.01,
            cases: vec![case],
        };
        let result = run_suite(&suite, RunSuiteOptions::default(), &|_| {}).unwrap();
        let dir = tempfile::tempdir().unwrap();
        let info = RunInfo {
            command: "test".into(),
            ..RunInfo::default()
        };
        let written = write(dir.path(), &result, &info).unwrap();
        for name in ["summary.json", "tests.csv", "report.md"] {
            assert!(written.contains(&dir.path().join(name)), "{name}");
        }
        // Figures: each candidate's comparison by time and by events, one
        // per control.
        let pngs = written
            .iter()
            .filter(|p| p.extension().is_some_and(|e| e == "png"));
        let candidates = super::super::CANDIDATES.len();
        assert_eq!(pngs.count(), 2 * candidates + 2, "{written:?}");

        let text = fs::read_to_string(dir.path().join("summary.json")).unwrap();
        let json: serde_json::Value = serde_json::from_str(&text).unwrap();
        let keys: Vec<&str> = json
            .as_object()
            .unwrap()
            .keys()
            .map(|k| k.as_str())
            .collect();
        assert_eq!(
            keys,
            [
                "alpha_per_comparison",
                "alpha_suite",
                "bounds",
                "cases",
                "comparisons",
                "controls",
                "cumulative_bound_only",
                "equality_from_t_bounded",
                "ok",
                "run",
                "suite",
                "wall_seconds"
            ]
        );
        let c = &json["comparisons"][0];
        assert_eq!(c["name"], "tiny: kmc vs sweep-random");
        assert_eq!(c["pass"], result.comparisons[0].pass);
        assert_eq!(c["tests"], result.comparisons[0].n_tests);
        assert_eq!(c["agreement"]["kind"], "strict");
        assert_eq!(json["cases"][0]["orders"][0], "random");
        assert_eq!(json["cumulative_bound_only"][1], "rolls");
        assert_eq!(json["controls"].as_array().unwrap().len(), 2);
        assert_eq!(json["controls"][0]["name"], CONTROLS[2].name());
        assert!(json["controls"][0]["cases"][0]["tests"].as_u64().unwrap() > 0);

        let csv = fs::read_to_string(dir.path().join("tests.csv")).unwrap();
        let tests: usize = result
            .comparisons
            .iter()
            .chain(&result.controls)
            .map(|c| c.n_tests)
            .sum();
        assert_eq!(csv.lines().count(), 1 + tests);
        let md = fs::read_to_string(dir.path().join("report.md")).unwrap();
        assert!(md.starts_with("# Validation report: `tiny` suite"), "{md}");
    }
}
