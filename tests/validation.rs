//! The quick validation suite (`cellagg compare --quick`) as a test: every
//! engine-against-engine comparison must pass and every positive control must
//! be rejected.
//!
//! Levels: family-wise error rate `validate::ALPHA` = 0.01 over all faithful
//! comparisons of the suite (Holm-Bonferroni inside each comparison at
//! 0.01 / number of comparisons). The seeds are fixed, so the outcome is
//! deterministic: a failure is a change of the engines (or of the suite),
//! never bad luck of this run. Run in release mode (`cargo test --release`):
//! about a minute on 2 cores.
//!
//! The report (summary.json, report.md, figures) is written to
//! `$CARGO_TARGET_TMPDIR/validation-quick` for inspection.

use cellagg::validate::{self, CONTROLS, RunSuiteOptions, report};

#[test]
fn quick_suite_passes_and_rejects_every_control() {
    let suite = validate::quick();
    let result =
        validate::run_suite(&suite, RunSuiteOptions::default(), &|_| {}).expect("the suite runs");
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("validation-quick");
    let info = report::RunInfo {
        command: "cargo test --release --test validation".into(),
        version: env!("CARGO_PKG_VERSION").into(),
        ..report::RunInfo::default()
    };
    report::write(&dir, &result, &info).expect("the report is written");

    let failed: Vec<String> = result
        .comparisons
        .iter()
        .filter(|c| !c.pass)
        .map(|c| {
            format!(
                "{} ({} of {} tests rejected; {})",
                c.name,
                c.n_rejected,
                c.n_tests,
                c.most_significant()
            )
        })
        .collect();
    assert!(
        failed.is_empty(),
        "comparisons failed (report in {}):\n{}",
        dir.display(),
        failed.join("\n")
    );
    assert_eq!(result.comparisons.len(), suite.faithful_comparisons());

    let controls = result.control_summaries();
    assert_eq!(controls.len(), CONTROLS.len(), "every control ran");
    let passed: Vec<String> = controls
        .iter()
        .filter(|c| !c.rejected)
        .map(|c| format!("{} ({})", c.name, c.description))
        .collect();
    assert!(
        passed.is_empty(),
        "controls not rejected (report in {}):\n{}",
        dir.display(),
        passed.join("\n")
    );
    assert!(result.ok());
}
