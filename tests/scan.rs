//! Replica blocks through the command line: `ensemble` interrupted by a
//! signal and continued with `--resume`, the thread cap, and `scan` run
//! whole, task by task, as shards, as a Slurm array task (by its
//! environment), interrupted and continued, locked, merged and refused.
//! (A real Slurm scheduler and GNU parallel: `tests/slurm/scan.sh`.)

mod common;
use cellagg::io::table::Table;
use common::Scratch;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_cellagg");

/// A fresh empty folder for one test, removed when the test passes.
fn scratch(name: &str) -> Scratch {
    Scratch::new("scan", name)
}

fn run(args: &[&str]) -> Output {
    Command::new(BIN).args(args).output().unwrap()
}

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

/// Runs and insists on success; returns stderr.
fn ok(args: &[&str]) -> String {
    let o = run(args);
    assert!(o.status.success(), "{args:?}: {}", text(&o.stderr));
    text(&o.stderr)
}

/// Runs and insists on exit code `code`; returns stderr.
fn fails(args: &[&str], code: i32) -> String {
    let o = run(args);
    let err = text(&o.stderr);
    assert_eq!(o.status.code(), Some(code), "{args:?}: {err}");
    err
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn spawn(args: &[&str]) -> Child {
    Command::new(BIN)
        .args(args)
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// Waits (at most 60 s) until `path` exists.
fn wait_for(path: &Path) {
    let deadline = Instant::now() + Duration::from_secs(60);
    while !path.exists() {
        assert!(
            Instant::now() < deadline,
            "{} never appeared",
            path.display()
        );
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// Sends `signal` (e.g. "INT") to `child` and returns its output.
fn signal(child: Child, signal: &str) -> Output {
    let status = Command::new("kill")
        .args([&format!("-{signal}"), &child.id().to_string()])
        .status()
        .unwrap();
    assert!(status.success());
    child.wait_with_output().unwrap()
}

/// Every file below `dir` (relative path -> bytes), the lock file left out.
fn tree(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    let mut out = BTreeMap::new();
    let mut todo = vec![dir.to_path_buf()];
    while let Some(d) = todo.pop() {
        for entry in std::fs::read_dir(&d).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                todo.push(path);
            } else if path.file_name().unwrap() != ".cellagg.lock" {
                let bytes = std::fs::read(&path).unwrap();
                out.insert(path.strip_prefix(dir).unwrap().to_path_buf(), bytes);
            }
        }
    }
    out
}

fn assert_same_tree(a: &Path, b: &Path) {
    let (ta, tb) = (tree(a), tree(b));
    assert_eq!(
        ta.keys().collect::<Vec<_>>(),
        tb.keys().collect::<Vec<_>>(),
        "{} and {} hold other files",
        a.display(),
        b.display()
    );
    for (name, bytes) in &ta {
        assert!(bytes == &tb[name], "{} differs", name.display());
    }
}

/// An ensemble whose replicas take about half a second each (at 1dad1a7;
/// at t_max = 1.5e5 they took 0.03 s, and a signal meant for the second
/// replica could find it finished).
const SLOW: [&str; 10] = [
    "--set",
    "L=80",
    "--set",
    "n0=800",
    "--set",
    "beta=0.02",
    "--t-max",
    "10000000",
    "--samples",
    "lin:500000",
];

#[test]
fn an_interrupted_ensemble_keeps_its_replicas_and_resumes_to_the_same_bytes() {
    let dir = scratch("ensemble-sigint");
    let (cut, whole) = (dir.join("cut"), dir.join("whole"));
    let mut args = vec!["ensemble", "-q", "--replicas", "4"];
    args.extend(SLOW);
    let child = spawn(&[&args[..], &["--threads", "1", "--out", s(&cut)]].concat());
    wait_for(&cut.join("replicas/replica-0000/replica.json"));
    let o = signal(child, "INT");
    let err = text(&o.stderr);
    assert_eq!(o.status.code(), Some(130), "{err}");
    assert!(
        err.contains(&format!("cellagg ensemble --resume {}", s(&cut))),
        "{err}"
    );
    let info = std::fs::read_to_string(cut.join("ensemble.json")).unwrap();
    assert!(info.contains("\"status\": \"interrupted\""), "{info}");
    assert!(!cut.join("ensemble.csv").exists());
    let marker = std::fs::read_to_string(cut.join("replicas/replica-0000/replica.json")).unwrap();
    assert!(marker.contains("\"status\": \"finished\""), "{marker}");
    // With one thread, replica 1 was running: it is checkpointed.
    assert!(
        cut.join("replicas/replica-0001/checkpoint.ckpt").is_file(),
        "{err}"
    );

    let err = ok(&["ensemble", "-q", "--resume", s(&cut), "--threads", "2"]);
    assert!(err.contains("4 replicas to t = 10000000"), "{err}");
    assert!(!cut.join("replicas/replica-0001/checkpoint.ckpt").exists());
    ok(&[&args[..], &["--out", s(&whole), "--threads", "2"]].concat());
    assert_same_tree(&cut, &whole);

    let err = ok(&["ensemble", "--resume", s(&cut)]);
    assert!(err.contains("already finished; nothing to do"), "{err}");
}

#[test]
fn ensemble_resume_refuses_what_it_cannot_continue() {
    let dir = scratch("ensemble-refuse");
    let err = fails(&["ensemble", "--resume", s(&dir)], 2);
    assert!(err.contains("no ensemble.json"), "{err}");
    // --resume takes the folder's settings.
    let err = fails(&["ensemble", "--resume", s(&dir), "--replicas", "3"], 2);
    assert!(err.contains("cannot be used with"), "{err}");
    // A damaged checkpoint of a replica is named, with the way out.
    let ens = dir.join("ens");
    ok(&[
        "ensemble",
        "-q",
        "--replicas",
        "2",
        "--set",
        "L=20",
        "--set",
        "n0=40",
        "--t-max",
        "50",
        "--out",
        s(&ens),
    ]);
    let info = ens.join("ensemble.json");
    let json = std::fs::read_to_string(&info).unwrap();
    std::fs::write(&info, json.replace("\"finished\"", "\"interrupted\"")).unwrap();
    std::fs::remove_file(ens.join("replicas/replica-0001/replica.json")).unwrap();
    std::fs::write(
        ens.join("replicas/replica-0001/checkpoint.ckpt"),
        "CELLAGG junk",
    )
    .unwrap();
    let err = fails(&["ensemble", "--resume", s(&ens)], 1);
    assert!(err.contains("replica-0001/checkpoint.ckpt"), "{err}");
    assert!(err.contains("remove it to run replica 1 again"), "{err}");
}

#[test]
fn threads_are_capped_at_the_replicas_and_cores_with_a_note() {
    let dir = scratch("threads");
    let started = Instant::now();
    let err = ok(&[
        "ensemble",
        "-q",
        "--replicas",
        "2",
        "--threads",
        "100000",
        "--set",
        "L=20",
        "--set",
        "n0=40",
        "--t-max",
        "20",
        "--out",
        s(&dir),
    ]);
    assert!(err.contains("note: --threads 100000 capped to"), "{err}");
    assert!(err.contains("(2 replicas to run,"), "{err}");
    assert!(started.elapsed() < Duration::from_secs(20));
}

const SPEC: &str = r#"
replicas = 3
replicas_per_task = 2
seed = 11
samples = "log:8"
[params]
L = 30
t_max = 300
[axes]
n0 = [60, 120]
beta = { log = [0.005, 0.05], points = 2 }
"#;

/// The scan.csv of `dir` after merging it.
fn merged(dir: &Path) -> Vec<u8> {
    ok(&["scan", s(dir), "--merge"]);
    std::fs::read(dir.join("scan.csv")).unwrap()
}

#[test]
fn a_scan_merges_to_the_same_bytes_however_its_tasks_ran() {
    let dir = scratch("scan-ways");
    let spec = dir.join("spec.toml");
    std::fs::write(&spec, SPEC).unwrap();
    let spec = s(&spec);

    let whole = dir.join("whole");
    ok(&["scan", spec, "--out", s(&whole), "--threads", "2", "-q"]);
    let reference = merged(&whole);

    // Task by task, backwards; the task list is written before anything runs.
    let single = dir.join("single");
    ok(&["scan", spec, "--out", s(&single), "--task", "7"]);
    let list = std::fs::read_to_string(single.join("tasks.csv")).unwrap();
    assert_eq!(list.lines().count(), 1 + 8, "{list}");
    assert!(list.starts_with("task,point,n0,beta,first_replica,replicas,folder\n"));
    assert!(
        list.contains("\n7,3,120,0.05,11,1,tasks/task-0007\n"),
        "{list}"
    );
    for i in (0..7).rev() {
        ok(&["scan", s(&single), "--task", &i.to_string()]);
    }
    assert_eq!(merged(&single), reference);

    // Ranges, shards, and Slurm's array variable with no flag.
    let ranges = dir.join("ranges");
    ok(&["scan", spec, "--out", s(&ranges), "--tasks", "3..=7"]);
    ok(&["scan", spec, "--out", s(&ranges), "--tasks", "0..3"]);
    assert_eq!(merged(&ranges), reference);
    let shards = dir.join("shards");
    for i in 0..3 {
        ok(&[
            "scan",
            spec,
            "--out",
            s(&shards),
            "--shard",
            &format!("{i}/3"),
        ]);
    }
    assert_eq!(merged(&shards), reference);
    let array = dir.join("array");
    for i in 0..8 {
        let o = Command::new(BIN)
            .args(["scan", spec, "--out", s(&array)])
            .env("SLURM_ARRAY_TASK_ID", i.to_string())
            .env("SLURM_JOB_ID", (100 + i).to_string())
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", text(&o.stderr));
        assert!(text(&o.stderr).contains("1 of 8 tasks: 1 finished"));
    }
    assert_eq!(merged(&array), reference);
    let provenance = std::fs::read_to_string(array.join("scan.json")).unwrap();
    assert!(provenance.contains("\"job_id\": \"105\""), "{provenance}");

    // A second run skips every task.
    let err = ok(&["scan", s(&whole)]);
    assert!(err.contains("0 finished, 8 already complete"), "{err}");
    assert_eq!(merged(&whole), reference);

    // Point 0 is replicas 0..3 of the seed: the ensemble of its parameters.
    let ensemble = dir.join("ensemble");
    ok(&[
        "ensemble",
        "-q",
        "--replicas",
        "3",
        "--seed",
        "11",
        "--samples",
        "log:8",
        "--t-max",
        "300",
        "--set",
        "L=30",
        "--set",
        "n0=60",
        "--set",
        "beta=0.005",
        "--out",
        s(&ensemble),
    ]);
    let scan = Table::read(&whole.join("scan.csv")).unwrap();
    let ens = Table::read(&ensemble.join("ensemble.csv")).unwrap();
    let rows = ens.column("t").unwrap().len();
    assert_eq!(scan.column("t").unwrap().len(), 4 * rows);
    for name in ens
        .headers()
        .iter()
        .filter(|h| h.ends_with("_mean") || h.ends_with("_se"))
    {
        let (a, b) = (
            &scan.column(name).unwrap()[..rows],
            ens.column(name).unwrap(),
        );
        let same = a
            .iter()
            .zip(b)
            .all(|(x, y)| x.to_bits() == y.to_bits() || (x.is_nan() && y.is_nan()));
        assert!(same, "{name}: {a:?} vs {b:?}");
    }
    assert!(
        scan.column("n0").unwrap()[..rows]
            .iter()
            .all(|&v| v == 60.0)
    );
    assert!(scan.column("clusters_n").unwrap().iter().all(|&v| v == 3.0));
}

#[test]
fn merging_refuses_tasks_missing_unfinished_or_of_other_settings_by_name() {
    let dir = scratch("scan-refuse");
    let spec = dir.join("spec.toml");
    std::fs::write(&spec, SPEC).unwrap();
    let out = dir.join("out");
    ok(&["scan", s(&spec), "--out", s(&out), "--tasks", "0..4"]);
    let task = |i: usize| out.join(format!("tasks/task-{i:04}"));
    std::fs::remove_file(task(1).join("replicas/replica-0002/replica.json")).unwrap();
    let info = task(2).join("ensemble.json");
    let json = std::fs::read_to_string(&info).unwrap();
    std::fs::write(&info, json.replace("\"beta\": 0.05", "\"beta\": 0.5")).unwrap();
    let err = fails(&["scan", s(&out), "--merge"], 1);
    assert!(err.contains("6 of its 8 tasks are not ready"), "{err}");
    assert!(
        err.contains("tasks/task-0001 (n0 = 60, beta = 0.005; replicas 2..3): unfinished, 0 of 1"),
        "{err}"
    );
    assert!(
        err.contains("tasks/task-0002 (n0 = 60, beta = 0.05; replicas 3..5): run with other settings: beta = 0.5 (expected 0.05)"),
        "{err}"
    );
    assert!(
        err.contains("tasks/task-0007 (n0 = 120, beta = 0.05; replicas 11..12): not run"),
        "{err}"
    );
    assert!(!out.join("scan.csv").exists());
    // Running the scan again finishes task 1 but refuses to touch task 2.
    let err = fails(&["scan", s(&out)], 1);
    assert!(
        err.contains("task 2 (n0 = 60, beta = 0.05; replicas 3..5): error:"),
        "{err}"
    );
    assert!(
        err.contains("holds replicas of other settings: beta = 0.5 (expected 0.05)"),
        "{err}"
    );
}

#[test]
fn bad_scan_requests_exit_2_with_a_message() {
    let dir = scratch("scan-usage");
    let spec = dir.join("spec.toml");
    std::fs::write(&spec, SPEC).unwrap();
    let other = dir.join("other.toml");
    std::fs::write(&other, SPEC.replace("seed = 11", "seed = 12")).unwrap();
    let bad = dir.join("bad.toml");
    std::fs::write(
        &bad,
        "replicas = 2\n[axes]\nbeta = [0.1]\nn0 = [10, 100000]\n",
    )
    .unwrap();
    let out = dir.join("out");
    ok(&["scan", s(&spec), "--out", s(&out), "--task", "0"]);
    for (args, expected) in [
        (vec!["scan", s(&spec)], "--out DIR is needed"),
        (
            vec!["scan", s(&spec), "--out", s(&out), "--task", "8"],
            "task 8: the scan has 8 tasks, 0 to 7",
        ),
        (
            vec!["scan", s(&other), "--out", s(&out)],
            "holds another scan",
        ),
        (
            vec!["scan", s(&bad), "--out", s(&dir.join("b"))],
            "point 1 (beta = 0.1, n0 = 100000): n0 = 100000 is out of range",
        ),
        (vec!["scan", s(&dir), "--merge"], "not a scan folder"),
        (
            vec!["scan", s(&out), "--task", "1", "--shard", "0/2"],
            "cannot be used with",
        ),
    ] {
        let err = fails(&args, 2);
        assert!(err.contains(expected), "{args:?}: {err}");
    }
    let o = Command::new(BIN)
        .args(["scan", s(&out)])
        .env("SLURM_ARRAY_TASK_ID", "x")
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o.stderr).contains("SLURM_ARRAY_TASK_ID = \"x\" is not a task index"));
}

