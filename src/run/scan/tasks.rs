//! The scan folder and its tasks: [`prepare`] copies the spec and writes
//! `tasks.csv` before anything runs, a [`Selection`] picks tasks
//! (`--task I`, `--tasks I..J`, `--shard i/k`), and [`run_tasks`] runs
//! them in one rayon pool, replicas of every task side by side.
//!
//! Each task is a replica block ([`crate::run::replicas`]) in its own
//! folder, run under that folder's [`FolderLock`]: a task another process
//! holds is left to it ([`TaskOutcome::Busy`]), a complete one is skipped
//! ([`TaskOutcome::Complete`]), an interrupted one continues from its
//! checkpoints. After each run of a task, `task.json` ([`TaskInfo`]) gains
//! one entry saying when, where (host, Slurm job) and how long it ran; it is
//! provenance only, never compared.
//!
//! Cost: the replicas' run time on `threads` threads; the folder work is
//! O(tasks).

use super::spec::{Scan, Task, cell};
use super::{SPEC_FILE, ScanError, TASKS_FILE, at, task_folder};
use crate::io::files::write_atomic;
use crate::io::lock::{FolderLock, LockError};
use crate::io::table::csv_text;
use crate::run::ensemble::cap_threads;
use crate::run::replicas::{BlockOptions, ReplicaEnd, Start, run_block};
use crate::run::session::Status;
use serde::{Deserialize, Serialize};
use std::ops::Range;
use std::path::Path;
use std::sync::atomic::AtomicBool;
use std::time::{Instant, SystemTime, UNIX_EPOCH};

/// Which tasks a command runs.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Selection {
    /// Every task.
    All,
    /// One task (`--task I`, or `SLURM_ARRAY_TASK_ID`).
    One(usize),
    /// Tasks `I..J`, J excluded (`--tasks I..J`; `I..=J` includes J).
    Range(Range<usize>),
    /// Every task whose index is `index` modulo `count` (`--shard i/k`,
    /// 0 <= i < k): k shards together run every task once, and expensive
    /// points spread over the shards.
    Shard {
        /// The shard, from 0.
        index: usize,
        /// Number of shards.
        count: usize,
    },
}

impl Selection {
    /// Reads `I..J` (J excluded) or `I..=J` (J included).
    pub fn parse_range(s: &str) -> Result<Selection, String> {
        let bad = || format!("{s:?}: expected I..J (J excluded) or I..=J, e.g. 0..4");
        let (a, b) = s.split_once("..").ok_or_else(bad)?;
        let (b, inclusive) = match b.strip_prefix('=') {
            Some(b) => (b, true),
            None => (b, false),
        };
        let a: usize = a.trim().parse().map_err(|_| bad())?;
        let b: usize = b.trim().parse().map_err(|_| bad())?;
        let end = if inclusive {
            b.checked_add(1).ok_or_else(bad)?
        } else {
            b
        };
        if end <= a {
            return Err(format!("{s:?}: an empty range of tasks"));
        }
        Ok(Selection::Range(a..end))
    }

    /// Reads `i/k` (0 <= i < k).
    pub fn parse_shard(s: &str) -> Result<Selection, String> {
        let bad = || format!("{s:?}: expected i/k with 0 <= i < k, e.g. 0/4");
        let (i, k) = s.split_once('/').ok_or_else(bad)?;
        let index: usize = i.trim().parse().map_err(|_| bad())?;
        let count: usize = k.trim().parse().map_err(|_| bad())?;
        if index >= count {
            return Err(bad());
        }
        Ok(Selection::Shard { index, count })
    }

    /// The selected task indices of a scan of `count` tasks, in order.
    pub fn tasks(&self, count: usize) -> Result<Vec<usize>, ScanError> {
        let out_of_range = |what: String| {
            ScanError::Request(format!(
                "{what}: the scan has {count} tasks, 0 to {}",
                count.saturating_sub(1)
            ))
        };
        match self {
            Selection::All => Ok((0..count).collect()),
            Selection::One(i) if *i < count => Ok(vec![*i]),
            Selection::One(i) => Err(out_of_range(format!("task {i}"))),
            Selection::Range(r) if r.end <= count => Ok(r.clone().collect()),
            Selection::Range(r) => Err(out_of_range(format!("tasks {}..{}", r.start, r.end))),
            Selection::Shard { index, count: k } => Ok((*index..count).step_by(*k).collect()),
        }
    }
}

