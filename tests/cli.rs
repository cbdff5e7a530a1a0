//! The `cellagg` binary as users drive it: config fixtures, misuse, damaged
//! checkpoints, resume through the command line, and a real SIGINT.

mod common;
use cellagg::io::checkpoint::Checkpoint;
use common::Scratch;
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

/// A fresh empty folder for one test, removed when the test passes.
fn scratch(name: &str) -> Scratch {
    Scratch::new("cli", name)
}

fn cellagg(args: &[&str]) -> Output {
    Command::new(BIN).args(args).output().unwrap()
}

/// Runs `args`, which must succeed.
fn cellagg_ok(args: &[&str]) -> Output {
    let o = cellagg(args);
    assert!(o.status.success(), "{args:?}: {}", stderr(&o));
    o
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
    let series = cut.join("timeseries.csv");
    let o = interrupt(start_long_run(&cut, engine));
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

/// Every file under `dir` (relative paths, sorted).
fn files(dir: &Path) -> Vec<String> {
    let mut v = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                v.push(p.strip_prefix(dir).unwrap().display().to_string());
            }
        }
    }
    v.sort();
    v
}

/// The file ends on a whole row and every row has the header's fields.
fn assert_whole_rows(p: &Path) {
    let text = read(p);
    assert!(text.ends_with('\n'), "{}: a partial last row", p.display());
    let mut lines = text.lines();
    let fields = lines.next().unwrap().split(',').count();
    for (i, line) in lines.enumerate() {
        assert_eq!(
            line.split(',').count(),
            fields,
            "{} line {}: {line}",
            p.display(),
            i + 2
        );
    }
}

/// A run of about ten seconds into `out` that writes a row every 5 sweeps;
/// returns once it has written a few rows.
fn start_long_run(out: &Path, engine: &str) -> std::process::Child {
    let child = Command::new(BIN)
        .args(["run", "-q", "--engine", engine])
        .args(["--set", "L=60", "--set", "n0=500", "--set", "beta=0.02"])
        .args(["--samples", "lin:5", "--t-max", "10000000"])
        .args(["--out", path(out)])
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let series = out.join("timeseries.csv");
    let deadline = Instant::now() + Duration::from_secs(30);
    while std::fs::read_to_string(&series).map_or(0, |s| s.lines().count()) < 4 {
        assert!(Instant::now() < deadline, "the run wrote no rows");
        std::thread::sleep(Duration::from_millis(5));
    }
    child
}

fn interrupt(child: std::process::Child) -> Output {
    let kill = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    child.wait_with_output().unwrap()
}

#[test]
fn a_second_writer_of_a_folder_is_refused() {
    let dir = scratch("lock");
    let out = dir.join("busy");
    let first = start_long_run(&out, "kmc");
    for extra in [&[][..], &["--force"][..]] {
        let mut args = vec!["run", "--t-max", "20", "--out", path(&out)];
        args.extend_from_slice(SMALL);
        args.extend_from_slice(extra);
        let o = cellagg(&args);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "{extra:?}: {err}");
        assert!(
            err.contains("in use by another cellagg process"),
            "{extra:?}: {err}"
        );
    }
    let o = interrupt(first);
    assert_eq!(o.status.code(), Some(130), "{}", stderr(&o));
    assert_whole_rows(&out.join("timeseries.csv"));
    let info = read(&out.join("run.json"));
    assert!(info.contains("\"L\": 60"), "{info}");
}

