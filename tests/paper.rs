//! `cellagg paper --quick`: the reduced reproduction runs, writes a report
//! whose every claim has a computed verdict, every figure as PNG and SVG,
//! and a second run into the same folder reads every ensemble back and
//! gives the same verdicts (about half a minute on 2 cores).

use std::path::Path;
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_cellagg");

fn run_quick(out: &Path) -> String {
    let o = Command::new(BIN)
        .args(["paper", "--quick", "-q", "--out"])
        .arg(out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8(o.stdout).unwrap()
}

fn claims(summary: &serde_json::Value) -> Vec<(String, String)> {
    summary["claims"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| {
            (
                c["id"].as_str().unwrap().to_owned(),
                c["verdict"].as_str().unwrap().to_owned(),
            )
        })
        .collect()
}

#[test]
fn quick_reproduction_reports_every_claim_and_resumes() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("paper");
    let first = run_quick(&out);
    assert!(first.contains("(0 ensembles read back)"), "{first}");
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(
        report.contains("**reduced size**"),
        "the quick report must say it is not the paper's size"
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let verdicts = claims(&summary);
    assert!(verdicts.len() >= 35, "{} claims", verdicts.len());
    for (id, verdict) in &verdicts {
        assert!(
            ["holds", "fails", "undetermined", "not_checkable"].contains(&verdict.as_str()),
            "{id}: {verdict}"
        );
        // Each claim is a row of the report's table.
        assert!(report.contains(&format!("`{id}`")), "report lacks {id}");
    }
    // The checks that a reduced size still decides.
    for id in ["n0-non-touching", "4b-density-order-nt", "3-5b-engines"] {
        let v = &verdicts.iter().find(|(i, _)| i == id).unwrap().1;
        assert_eq!(v, "holds", "{id}");
    }
    assert_eq!(
        verdicts.iter().find(|(i, _)| i == "n0-uniform").unwrap().1,
        "fails",
        "uniform deposition merges touching cells: N(0) < N0"
    );
    for stem in [
        "fig2-diffusion",
        "fig3-rolling",
        "fig4-clusters",
        "fig5-area",
        "fig6-compactness",
        "fig7-fractal-dimension",
        "fig-dimension-bands",
        "fig-critical-size",
        "fig-high-density",
        "fig-engines",
    ] {
        for ext in ["png", "svg"] {
            let f = out.join("figures").join(format!("{stem}.{ext}"));
            assert!(f.metadata().unwrap().len() > 1000, "{}", f.display());
        }
        assert!(
            report.contains(&format!("figures/{stem}.png")),
            "report lacks {stem}"
        );
    }
    // The ensembles' folders are those of `cellagg ensemble`: `fit` works.
    let fit = Command::new(BIN)
        .arg("fit")
        .arg(out.join("runs/beta-0.05"))
        .output()
        .unwrap();
    assert!(
        fit.status.success(),
        "{}",
        String::from_utf8_lossy(&fit.stderr)
    );

    let second = run_quick(&out);
    assert!(second.contains("(16 ensembles read back)"), "{second}");
    let again: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(claims(&again), verdicts);
    assert_eq!(again["claims"], summary["claims"]);
}
