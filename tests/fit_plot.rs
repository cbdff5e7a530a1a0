//! `cellagg fit` and `cellagg plot` as a user meets them: the same exit code
//! (2) for a folder that does not exist or holds nothing to read, a CSV
//! error told once, naming the file, and scans read through `--by`.

use std::path::Path;
use std::process::{Command, Output};

const BIN: &str = env!("CARGO_BIN_EXE_cellagg");

fn cellagg(args: &[&str], dir: &Path) -> Output {
    Command::new(BIN).args(args).arg(dir).output().unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn missing_or_empty_folders_are_usage_errors_for_both() {
    let tmp = tempfile::tempdir().unwrap();
    let missing = tmp.path().join("no-such-folder");
    for cmd in ["fit", "plot"] {
        let o = cellagg(&[cmd], &missing);
        assert_eq!(o.status.code(), Some(2), "{cmd}: {}", stderr(&o));
        assert!(
            stderr(&o).contains("no-such-folder: not a folder"),
            "{cmd}: {}",
            stderr(&o)
        );
        let o = cellagg(&[cmd], tmp.path());
        assert_eq!(
            o.status.code(),
            Some(2),
            "{cmd} on an empty folder: {}",
            stderr(&o)
        );
    }
}

#[test]
fn a_csv_error_is_printed_once_with_its_file() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    std::fs::write(
        dir.join("timeseries.csv"),
        "t,clusters,area_perimeter,area_gyration\n0,10,1,1\n1,9\n",
    )
    .unwrap();
    for cmd in ["fit", "plot"] {
        let o = cellagg(&[cmd], dir);
        assert_eq!(o.status.code(), Some(1), "{cmd}: {}", stderr(&o));
        let err = stderr(&o);
        assert!(err.contains("timeseries.csv"), "{cmd}: {err}");
        // The csv crate's message ("found record with 2 fields ...") once.
        assert_eq!(err.matches("found record with").count(), 1, "{cmd}: {err}");
    }
}

#[test]
fn an_ensemble_is_fitted_and_plotted_with_its_theory() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("e");
    let o = Command::new(BIN)
        .args([
            "ensemble",
            "-q",
            "--replicas",
            "3",
            "--set",
            "L=60",
            "--set",
            "n0=180",
            "--set",
            "t_max=2000",
            "--out",
        ])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let fit = cellagg(&["fit", "--a0", "free"], &dir);
    assert!(fit.status.success(), "{}", stderr(&fit));
    let summary = String::from_utf8_lossy(&fit.stdout);
    assert!(
        summary.contains("with simulated N(t)") && summary.contains("plateau model"),
        "{summary}"
    );
    let theory = std::fs::read_to_string(dir.join("theory.csv")).unwrap();
    assert!(
        theory.starts_with("t,clusters,clusters_plateau,area_perimeter,area_perimeter_eq3"),
        "{theory}"
    );
    let figs = tmp.path().join("figs");
    let o = Command::new(BIN)
        .arg("plot")
        .arg(&dir)
        .args([
            "--time-axis",
            "lin",
            "--scale",
            "n0",
            "--ylim",
            "fractal_dimension=1,2.2",
            "--out",
        ])
        .arg(&figs)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let svg = std::fs::read_to_string(figs.join("clusters.svg")).unwrap();
    assert!(svg.contains("N / N0") && svg.contains("Eq. 3 fit (in its window)"));
    // Parameters, not the folder's name, label and describe the curves.
    assert!(
        svg.contains("N0 = 180"),
        "the subtitle names the parameters"
    );
    let o = Command::new(BIN)
        .arg("plot")
        .arg(&dir)
        .args(["--by", "beta"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("--by needs one scan folder"),
        "{}",
        stderr(&o)
    );
}
