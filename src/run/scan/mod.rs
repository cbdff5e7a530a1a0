//! Parameter scans: grids of ensembles that run on one machine, as shards,
//! under GNU parallel or as a Slurm job array, and merge to the same bytes
//! (INTERFACE.md "Scans", `cellagg scan`).
//!
//! - [`spec`]: the spec (fixed parameters, axes, replicas per point and per
//!   task) expanded into grid points and tasks, and how every replica's
//!   random stream derives from the base seed;
//! - [`tasks`]: the scan folder, the task list `tasks.csv`, choosing tasks
//!   (`--task`, `--tasks`, `--shard`) and running them;
//! - [`merge`]: `scan.csv` and `scan.json` from the tasks' folders;
//! - [`slurm`]: the array script `scan.sbatch`, with time and memory per
//!   task from a short measurement.
//!
//! The scan folder `DIR`:
//!
//! - `scan.toml`: the spec, copied there by the first command; a command
//!   with a spec that expands to other tasks is refused;
//! - `tasks.csv`: `task,point,<axes...>,first_replica,replicas,folder`,
//!   one row per task, written before anything runs;
//! - `tasks/task-<iiii>/`: one replica block per task
//!   ([`crate::run::replicas`]: an ensemble folder whose replicas keep
//!   their checkpoints and completion markers), locked by the process that
//!   runs it, and its provenance `task.json` ([`tasks::TaskInfo`]);
//! - `scan.csv` and `scan.json`, written by the merge;
//! - `scan.sbatch` and `logs/task-<i>.log`, with `--slurm`.
//!
//! A task's results depend only on the spec and the task's index, so any
//! subset of tasks, run anywhere in any order, gives the files one process
//! would; a finished task is skipped and an interrupted one continues from
//! its checkpoints.

pub mod merge;
pub mod slurm;
pub mod spec;
pub mod tasks;

use crate::run::replicas::BlockError;
use std::path::{Path, PathBuf};

pub use spec::{Scan, Task};

/// The spec inside a scan folder.
pub const SPEC_FILE: &str = "scan.toml";
/// The task list inside a scan folder.
pub const TASKS_FILE: &str = "tasks.csv";

/// The folder of task `index` inside the scan folder `dir`, relative to it:
/// `tasks/task-0007` (four digits at least).
pub fn task_folder(index: usize) -> PathBuf {
    Path::new("tasks").join(format!("task-{index:04}"))
}

/// Why a scan could not be read, run or merged.
#[derive(Debug, thiserror::Error)]
pub enum ScanError {
    /// The spec cannot be read or expanded (bad usage).
    #[error("{0}")]
    Spec(String),
    /// A request the scan cannot honour, such as a task it does not have
    /// (bad usage).
    #[error("{0}")]
    Request(String),
    /// A file could not be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// A task's folder could not be run or read.
    #[error(transparent)]
    Block(#[from] BlockError),
    /// The merge found tasks missing, unfinished or run with other
    /// settings.
    #[error(
        "cannot merge {}: {} of its {tasks} tasks are not ready:\n{}",
        dir.display(),
        problems.len(),
        problems.join("\n")
    )]
    Incomplete {
        /// The scan folder.
        dir: PathBuf,
        /// Number of tasks of the scan.
        tasks: usize,
        /// One line per task that is not ready, naming it and why.
        problems: Vec<String>,
    },
}

impl ScanError {
    /// Whether the error is the user's request (exit code 2).
    pub fn is_usage(&self) -> bool {
        matches!(self, ScanError::Spec(_) | ScanError::Request(_))
    }
}

fn at(path: &Path) -> impl FnOnce(std::io::Error) -> ScanError + '_ {
    move |source| ScanError::Io {
        path: path.to_path_buf(),
        source,
    }
}
