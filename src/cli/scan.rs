//! `cellagg scan`: parameter scans (INTERFACE.md "Scans"). Runs tasks of a
//! scan here (all, `--task I`, `--tasks I..J`, `--shard i/k`, or inside a
//! Slurm array `SLURM_ARRAY_TASK_ID`), merges them (`--merge`) or writes a
//! Slurm array script (`--slurm`); the work is `cellagg::run::scan`'s.

use super::UsageError;
use super::session::{EXIT_INTERRUPTED, install_signal_handlers};
use cellagg::run::scan::merge::merge;
use cellagg::run::scan::slurm::{SlurmOptions, write_script};
use cellagg::run::scan::tasks::{
    RunOptions, Runner, Selection, TaskOutcome, open, prepare, run_tasks, threads_for,
};
use cellagg::run::scan::{Scan, ScanError, Task};
use clap::Args;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Arguments of `cellagg scan`.
#[derive(Args, Debug)]
pub struct ScanArgs {
    /// The scan spec (TOML; see the README), or the folder of a scan (its
    /// `scan.toml` is the spec).
    #[arg(value_name = "SPEC.toml|DIR")]
    pub spec: PathBuf,
    /// The scan folder (needed with a spec file).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Worker threads (default: one per core, at most one per replica).
    /// With --slurm: CPUs per array task (default 1).
    #[arg(long, value_name = "T")]
    pub threads: Option<usize>,
    /// Run task I only (see DIR/tasks.csv).
    #[arg(long, value_name = "I", group = "which")]
    pub task: Option<usize>,
    /// Run tasks I..J (J excluded; I..=J includes it).
    #[arg(long, value_name = "I..J", group = "which", value_parser = Selection::parse_range)]
    pub tasks: Option<Selection>,
    /// Run shard i of k (0 <= i < k): the tasks whose index is i modulo k.
    #[arg(long, value_name = "i/k", group = "which", value_parser = Selection::parse_shard)]
    pub shard: Option<Selection>,
    /// Merge the finished tasks into DIR/scan.csv and DIR/scan.json.
    #[arg(long, conflicts_with_all = ["which", "slurm", "threads"])]
    pub merge: bool,
    /// Expand the tasks without running them and write DIR/scan.sbatch, a
    /// Slurm array job (submit it with `cd DIR && sbatch scan.sbatch`).
    #[arg(long, conflicts_with = "which")]
    pub slurm: bool,
    /// With --slurm: time limit per task, in Slurm's format (default:
    /// measured).
    #[arg(long, requires = "slurm", value_name = "D-HH:MM:SS")]
    pub time: Option<String>,
    /// With --slurm: memory per task, e.g. 2G (default: measured).
    #[arg(long, requires = "slurm", value_name = "SIZE")]
    pub mem: Option<String>,
    /// With --slurm: at most N array tasks at once [default: 32].
    #[arg(long, requires = "slurm", value_name = "N", value_parser = clap::value_parser!(u64).range(1..))]
    pub throttle: Option<u64>,
    /// With --slurm: seconds the speed measurement may take [default: 5].
    #[arg(long, requires = "slurm", value_name = "SECONDS")]
    pub measure: Option<f64>,
    /// With --slurm: an extra `#SBATCH` option (repeatable), e.g.
    /// `--sbatch=--partition=short`.
    #[arg(
        long = "sbatch",
        requires = "slurm",
        value_name = "OPTION",
        allow_hyphen_values = true
    )]
    pub sbatch: Vec<String>,
    /// No progress bar.
    #[arg(long, short)]
    pub quiet: bool,
}

fn usage_or(e: ScanError) -> anyhow::Error {
    if e.is_usage() {
        UsageError(e.to_string()).into()
    } else {
        e.into()
    }
}