#[test]
fn a_used_folder_is_refused_and_force_removes_only_cellagg_files() {
    let dir = scratch("stale");
    let old = [
        "--checkpoint-every",
        "10",
        "--snapshots",
        "20",
        "--clusters-at",
        "30",
    ];
    run_small("kmc", 40, &dir, &old);
    for stale in [
        "fit.json",
        "theory.csv",
        "figures/area.png",
        "replicas/replica-0003/timeseries.csv",
        "notes.txt",
    ] {
        let p = dir.join(stale);
        std::fs::create_dir_all(p.parent().unwrap()).unwrap();
        std::fs::write(&p, "old").unwrap();
    }
    let before = files(&dir);
    let mut args = vec!["run", "--t-max", "20", "--out", path(&dir)];
    args.extend_from_slice(SMALL);
    let o = cellagg(&args);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("is not empty") && err.contains("--force"),
        "{err}"
    );
    assert_eq!(files(&dir), before, "a refused run changes nothing");
    args.push("--force");
    cellagg_ok(&args);
    assert_eq!(
        files(&dir),
        [
            ".cellagg.lock",
            "checkpoint.ckpt",
            "notes.txt",
            "run.json",
            "sizes.csv",
            "timeseries.csv"
        ]
    );
    let rows = read(&dir.join("timeseries.csv"));
    assert!(rows.lines().last().unwrap().starts_with("20,"), "{rows}");
}

#[test]
fn a_full_disk_leaves_whole_rows_and_a_failed_run_json() {
    let dir = scratch("full-disk");
    let out = dir.join("limited");
    let run = |out: &Path| {
        format!(
            "{BIN} run -q --engine sweep --set L=24 --set n0=100 --samples lin:1 --t-max 300 \
             --checkpoint-every 10 --out {}",
            out.display()
        )
    };
    // 32 KiB per file: the checkpoints and run.json fit, timeseries.csv
    // (about 100 KiB) does not.
    let o = Command::new("sh")
        .args(["-c", &format!("ulimit -f 32; exec {}", run(&out))])
        .output()
        .unwrap();
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains(path(&out.join("timeseries.csv"))), "{err}");
    assert_eq!(err.matches("File too large").count(), 1, "said once: {err}");
    let info: serde_json::Value = serde_json::from_str(&read(&out.join("run.json"))).unwrap();
    assert_eq!(info["status"], "failed", "{info}");
    assert!(
        info["error"].as_str().unwrap().contains("timeseries.csv"),
        "{info}"
    );
    assert_whole_rows(&out.join("timeseries.csv"));
    assert_whole_rows(&out.join("sizes.csv"));
    // Continued from its last checkpoint, it is the uninterrupted run.
    let last = (1..=30)
        .rev()
        .map(|k| out.join(format!("checkpoint-{}.ckpt", 10 * k)))
        .find(|p| p.exists())
        .expect("a periodic checkpoint");
    cellagg_ok(&["resume", "-q", path(&last)]);
    let whole = dir.join("whole");
    let o = Command::new("sh")
        .args(["-c", &run(&whole)])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        read(&out.join("timeseries.csv")),
        read(&whole.join("timeseries.csv"))
    );
}

