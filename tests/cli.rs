//! The `cellagg` binary as users drive it: config fixtures, misuse, damaged
//! checkpoints, resume through the command line, and a real SIGINT.

use cellagg::io::checkpoint::Checkpoint;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_cellagg");

fn fixtures(kind: &str) -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/config")
        .join(kind);
    let mut v: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    v.sort();
    assert!(!v.is_empty(), "no fixtures in {}", dir.display());
    v
}

/// A fresh empty folder under the system's temporary folder.
fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("cellagg-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn cellagg(args: &[&str]) -> Output {
    Command::new(BIN).args(args).output().unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

fn path(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn every_good_config_runs_with_both_engines() {
    let out = scratch("good");
    for file in fixtures("good") {
        for engine in ["kmc", "sweep"] {
            let dir = out.join(format!(
                "{}-{engine}",
                file.file_stem().unwrap().to_string_lossy()
            ));
            let started = Instant::now();
            let o = cellagg(&[
                "run",
                "-q",
                "--engine",
                engine,
                "--config",
                path(&file),
                "--out",
                path(&dir),
            ]);
            assert!(
                o.status.success(),
                "{} ({engine}): {}",
                file.display(),
                stderr(&o)
            );
            assert!(
                started.elapsed() < Duration::from_secs(20),
                "{} ({engine}) is slow",
                file.display()
            );
            let series = read(&dir.join("timeseries.csv"));
            assert!(series.lines().count() >= 3, "{}", file.display());
            assert!(dir.join("checkpoint.ckpt").exists());
            let ck = Checkpoint::read(&dir.join("checkpoint.ckpt")).unwrap();
            // The `random` order may end a fraction of a sweep past t_max.
            let t_max = ck.params.t_max as f64;
            assert!(
                ck.time() >= t_max && ck.time() - t_max < 1.0,
                "{} ({engine})",
                file.display()
            );
        }
    }
}

#[test]
fn every_bad_config_fails_with_its_stated_error() {
    let out = scratch("bad");
    for file in fixtures("bad") {
        let text = read(&file);
        let want = text
            .lines()
            .next()
            .and_then(|l| l.strip_prefix("#! error: "))
            .unwrap_or_else(|| panic!("{} lacks a `#! error: ` first line", file.display()));
        let o = cellagg(&["run", "-q", "--config", path(&file), "--out", path(&out)]);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{}: {err}", file.display());
        assert!(
            err.contains(want),
            "{}: expected {want:?} in {err:?}",
            file.display()
        );
        assert!(!err.contains("panicked"), "{}: {err}", file.display());
    }
}

#[test]
fn misuse_exits_2_with_a_message() {
    let out = scratch("misuse");
    let o_dir = path(&out);
    let cases: &[(&[&str], &str)] = &[
        (&["run", "--no-such-flag"], "--no-such-flag"),
        (&["run", "--engine", "mcmc"], "mcmc"),
        (&["run", "--samples", "lin:0"], "lin:0"),
        (&["run", "--set", "L"], "expected key=value"),
        (&["run", "--set", "n0=0"], "n0 = 0 is out of range"),
        (
            &["run", "--config", "/no/such/file.toml"],
            "cannot read --config",
        ),
        (&["run", "--checkpoint-every", "0"], "--checkpoint-every"),
        (&["run", "--check-invariants", "0"], "--check-invariants"),
        (
            &[
                "run",
                "--t-max",
                "1000000000000",
                "--samples",
                "lin:1",
                "--out",
                o_dir,
            ],
            "sample rows",
        ),
        (
            &[
                "run",
                "--t-max",
                "1000000000000",
                "--checkpoint-every",
                "1",
                "--out",
                o_dir,
            ],
            "checkpoint files",
        ),
        (&["resume"], "CHECKPOINT"),
        (&["resume", "/no/such/checkpoint.ckpt"], "cannot read"),
        (&["frobnicate"], "frobnicate"),
    ];
    for (args, want) in cases {
        let o = cellagg(args);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(want), "{args:?}: expected {want:?} in {err:?}");
    }
}

const SMALL: &[&str] = &[
    "--set",
    "L=24",
    "--set",
    "n0=100",
    "--samples",
    "lin:10",
    "-q",
];

fn run_small(engine: &str, t_max: u64, out: &Path, extra: &[&str]) {
    let t = t_max.to_string();
    let mut args = vec!["run", "--engine", engine, "--t-max", &t, "--out", path(out)];
    args.extend_from_slice(SMALL);
    args.extend_from_slice(extra);
    let o = cellagg(&args);
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn damaged_checkpoints_are_refused_clearly() {
    let dir = scratch("damaged");
    run_small("kmc", 30, &dir, &[]);
    let good = std::fs::read(dir.join("checkpoint.ckpt")).unwrap();
    let text = String::from_utf8(good.clone()).unwrap();
    let mut flipped = good.clone();
    let n = flipped.len();
    flipped[n / 2] ^= 0x04;
    let cases: Vec<(&str, Vec<u8>, &str)> = vec![
        (
            "truncated",
            good[..good.len() * 2 / 3].to_vec(),
            "truncated",
        ),
        ("header-only", good[..30].to_vec(), "malformed header"),
        ("empty", Vec::new(), "not a cellagg checkpoint"),
        ("corrupted", flipped, "checksum mismatch"),
        (
            "version",
            text.replacen("version=2 ", "version=99 ", 1).into_bytes(),
            "unsupported checkpoint format version 99",
        ),
        (
            "kind",
            text.replacen("kind=checkpoint", "kind=snapshot", 1)
                .into_bytes(),
            "wrong kind of file",
        ),
        (
            "run-json",
            std::fs::read(dir.join("run.json")).unwrap(),
            "not a cellagg checkpoint",
        ),
        (
            "csv",
            std::fs::read(dir.join("timeseries.csv")).unwrap(),
            "not a cellagg checkpoint",
        ),
    ];
    for (name, bytes, want) in cases {
        let file = dir.join(format!("{name}.ckpt"));
        std::fs::write(&file, bytes).unwrap();
        let o = cellagg(&["resume", path(&file), "--out", path(&dir.join("x"))]);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{name}: {err}");
        assert!(err.contains(want), "{name}: expected {want:?} in {err:?}");
        assert!(err.contains("cannot resume from"), "{name}: {err}");
    }
    // A --t-max before the checkpoint's time is misuse too.
    let o = cellagg(&[
        "resume",
        path(&dir.join("checkpoint.ckpt")),
        "--t-max",
        "10",
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("lies before the checkpoint"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn resume_through_the_cli_is_byte_identical() {
    for engine in ["kmc", "sweep"] {
        let dir = scratch(&format!("cli-resume-{engine}"));
        let full = dir.join("full");
        run_small(engine, 100, &full, &["--checkpoint-every", "25"]);
        assert!(
            full.join("checkpoint-25.ckpt").exists() && full.join("checkpoint-75.ckpt").exists()
        );
        let reference = read(&full.join("timeseries.csv"));
        // A cut between samples (25), into another folder.
        let other = dir.join("other");
        let o = cellagg(&[
            "resume",
            "-q",
            path(&full.join("checkpoint-25.ckpt")),
            "--out",
            path(&other),
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        assert_eq!(read(&other.join("timeseries.csv")), reference, "{engine}");
        // A cut at a sample time (50), in place.
        let o = cellagg(&["resume", "-q", path(&full.join("checkpoint-50.ckpt"))]);
        assert!(o.status.success(), "{}", stderr(&o));
        assert_eq!(read(&full.join("timeseries.csv")), reference, "{engine}");
        // Extending a finished run.
        let short = dir.join("short");
        run_small(engine, 40, &short, &[]);
        let o = cellagg(&[
            "resume",
            "-q",
            path(&short.join("checkpoint.ckpt")),
            "--t-max",
            "100",
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        assert_eq!(read(&short.join("timeseries.csv")), reference, "{engine}");
        let info = read(&short.join("run.json"));
        assert!(info.contains("t_max changed from 40 to 100"), "{info}");
        assert!(info.contains("\"status\": \"finished\""), "{info}");
    }
}

#[test]
fn resuming_with_the_other_engine_says_so() {
    let dir = scratch("switch");
    run_small("kmc", 30, &dir, &[]);
    let out = dir.join("sweep");
    let o = cellagg(&[
        "resume",
        "-q",
        path(&dir.join("checkpoint.ckpt")),
        "--t-max",
        "60",
        "--engine",
        "sweep",
        "--out",
        path(&out),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let info: serde_json::Value = serde_json::from_str(&read(&out.join("run.json"))).unwrap();
    assert_eq!(info["engine"], "sweep");
    let notes = info["notes"].to_string();
    assert!(
        notes.contains("engine switched from kmc to sweep"),
        "{notes}"
    );
    let rows = read(&out.join("timeseries.csv"));
    assert!(rows.lines().any(|l| l.starts_with("60,")), "{rows}");
}

/// Starts a long run, interrupts it with SIGINT once it has written a few
/// rows, resumes it from its checkpoint to a nearby t_max and compares the
/// result with an uninterrupted run to that t_max.
fn interrupt_and_resume(engine: &str) {
    let dir = scratch(&format!("sigint-{engine}"));
    let cut = dir.join("interrupted");
    std::fs::create_dir_all(&cut).unwrap();
    let child = Command::new(BIN)
        .args([
            "run",
            "-q",
            "--engine",
            engine,
            "--set",
            "L=60",
            "--set",
            "n0=500",
            "--set",
            "beta=0.02",
        ])
        .args([
            "--samples",
            "lin:5",
            "--t-max",
            "10000000",
            "--out",
            path(&cut),
        ])
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let series = cut.join("timeseries.csv");
    let deadline = Instant::now() + Duration::from_secs(30);
    while std::fs::read_to_string(&series).map_or(0, |s| s.lines().count()) < 4 {
        assert!(Instant::now() < deadline, "the run wrote no rows");
        std::thread::sleep(Duration::from_millis(5));
    }
    let kill = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    let o = child.wait_with_output().unwrap();
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(130), "{engine}: {err}");
    let ckpt = cut.join("checkpoint.ckpt");
    assert!(
        err.contains(path(&ckpt)),
        "the message names the checkpoint: {err}"
    );
    let info = read(&cut.join("run.json"));
    assert!(info.contains("\"status\": \"interrupted\""), "{info}");
    // Every row up to the checkpoint is on disk, whole.
    let time = Checkpoint::read(&ckpt).unwrap().time();
    let rows = read(&series);
    assert!(rows.ends_with('\n'));
    let last: f64 = rows
        .lines()
        .last()
        .unwrap()
        .split(',')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert!(
        last <= time && time - last < 5.0,
        "{engine}: last row {last}, checkpoint {time}"
    );

    let t_max = (time.floor() as u64 + 23).to_string();
    let resumed = dir.join("resumed");
    let o = cellagg(&[
        "resume",
        "-q",
        path(&ckpt),
        "--t-max",
        &t_max,
        "--out",
        path(&resumed),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let whole = dir.join("whole");
    let o = cellagg(&[
        "run",
        "-q",
        "--engine",
        engine,
        "--set",
        "L=60",
        "--set",
        "n0=500",
        "--set",
        "beta=0.02",
        "--samples",
        "lin:5",
        "--t-max",
        &t_max,
        "--out",
        path(&whole),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        read(&resumed.join("timeseries.csv")),
        read(&whole.join("timeseries.csv")),
        "{engine}"
    );
}

#[test]
fn sigint_writes_a_checkpoint_that_resumes_exactly_kmc() {
    interrupt_and_resume("kmc");
}

#[test]
fn sigint_writes_a_checkpoint_that_resumes_exactly_sweep() {
    interrupt_and_resume("sweep");
}