/// The scan, its spec text and its folder.
fn locate(args: &ScanArgs) -> anyhow::Result<(Scan, String, PathBuf)> {
    if args.spec.is_dir() {
        let dir = args.spec.clone();
        if args.out.as_ref().is_some_and(|out| out != &dir) {
            return Err(UsageError(format!(
                "{} is a scan folder: give it alone, or a spec file with --out DIR",
                dir.display()
            ))
            .into());
        }
        let (scan, text) = open(&dir).map_err(usage_or)?;
        return Ok((scan, text, dir));
    }
    let Some(out) = args.out.clone() else {
        return Err(UsageError(format!(
            "--out DIR is needed with the spec file {} (or give a scan folder instead)",
            args.spec.display()
        ))
        .into());
    };
    let (scan, text) = Scan::read(&args.spec).map_err(usage_or)?;
    Ok((scan, text, out))
}

/// Runs, merges or scripts the scan.
pub fn run(args: ScanArgs) -> anyhow::Result<ExitCode> {
    let (scan, text, dir) = locate(&args)?;
    if args.merge {
        let (there, _) = open(&dir).map_err(usage_or)?;
        if there != scan {
            return Err(UsageError(format!(
                "{} holds another scan than {}",
                dir.display(),
                args.spec.display()
            ))
            .into());
        }
        let merged = merge(&dir).map_err(usage_or)?;
        for w in &merged.warnings {
            eprintln!("warning: {w}");
        }
        eprintln!(
            "merged {} tasks, {} grid points, {} rows -> {} and {}",
            scan.task_count(),
            merged.points,
            merged.rows,
            dir.join("scan.csv").display(),
            dir.join("scan.json").display()
        );
        return Ok(ExitCode::SUCCESS);
    }
    prepare(&dir, &scan, &text).map_err(usage_or)?;
    if args.slurm {
        return slurm(&args, &scan, &dir);
    }
    let selection = match (args.task, &args.tasks, &args.shard) {
        (Some(i), _, _) => Selection::One(i),
        (None, Some(s), _) | (None, None, Some(s)) => s.clone(),
        (None, None, None) => match std::env::var("SLURM_ARRAY_TASK_ID") {
            Ok(id) => Selection::One(id.trim().parse().map_err(|_| {
                UsageError(format!("SLURM_ARRAY_TASK_ID = {id:?} is not a task index"))
            })?),
            Err(_) => Selection::All,
        },
    };
    let tasks = selection.tasks(scan.task_count()).map_err(usage_or)?;
    run_here(&args, &scan, &dir, &selection, &tasks)
}