#[test]
fn the_slurm_script_is_written_without_running_a_task() {
    let dir = scratch("scan-slurm");
    let spec = dir.join("spec.toml");
    std::fs::write(&spec, SPEC).unwrap();
    let out = dir.join("out");
    let o = run(&[
        "scan",
        s(&spec),
        "--out",
        s(&out),
        "--slurm",
        "--throttle",
        "3",
        "--threads",
        "2",
        "--time",
        "1:00:00",
        "--mem",
        "1G",
        "--sbatch=--partition=short",
    ]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let said = text(&o.stdout);
    let abs = std::path::absolute(&out).unwrap();
    assert!(
        said.contains(&format!("cd {} && sbatch scan.sbatch", abs.display())),
        "{said}"
    );
    assert!(
        said.contains(&format!("cellagg scan {} --merge", abs.display())),
        "{said}"
    );
    let script = std::fs::read_to_string(out.join("scan.sbatch")).unwrap();
    for line in [
        "#SBATCH --array=0-7%3",
        "#SBATCH --cpus-per-task=2",
        "#SBATCH --time=1:00:00",
        "#SBATCH --mem=1G",
        "#SBATCH --output=logs/task-%a.log",
        "#SBATCH --partition=short",
    ] {
        assert!(script.lines().any(|l| l == line), "{line} in\n{script}");
    }
    assert!(
        script.contains(&format!("{BIN}}}\"")),
        "the same binary:\n{script}"
    );
    assert!(out.join("logs").is_dir() && out.join("tasks.csv").is_file());
    assert!(!out.join("tasks").exists(), "nothing ran");
    let err = fails(
        &[
            "scan",
            s(&spec),
            "--out",
            s(&out),
            "--slurm",
            "--time",
            "1h",
        ],
        2,
    );
    assert!(err.contains("--time \"1h\": expected Slurm's"), "{err}");
}

#[test]
fn an_interrupted_scan_continues_from_its_checkpoints_and_tasks_are_locked() {
    let dir = scratch("scan-sigterm");
    let spec = dir.join("spec.toml");
    // Long enough (about 0.5 s a replica at 1dad1a7) that the second
    // replica of task 0 is still running when the signal comes: at
    // t_max = 1e5 a replica took 0.03 s, and the signal sometimes found
    // task 0 finished.
    std::fs::write(
        &spec,
        "replicas = 2\nreplicas_per_task = 2\nsamples = \"lin:500000\"\n[params]\nL = 80\n\
         n0 = 800\nt_max = 10000000\n[axes]\nbeta = [0.02, 0.03]\n",
    )
    .unwrap();
    let (cut, whole) = (dir.join("cut"), dir.join("whole"));
    let child = spawn(&["scan", s(&spec), "--out", s(&cut), "--threads", "1", "-q"]);
    wait_for(&cut.join("tasks/task-0000/replicas/replica-0000/replica.json"));
    // Task 0 is running: a second worker leaves it alone.
    let err = ok(&["scan", s(&cut), "--task", "0"]);
    assert!(
        err.contains("task 0 (beta = 0.02; replicas 0..2): in use by another process, left to it"),
        "{err}"
    );
    let o = signal(child, "TERM");
    let err = text(&o.stderr);
    assert_eq!(o.status.code(), Some(130), "{err}");
    assert!(
        err.contains("run the same command again to continue"),
        "{err}"
    );
    assert!(
        cut.join("tasks/task-0000/replicas/replica-0001/checkpoint.ckpt")
            .is_file(),
        "{err}"
    );
    let err = ok(&["scan", s(&cut), "--threads", "2"]);
    assert!(err.contains("2 finished, 0 already complete"), "{err}");
    let task = std::fs::read_to_string(cut.join("tasks/task-0000/task.json")).unwrap();
    assert!(task.contains("\"resumed\": 1"), "{task}");
    ok(&["scan", s(&spec), "--out", s(&whole), "--threads", "2"]);
    assert_eq!(merged(&cut), merged(&whole));
}
