//! Golden trajectories: `cellagg run` with fixed seeds must write exactly the
//! `timeseries.csv` recorded in `tests/golden/<case>/`, byte for byte.
//!
//! Each case folder holds the command-line arguments (`args`, one line,
//! split on whitespace) and the expected file. The files were written by the
//! release build of commit 2122cf3, less its last column `disconnected`
//! (a count that only the validation suite's controls could make non-zero,
//! removed from users' output), and pin the trajectories of both engines
//! (the default run, both boundaries, both neighbourhoods, every sweep order,
//! infinite n_c, repulsive weights). A refactoring must keep every one of
//! them; a change that alters a trajectory on purpose regenerates the file
//! in the same commit and says why.
//!
//! Since rejection-free rolling (docs/model.md M8.1) became the default
//! `kmc`, the cases `*kmc-attempts*` pin the attempt-based event engine with
//! the 2122cf3 files, and the cases `default-kmc`, `kmc-*` pin the default
//! engine, written by it when it landed (the same law, other random
//! numbers; the validation suite checks the law), and rewritten when the
//! default started rolling every cluster by attempts until at most a quarter
//! of the cells translate (`Settling`, same law again), and once more when
//! the default started drawing its picks a few events ahead, to prefetch
//! what they read (`engine::kmc::ahead`, same law again). So with n_c = inf,
//! where no cluster is immobile, `kmc-walls-shells-ncinf` no longer equals
//! its attempts twin byte for byte: only the numbers that pick the clusters
//! differ.

mod common;
use common::Scratch;
use std::path::{Path, PathBuf};
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_cellagg");

fn cases() -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden");
    let mut v: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.join("args").exists())
        .collect();
    v.sort();
    assert!(v.len() >= 7, "golden cases missing in {}", dir.display());
    v
}

#[test]
fn trajectories_match_the_golden_files() {
    let scratch = Scratch::new("golden", "cases");
    let mut failed = Vec::new();
    for case in cases() {
        let name = case.file_name().unwrap().to_string_lossy().into_owned();
        let args = std::fs::read_to_string(case.join("args")).unwrap();
        let out = scratch.join(&name);
        let _ = std::fs::remove_dir_all(&out);
        let o = Command::new(BIN)
            .args(["run", "-q", "--out"])
            .arg(&out)
            .args(args.split_whitespace())
            .output()
            .unwrap();
        assert!(
            o.status.success(),
            "{name}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        let got = std::fs::read(out.join("timeseries.csv")).unwrap();
        let want = std::fs::read(case.join("timeseries.csv")).unwrap();
        if got != want {
            let first = String::from_utf8_lossy(&got)
                .lines()
                .zip(String::from_utf8_lossy(&want).lines())
                .position(|(a, b)| a != b);
            failed.push(format!(
                "{name}: differs (first differing line {first:?}); output in {}",
                out.display()
            ));
        }
    }
    assert!(failed.is_empty(), "{}", failed.join("\n"));
    let _ = std::fs::remove_dir_all(&scratch);
}