/// Runs `tasks` in this process, with a progress bar and a line per task.
fn run_here(
    args: &ScanArgs,
    scan: &Scan,
    dir: &Path,
    selection: &Selection,
    tasks: &[usize],
) -> anyhow::Result<ExitCode> {
    let (threads, note) = threads_for(scan, tasks, args.threads.unwrap_or(0));
    if let Some(note) = note {
        eprintln!("note: {note}");
    }
    let stop = install_signal_handlers()?;
    let total: u64 = tasks
        .iter()
        .map(|&i| {
            let t = scan.task(i);
            (t.replicas.end - t.replicas.start) * scan.points()[t.point].params.t_max
        })
        .sum();
    let bar = super::progress::bar(total, "replica-sweeps", args.quiet);
    bar.set_message(format!("{} tasks", tasks.len()));
    let progress = |sweeps: f64| bar.inc(sweeps.round() as u64);
    let on_task = |task: &Task, outcome: &Result<TaskOutcome, ScanError>| {
        let what = match outcome {
            Ok(TaskOutcome::Complete) => "already complete, skipped".to_string(),
            Ok(TaskOutcome::Finished(run)) => format!("finished in {:.1} s", run.wall_seconds),
            Ok(TaskOutcome::Interrupted(run)) => format!(
                "interrupted after {:.1} s, {} replicas checkpointed",
                run.wall_seconds, run.replicas.interrupted
            ),
            Ok(TaskOutcome::Busy) => "in use by another process, left to it".to_string(),
            Ok(TaskOutcome::NotStarted) => return,
            Err(e) => format!("error: {e}"),
        };
        bar.suspend(|| {
            eprintln!(
                "task {} ({}; replicas {}..{}): {what}",
                task.index,
                scan.label(task.point),
                task.replicas.start,
                task.replicas.end
            )
        });
    };
    let opts = RunOptions {
        threads,
        stop: Some(stop.as_ref()),
        progress: Some(&progress),
        on_task: Some(&on_task),
        runner: Runner::from_env(),
    };
    let results = run_tasks(scan, dir, tasks, &opts);
    bar.finish_and_clear();
    let count = |f: fn(&Result<TaskOutcome, ScanError>) -> bool| {
        results.iter().filter(|(_, r)| f(r)).count()
    };
    let finished = count(|r| matches!(r, Ok(TaskOutcome::Finished(_))));
    let complete = count(|r| matches!(r, Ok(TaskOutcome::Complete)));
    let busy = count(|r| matches!(r, Ok(TaskOutcome::Busy)));
    let interrupted =
        count(|r| matches!(r, Ok(TaskOutcome::Interrupted(_) | TaskOutcome::NotStarted)));
    let failed = count(|r| r.is_err());
    let which = match selection {
        Selection::All => format!("all {} tasks", tasks.len()),
        _ => format!("{} of {} tasks", tasks.len(), scan.task_count()),
    };
    eprintln!(
        "scan {}: {which}: {finished} finished, {complete} already complete, {busy} left to \
         other processes, {interrupted} interrupted or not started, {failed} failed",
        dir.display()
    );
    if failed > 0 {
        return Ok(ExitCode::FAILURE);
    }
    if interrupted > 0 {
        eprintln!(
            "interrupted: run the same command again to continue (finished replicas are \
             kept, the others continue from their checkpoints)"
        );
        return Ok(ExitCode::from(EXIT_INTERRUPTED));
    }
    let all_done = *selection == Selection::All && busy == 0;
    eprintln!(
        "{} merge with `cellagg scan {} --merge`",
        if all_done {
            "every task is finished:"
        } else {
            "once every task is finished,"
        },
        dir.display()
    );
    Ok(ExitCode::SUCCESS)
}

/// Writes `DIR/scan.sbatch` and says how to submit and merge.
fn slurm(args: &ScanArgs, scan: &Scan, dir: &Path) -> anyhow::Result<ExitCode> {
    let binary = std::env::current_exe()?;
    let opts = SlurmOptions {
        cpus: args.threads.unwrap_or(1).max(1),
        throttle: args.throttle.unwrap_or(32) as usize,
        time: args.time.clone(),
        mem: args.mem.clone(),
        measure_seconds: args.measure.unwrap_or(5.0).max(0.0),
        extra: args.sbatch.clone(),
        binary: std::fs::canonicalize(&binary).unwrap_or(binary),
    };
    if opts.time.is_none() || opts.mem.is_none() {
        eprintln!(
            "measuring the speed of the {} grid points (about {} s)...",
            scan.points().len(),
            opts.measure_seconds
        );
    }
    let written = write_script(dir, scan, &opts).map_err(usage_or)?;
    let n = scan.task_count();
    let abs = std::path::absolute(dir)?;
    println!(
        "wrote {}: {n} tasks (at most {} at once), {} CPU{} and {} of memory per task, time \
         limit {}",
        written.path.display(),
        opts.throttle.clamp(1, n),
        opts.cpus,
        if opts.cpus == 1 { "" } else { "s" },
        written.resources.mem,
        written.resources.time
    );
    for how in &written.resources.how {
        println!("  {how}");
    }
    println!("submit:  cd {} && sbatch scan.sbatch", abs.display());
    println!(
        "merge:   cellagg scan {} --merge   (once all {n} tasks have finished; their logs are \
         in {}, their outputs in {})",
        abs.display(),
        abs.join("logs").display(),
        abs.join("tasks").display()
    );
    Ok(ExitCode::SUCCESS)
}