#[test]
fn resume_checks_that_the_rows_belong_to_the_checkpoint() {
    let dir = scratch("foreign");
    let every = ["--checkpoint-every", "20"];
    let (a, b, s) = (dir.join("a"), dir.join("b"), dir.join("s"));
    run_small("kmc", 60, &a, &every);
    run_small("kmc", 60, &b, &["--set", "L=30"]);
    run_small("sweep", 60, &s, &every);
    let original = read(&a.join("timeseries.csv"));
    let refused = |args: &[&str], want: &str| {
        let o = cellagg(args);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(want), "{args:?}: expected {want:?} in {err}");
    };
    // An L = 20 checkpoint beside L = 30 rows.
    std::fs::copy(a.join("checkpoint-20.ckpt"), b.join("checkpoint-20.ckpt")).unwrap();
    let b_rows = read(&b.join("timeseries.csv"));
    refused(
        &["resume", "-q", path(&b.join("checkpoint-20.ckpt"))],
        "its parameters differ (L = 30 there, 24 in the checkpoint)",
    );
    assert_eq!(read(&b.join("timeseries.csv")), b_rows);
    // Into the folder of another run.
    refused(
        &[
            "resume",
            "-q",
            path(&a.join("checkpoint-20.ckpt")),
            "--out",
            path(&b),
        ],
        "is not empty",
    );
    // A kmc checkpoint beside the rows of a sweep run with the same
    // parameters.
    std::fs::copy(a.join("checkpoint-20.ckpt"), s.join("checkpoint-20.ckpt")).unwrap();
    refused(
        &["resume", "-q", path(&s.join("checkpoint-20.ckpt"))],
        "the checkpoint is of the kmc engine at t = 20, but the run's engines were sweep",
    );
    // Rows without run.json cannot be vouched for.
    let bare = dir.join("bare");
    std::fs::create_dir_all(&bare).unwrap();
    for f in ["timeseries.csv", "checkpoint-20.ckpt"] {
        std::fs::copy(a.join(f), bare.join(f)).unwrap();
    }
    refused(
        &["resume", "-q", path(&bare.join("checkpoint-20.ckpt"))],
        "no run.json beside it",
    );
    // The engine history: a switch at 40, then back to the kmc checkpoint
    // at 20, which continues the original trajectory exactly.
    cellagg_ok(&[
        "resume",
        "-q",
        path(&a.join("checkpoint-40.ckpt")),
        "--engine",
        "sweep",
    ]);
    let info: serde_json::Value = serde_json::from_str(&read(&a.join("run.json"))).unwrap();
    let engines = info["engines"].to_string();
    assert_eq!(
        engines,
        r#"[{"engine":"kmc","from":0.0},{"engine":"sweep","from":40.0}]"#
    );
    let kind = |t: u64| {
        Checkpoint::read(&a.join(format!("checkpoint-{t}.ckpt")))
            .unwrap()
            .engine_kind()
            .to_string()
    };
    assert_eq!(kind(60), "sweep");
    cellagg_ok(&["resume", "-q", path(&a.join("checkpoint-20.ckpt"))]);
    assert_eq!(read(&a.join("timeseries.csv")), original);
    assert_eq!(kind(40), "kmc");
    assert_eq!(kind(60), "kmc");
    let info: serde_json::Value = serde_json::from_str(&read(&a.join("run.json"))).unwrap();
    assert_eq!(
        info["engines"].to_string(),
        r#"[{"engine":"kmc","from":0.0}]"#
    );
}

#[test]
fn an_unreadable_or_missing_row_stops_a_resume() {
    let dir = scratch("unreadable");
    run_small("kmc", 60, &dir, &["--checkpoint-every", "20"]);
    let series = dir.join("timeseries.csv");
    let original = read(&series);
    let lines: Vec<&str> = original.lines().collect();
    let with = |edit: &dyn Fn(&mut Vec<String>)| {
        let mut l: Vec<String> = lines.iter().map(|s| s.to_string()).collect();
        edit(&mut l);
        l.join("\n") + "\n"
    };
    let ckpt = dir.join("checkpoint-40.ckpt");
    let cases: Vec<(String, &str)> = vec![
        (
            with(&|l| l[2] = "10,5,3".into()),
            "timeseries.csv, line 3: an unreadable row",
        ),
        (
            with(&|l| l[2] = l[2].replacen("10,", "x,", 1)),
            "line 3: an unreadable row (t is not a whole number)",
        ),
        (
            with(&|l| {
                l.remove(2);
            }),
            "no row for the sample time t = 10",
        ),
        (
            with(&|l| {
                let mut f: Vec<String> = l[5].split(',').map(String::from).collect();
                f[1] = (f[1].parse::<u64>().unwrap() + 1).to_string();
                l[5] = f.join(",");
            }),
            "the rows at t = 40 differ from the checkpoint's state",
        ),
    ];
    for (text, want) in cases {
        std::fs::write(&series, &text).unwrap();
        let o = cellagg(&["resume", "-q", path(&ckpt)]);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{want}: {err}");
        assert!(err.contains(want), "expected {want:?} in {err}");
        assert_eq!(read(&series), text, "nothing was changed");
    }
}