/// The text of `tasks.csv`: `task,point,<axes...>,first_replica,replicas,folder`.
pub fn tasks_csv(scan: &Scan) -> String {
    let mut header = vec!["task".to_string(), "point".to_string()];
    header.extend(scan.axes.iter().map(|a| a.name.clone()));
    header.extend(["first_replica", "replicas", "folder"].map(String::from));
    let rows = scan.tasks().map(|t| {
        let mut row = vec![t.index.to_string(), t.point.to_string()];
        row.extend(scan.values(t.point).map(|(_, v)| cell(v)));
        row.push(t.replicas.start.to_string());
        row.push((t.replicas.end - t.replicas.start).to_string());
        row.push(task_folder(t.index).display().to_string());
        row
    });
    csv_text(std::iter::once(header).chain(rows))
}

/// Reads the scan whose folder is `dir` (its `scan.toml`).
pub fn open(dir: &Path) -> Result<(Scan, String), ScanError> {
    let path = dir.join(SPEC_FILE);
    if !path.is_file() {
        return Err(ScanError::Request(format!(
            "{}: not a scan folder (no {SPEC_FILE})",
            dir.display()
        )));
    }
    Scan::read(&path)
}

/// Opens the scan folder `dir` for `scan` (spec `text`): creates it,
/// copies the spec to `scan.toml` (or checks that the one there expands to
/// the same tasks) and writes `tasks.csv`. Safe to call from several
/// processes at once: every write is atomic and of the same bytes.
pub fn prepare(dir: &Path, scan: &Scan, text: &str) -> Result<(), ScanError> {
    std::fs::create_dir_all(dir).map_err(at(dir))?;
    let spec = dir.join(SPEC_FILE);
    if spec.is_file() {
        let (there, _) = Scan::read(&spec)?;
        if there != *scan {
            return Err(ScanError::Request(format!(
                "{} holds another scan (its {SPEC_FILE} expands to other tasks); choose \
                 another folder, or continue that scan with `cellagg scan {}`",
                dir.display(),
                dir.display()
            )));
        }
    } else {
        write_atomic(&spec, text.as_bytes()).map_err(at(&spec))?;
    }
    let list = dir.join(TASKS_FILE);
    let csv = tasks_csv(scan);
    if std::fs::read_to_string(&list).ok().as_deref() != Some(csv.as_str()) {
        write_atomic(&list, csv.as_bytes()).map_err(at(&list))?;
    }
    Ok(())
}

/// The Slurm job a task ran in (from Slurm's environment variables).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SlurmJob {
    /// `SLURM_JOB_ID`.
    pub job_id: Option<String>,
    /// `SLURM_ARRAY_JOB_ID`.
    pub array_job_id: Option<String>,
    /// `SLURM_ARRAY_TASK_ID`.
    pub array_task_id: Option<String>,
    /// `SLURMD_NODENAME`.
    pub node: Option<String>,
}

/// Where a process runs tasks: recorded in `task.json`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Runner {
    /// The host name, when known.
    pub host: Option<String>,
    /// The Slurm job, inside one.
    pub slurm: Option<SlurmJob>,
}

impl Runner {
    /// This process's host and Slurm job.
    pub fn from_env() -> Runner {
        let var = |name: &str| std::env::var(name).ok().filter(|v| !v.is_empty());
        let host = std::fs::read_to_string("/proc/sys/kernel/hostname")
            .ok()
            .map(|h| h.trim().to_string())
            .filter(|h| !h.is_empty())
            .or_else(|| var("HOSTNAME"));
        let slurm = var("SLURM_JOB_ID").map(|job| SlurmJob {
            job_id: Some(job),
            array_job_id: var("SLURM_ARRAY_JOB_ID"),
            array_task_id: var("SLURM_ARRAY_TASK_ID"),
            node: var("SLURMD_NODENAME"),
        });
        Runner { host, slurm }
    }
}

/// One run of a task, in `task.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TaskRun {
    /// Start, in seconds since 1970 (UTC).
    pub started_unix: f64,
    /// End, in seconds since 1970 (UTC).
    pub ended_unix: f64,
    /// Wall-clock seconds.
    pub wall_seconds: f64,
    /// `finished` or `interrupted`.
    pub status: Status,
    /// Replicas kept, finished (of which continued from a checkpoint),
    /// interrupted and not started by this run.
    pub replicas: ReplicaCounts,
    /// Version of the binary.
    pub version: String,
    /// Its git commit, when known.
    pub git_commit: Option<String>,
    /// Where it ran.
    pub runner: Runner,
}