/// Runs `args` with a time limit: a hang is a failure.
fn cellagg_within(args: &[&str], limit: Duration) -> Output {
    let mut child = Command::new(BIN)
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let deadline = Instant::now() + limit;
    while child.try_wait().unwrap().is_none() {
        if Instant::now() > deadline {
            child.kill().unwrap();
            panic!("{args:?} still runs after {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    child.wait_with_output().unwrap()
}

#[test]
fn crafted_checkpoints_with_a_valid_checksum_are_refused_with_the_reason() {
    let fixtures = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/checkpoints");
    let out = scratch("crafted");
    // The unedited original resumes.
    let good = out.join("good");
    std::fs::create_dir_all(&good).unwrap();
    std::fs::copy(
        fixtures.join("good-sweep.ckpt"),
        good.join("checkpoint.ckpt"),
    )
    .unwrap();
    cellagg_ok(&["resume", "-q", path(&good.join("checkpoint.ckpt"))]);
    let list = read(&fixtures.join("bad/errors.txt"));
    let mut n = 0;
    for line in list.lines().filter(|l| !l.starts_with('#')) {
        let (name, want) = line.split_once(": ").unwrap();
        let file = fixtures.join("bad").join(name);
        let target = out.join(name);
        for args in [
            vec!["resume", path(&file), "--out", path(&target)],
            vec!["snapshot", path(&file), "--out", path(&target)],
        ] {
            let o = cellagg_within(&args, Duration::from_secs(20));
            let err = stderr(&o);
            assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
            assert!(err.contains(want), "{name}: expected {want:?} in {err}");
            assert!(!err.contains("panicked"), "{name}: {err}");
        }
        assert!(
            !target.exists(),
            "{name}: a refused checkpoint writes nothing"
        );
        n += 1;
    }
    assert_eq!(n, 14);
}

#[test]
fn same_seed_and_parameters_give_byte_identical_files_but_run_json() {
    let dir = scratch("identical");
    let records = [
        "--checkpoint-every",
        "20",
        "--snapshots",
        "30",
        "--clusters-at",
        "30,60",
    ];
    for engine in ["kmc", "sweep"] {
        let (a, b) = (
            dir.join(format!("{engine}-a")),
            dir.join(format!("{engine}-b")),
        );
        run_small(engine, 60, &a, &records);
        run_small(engine, 60, &b, &records);
        let names = files(&a);
        assert_eq!(names, files(&b));
        assert_eq!(names.len(), 11, "{names:?}");
        for name in &names {
            let (x, y) = (
                std::fs::read(a.join(name)).unwrap(),
                std::fs::read(b.join(name)).unwrap(),
            );
            if name == "run.json" {
                let strip = |bytes: &[u8]| {
                    let mut v: serde_json::Value = serde_json::from_slice(bytes).unwrap();
                    v["wall_seconds"] = serde_json::Value::Null;
                    v
                };
                assert_eq!(strip(&x), strip(&y), "{engine}: run.json but wall_seconds");
            } else {
                assert!(x == y, "{engine}: {name} differs");
            }
        }
    }
    // An ensemble: every file, for any number of threads.
    let ensemble = |threads: &str, out: &Path| {
        let mut args = vec![
            "ensemble",
            "-q",
            "--replicas",
            "3",
            "--threads",
            threads,
            "--t-max",
            "30",
            "--out",
            path(out),
        ];
        args.extend_from_slice(&SMALL[..4]);
        cellagg_ok(&args);
    };
    let (one, two) = (dir.join("ens-1"), dir.join("ens-2"));
    ensemble("1", &one);
    ensemble("2", &two);
    let names = files(&one);
    assert_eq!(names, files(&two));
    for name in &names {
        assert!(
            std::fs::read(one.join(name)).unwrap() == std::fs::read(two.join(name)).unwrap(),
            "ensemble: {name} differs"
        );
    }
}

#[test]
fn messages_name_what_the_user_typed_and_say_it_once() {
    let dir = scratch("messages");
    let big = "9223372036854775808";
    for (flag, value) in [("--seed", big), ("--set", "seed=18446744073709551615")] {
        let out = dir.join(flag.trim_start_matches('-'));
        let mut args = vec!["run", "--t-max", "5", "--out", path(&out), flag, value];
        args.extend_from_slice(SMALL);
        cellagg_ok(&args);
        let seed = value.trim_start_matches("seed=");
        assert!(read(&out.join("run.json")).contains(&format!("\"seed\": {seed}")));
    }
    let file = dir.join("a-file");
    std::fs::write(&file, "").unwrap();
    let cases: &[(&[&str], &str, u8)] = &[
        (
            &["run", "--set", "seed=18446744073709551616"],
            "seed = \"18446744073709551616\" is out of range",
            2,
        ),
        (
            &["run", "--set", "n_c=10.0"],
            "n_c = 10.0 is out of range",
            2,
        ),
        (&["run", "-q", "--out", path(&file)], "File exists", 1),
        (
            &["compare", "--quick", "--only", "no-such-case"],
            "matches no case; the quick suite's cases are: ",
            2,
        ),
        (&["compare", "--quick", "--only", ""], "is empty", 2),
    ];
    for (args, want, code) in cases {
        let o = cellagg(args);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(i32::from(*code)), "{args:?}: {err}");
        assert!(err.contains(want), "{args:?}: expected {want:?} in {err}");
        assert_eq!(err.matches(want).count(), 1, "said once: {err}");
        assert!(!err.contains("invalid type"), "{args:?}: {err}");
    }
    let o = cellagg(&["run", "-q", "--out", path(&file)]);
    assert!(stderr(&o).contains(path(&file)), "{}", stderr(&o));
    // A damaged CSV file: its error once, with the file's name.
    let damaged = dir.join("damaged");
    run_small("kmc", 40, &damaged, &[]);
    let series = damaged.join("timeseries.csv");
    let text = read(&series);
    std::fs::write(&series, format!("{text}50,1\n")).unwrap();
    let o = cellagg(&["fit", path(&damaged)]);
    let err = stderr(&o);
    assert!(!o.status.success(), "{err}");
    assert!(err.contains("timeseries.csv"), "{err}");
    assert_eq!(
        err.matches("found record with").count(),
        1,
        "said once: {err}"
    );
}

#[test]
fn fit_and_plot_refuse_inputs_older_than_their_data() {
    let dir = scratch("fresh");
    let run = dir.join("run");
    let ok = |args: &[&str]| {
        cellagg_ok(args);
    };
    // Enough samples for the fits.
    let system = ["-q", "--set", "L=40", "--set", "n0=160", "--t-max", "200"];
    let mut args = vec!["run", "--checkpoint-every", "50", "--out", path(&run)];
    args.extend_from_slice(&system);
    ok(&args);
    ok(&["fit", path(&run)]);
    ok(&["plot", path(&run)]);
    std::thread::sleep(Duration::from_millis(20));
    // The series rewritten after the fit: the fit is stale.
    ok(&["resume", "-q", path(&run.join("checkpoint-50.ckpt"))]);
    let o = cellagg(&["plot", path(&run)]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("fit.json is older than"), "{err}");
    ok(&["fit", path(&run)]);
    ok(&["plot", path(&run)]);
    // A run's series beside an older ensemble table.
    let ens = dir.join("ensemble");
    let mut args = vec!["ensemble", "--replicas", "2", "--out", path(&ens)];
    args.extend_from_slice(&system);
    ok(&args);
    std::thread::sleep(Duration::from_millis(20));
    std::fs::write(
        ens.join("timeseries.csv"),
        read(&run.join("timeseries.csv")),
    )
    .unwrap();
    for command in ["fit", "plot"] {
        let o = cellagg(&[command, path(&ens)]);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{command}: {err}");
        assert!(err.contains("holds files of two runs"), "{command}: {err}");
    }
}