/// What one run of a task did with its replicas.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct ReplicaCounts {
    /// Finished by an earlier run.
    pub kept: usize,
    /// Finished by this run, from t = 0.
    pub started: usize,
    /// Finished by this run, continued from a checkpoint.
    pub resumed: usize,
    /// Stopped and checkpointed.
    pub interrupted: usize,
    /// Not started (a stop came first).
    pub not_started: usize,
}

/// A task's `task.json`: what it is and every run of it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TaskInfo {
    /// The task's index.
    pub task: usize,
    /// Its grid point.
    pub point: usize,
    /// The point's axis values.
    pub values: toml::Table,
    /// Its first replica.
    pub first_replica: u64,
    /// Its number of replicas.
    pub replicas: u64,
    /// Every run, oldest first.
    pub runs: Vec<TaskRun>,
}

impl TaskInfo {
    /// The `task.json` of `task` before its first run.
    pub fn new(scan: &Scan, task: &Task) -> TaskInfo {
        TaskInfo {
            task: task.index,
            point: task.point,
            values: scan
                .values(task.point)
                .map(|(k, v)| (k.to_string(), v.clone()))
                .collect(),
            first_replica: task.replicas.start,
            replicas: task.replicas.end - task.replicas.start,
            runs: Vec::new(),
        }
    }
}

/// Name of a task's provenance file inside its folder.
pub const TASK_INFO: &str = "task.json";

/// What became of a task in [`run_tasks`].
#[derive(Clone, Debug, PartialEq)]
pub enum TaskOutcome {
    /// Complete before this run: skipped.
    Complete,
    /// Ran to the end (this run's entry in `task.json`).
    Finished(TaskRun),
    /// Stopped by a request; its running replicas are checkpointed.
    Interrupted(TaskRun),
    /// Another process holds its folder: left to it.
    Busy,
    /// Not started: a stop was requested first (its folder is untouched).
    NotStarted,
}

/// Called by [`run_tasks`] as each task ends, with what became of it.
pub type OnTask<'a> = dyn Fn(&Task, &Result<TaskOutcome, ScanError>) + Sync + 'a;

/// How [`run_tasks`] runs.
pub struct RunOptions<'a> {
    /// Worker threads (0 = one per core), capped by [`cap_threads`].
    pub threads: usize,
    /// Set (by a signal handler) to stop at the next safe point.
    pub stop: Option<&'a AtomicBool>,
    /// Called with replica-sweeps done.
    pub progress: Option<&'a (dyn Fn(f64) + Sync)>,
    /// Called when a task ends, as it ends.
    pub on_task: Option<&'a OnTask<'a>>,
    /// Where this process runs.
    pub runner: Runner,
}

/// The number of threads [`run_tasks`] uses for `tasks` of `scan`, and a
/// note when fewer than asked.
pub fn threads_for(scan: &Scan, tasks: &[usize], threads: usize) -> (usize, Option<String>) {
    let replicas: u64 = tasks
        .iter()
        .map(|&i| {
            let t = scan.task(i);
            t.replicas.end - t.replicas.start
        })
        .sum();
    cap_threads(threads, replicas)
}

/// Runs the tasks `tasks` of `scan` (prepared in `dir`) and returns what
/// became of each, in the order given.
pub fn run_tasks(
    scan: &Scan,
    dir: &Path,
    tasks: &[usize],
    opts: &RunOptions<'_>,
) -> Vec<(usize, Result<TaskOutcome, ScanError>)> {
    use rayon::prelude::*;
    let (threads, _) = threads_for(scan, tasks, opts.threads);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("a thread pool can be built");
    pool.install(|| {
        tasks
            .par_iter()
            .map(|&i| {
                let task = scan.task(i);
                let outcome = run_task(scan, dir, &task, opts);
                if let Some(f) = opts.on_task {
                    f(&task, &outcome);
                }
                (i, outcome)
            })
            .collect()
    })
}

fn unix_now() -> f64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64())
}

fn run_task(
    scan: &Scan,
    dir: &Path,
    task: &Task,
    opts: &RunOptions<'_>,
) -> Result<TaskOutcome, ScanError> {
    if opts
        .stop
        .is_some_and(|s| s.load(std::sync::atomic::Ordering::Relaxed))
    {
        return Ok(TaskOutcome::NotStarted);
    }
    let folder = dir.join(task_folder(task.index));
    std::fs::create_dir_all(&folder).map_err(at(&folder))?;
    let lock = match FolderLock::acquire(&folder) {
        Ok(lock) => lock,
        Err(LockError::Io { path, source }) => return Err(ScanError::Io { path, source }),
        // Another process holds the task's folder.
        Err(_) => return Ok(TaskOutcome::Busy),
    };
    let started_unix = unix_now();
    let started = Instant::now();
    let block = scan.block(task);
    let report = run_block(
        &block,
        &lock,
        &BlockOptions {
            start: Start::Resume,
            threads: 0,
            stop: opts.stop,
            progress: opts.progress,
        },
    )?;
    if report.was_complete() {
        return Ok(TaskOutcome::Complete);
    }
    let count = |f: fn(&ReplicaEnd) -> bool| report.count(f);
    let run = TaskRun {
        started_unix,
        ended_unix: unix_now(),
        wall_seconds: started.elapsed().as_secs_f64(),
        status: if report.finished() {
            Status::Finished
        } else {
            Status::Interrupted
        },
        replicas: ReplicaCounts {
            kept: count(|e| *e == ReplicaEnd::Kept),
            started: count(|e| *e == ReplicaEnd::Finished { resumed: false }),
            resumed: count(|e| *e == ReplicaEnd::Finished { resumed: true }),
            interrupted: count(|e| matches!(e, ReplicaEnd::Interrupted(_))),
            not_started: count(|e| *e == ReplicaEnd::NotStarted),
        },
        version: crate::VERSION.to_string(),
        git_commit: crate::git_commit().map(str::to_string),
        runner: opts.runner.clone(),
    };
    let path = folder.join(TASK_INFO);
    let mut info = read_task_info(&folder)?.unwrap_or_else(|| TaskInfo::new(scan, task));
    info.runs.push(run.clone());
    let json = serde_json::to_vec_pretty(&info).expect("task.json is plain JSON");
    write_atomic(&path, &json).map_err(at(&path))?;
    drop(lock);
    Ok(if report.finished() {
        TaskOutcome::Finished(run)
    } else {
        TaskOutcome::Interrupted(run)
    })
}

/// A task folder's `task.json`, if there is one (an unreadable one counts
/// as none: it is provenance only).
pub fn read_task_info(folder: &Path) -> Result<Option<TaskInfo>, ScanError> {
    let path = folder.join(TASK_INFO);
    match std::fs::read(&path) {
        Ok(bytes) => Ok(serde_json::from_slice(&bytes).ok()),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(at(&path)(e)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn selections_pick_tasks_and_refuse_ones_the_scan_lacks() {
        assert_eq!(Selection::All.tasks(3).unwrap(), [0, 1, 2]);
        assert_eq!(Selection::One(2).tasks(3).unwrap(), [2]);
        let r = Selection::parse_range("1..3").unwrap();
        assert_eq!(r.tasks(5).unwrap(), [1, 2]);
        assert_eq!(
            Selection::parse_range("1..=3").unwrap().tasks(5).unwrap(),
            [1, 2, 3]
        );
        let shards: Vec<Vec<usize>> = (0..3)
            .map(|i| {
                Selection::parse_shard(&format!("{i}/3"))
                    .unwrap()
                    .tasks(7)
                    .unwrap()
            })
            .collect();
        assert_eq!(shards, [vec![0, 3, 6], vec![1, 4], vec![2, 5]]);
        let e = Selection::One(3).tasks(3).unwrap_err().to_string();
        assert!(e.contains("task 3: the scan has 3 tasks, 0 to 2"), "{e}");
        assert!(Selection::parse_range("0..9").unwrap().tasks(3).is_err());
        for bad in ["3..3", "a..b", "4", "2..1"] {
            assert!(Selection::parse_range(bad).is_err(), "{bad}");
        }
        for bad in ["2/2", "1", "x/3"] {
            assert!(Selection::parse_shard(bad).is_err(), "{bad}");
        }
    }
}
