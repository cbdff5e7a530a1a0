//! The output folder of one trajectory, shared by `run` and `resume`
//! (INTERFACE.md): `run.json`, `timeseries.csv` and `sizes.csv` at the
//! sample times, snapshots and per-cluster tables at their own times,
//! periodic checkpoints `checkpoint-<t>.ckpt` and the final
//! `checkpoint.ckpt`.
//!
//! A [`Session`] is opened on a folder ([`Session::start`] for a fresh run,
//! [`Session::resume`] to continue a checkpoint), [`Session::run`] drives the
//! simulation through its sample schedule, and [`Session::finish`] writes the
//! final checkpoint and `run.json`. The command line and library users go
//! through the same code.
//!
//! **One run per folder.** A session holds the folder's exclusive lock
//! ([`FolderLock`]) from opening to its end, so a second process writing the
//! same folder is refused at once. A fresh run starts only in an empty (or
//! new) folder; [`Session::start_replacing`] (`--force`) first removes the
//! files cellagg writes there ([`crate::io::folder`]). `run.json` records the
//! engine history ([`RunInfo::engines`]) besides the parameters, so that a
//! resume can tell whether the rows beside a checkpoint belong to it.
//!
//! **Resuming.** A checkpoint at time t is written after every sample at or
//! before t (see [`crate::run::driver::run`]), so a resume takes the samples
//! after t only and keeps the rows at or before t of the original
//! `timeseries.csv` and `sizes.csv` ([`carry_checked`]): the continued files
//! are byte-identical to those of an uninterrupted run. Before it writes
//! anything, a resume checks that the run beside the checkpoint is the
//! checkpoint's (its `run.json`: parameters but `t_max`, sample schedule,
//! an engine that was running at the checkpoint's time), that every row up
//! to t is readable and present, and that the row at t, when t is a sample
//! time, is the checkpoint's state. A partial last row (a run killed while
//! writing it) lies after the checkpoint and is dropped.
//!
//! **Failures.** `run.json` is rewritten atomically at the start (status
//! `running`) and at the end; a run that fails (a full disk, an invariant
//! mismatch) ends with status `failed` and the reason in `run.json`'s
//! `error`. Sample rows are flushed one sample at a time; a write that fails
//! cuts its file back to the last whole sample (and removes a half-written
//! per-time record), so the folder always ends on whole rows and every error
//! names its file.
//!
//! Costs: opening and carrying rows read the original files once (O(rows));
//! each sample costs one `stat` of each appended file besides the writes.

use crate::engine::{EngineKind, Simulation};
use crate::io::checkpoint::{self, Checkpoint, CheckpointError};
use crate::io::files::write_atomic;
use crate::io::folder::{self, FolderError};
use crate::io::lock::{FolderLock, LockError};
use crate::io::records::{SIZES_HEADER, cluster_table_path, push_size_rows, snapshot_path};
use crate::io::table::csv_text;
use crate::model::params::Params;
use crate::model::state::Counters;
use crate::observe::census::size_histogram;
use crate::observe::schedule::{SampleSpec, check_schedule};
use crate::observe::series::{Column, Sample};
use crate::run::driver::{self, AtTimes, Checkpoints, Observer, RunEnd, RunError, RunOptions};
use crate::run::observers::{ClusterTables, Sizes, Snapshots, Timeseries};
use serde::{Deserialize, Serialize};
use std::io;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::time::Instant;

/// Where a run is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Status {
    /// Started and not yet ended (or killed).
    Running,
    /// Every sample time was reached.
    Finished,
    /// Stopped by a request; continue it from `checkpoint.ckpt`.
    Interrupted,
    /// Stopped by an error (in `error`); continue it from its last
    /// checkpoint once the cause is removed.
    Failed,
}

/// A stretch of a trajectory simulated by one engine: from time `from`
/// (sweeps) to the next stretch's start, or to the run's time.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Stretch {
    /// The engine.
    pub engine: EngineKind,
    /// Where it took over, in sweeps (0 for a fresh run's first engine).
    pub from: f64,
}

/// Contents of `run.json`.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct RunInfo {
    /// Crate version.
    pub version: String,
    /// Git commit, when known.
    pub git_commit: Option<String>,
    /// Engine that produced the trajectory (the last one, after a switch).
    pub engine: EngineKind,
    /// The engine history: which engine simulated which stretch (a
    /// `resume --engine` adds one). Empty in files of earlier versions.
    #[serde(default)]
    pub engines: Vec<Stretch>,
    /// Every resolved parameter.
    pub params: Params,
    /// RNG seed (also in `params`).
    pub seed: u64,
    /// The `--samples` specification.
    pub samples: String,
    /// Where the run is.
    pub status: Status,
    /// Why the run failed (status `failed` only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
    /// Simulated time reached, in sweeps.
    pub time: f64,
    /// Wall-clock seconds of the run.
    pub wall_seconds: f64,
    /// Counts of actions by kind.
    pub counters: Counters,
    /// Free-form notes (for example an engine switch on resume).
    #[serde(default)]
    pub notes: Vec<String>,
}

impl RunInfo {
    /// What `run.json` says of `sim` (at its start, or a resume's) sampled
    /// at `samples`: status `running`, one engine from the current time.
    pub fn new(sim: &Simulation, samples: SampleSpec) -> RunInfo {
        let params = &sim.state.params;
        RunInfo {
            version: crate::VERSION.to_string(),
            git_commit: crate::git_commit().map(str::to_string),
            engine: sim.engine.kind(),
            engines: vec![Stretch {
                engine: sim.engine.kind(),
                from: sim.time(),
            }],
            seed: params.seed,
            params: params.clone(),
            samples: samples.to_string(),
            status: Status::Running,
            error: None,
            time: sim.time(),
            wall_seconds: 0.0,
            counters: sim.state.counters,
            notes: Vec::new(),
        }
    }
}

/// Writes `run.json` atomically.
pub fn write_run_info(dir: &Path, info: &RunInfo) -> io::Result<()> {
    let json = serde_json::to_vec_pretty(info).map_err(io::Error::other)?;
    write_atomic(&dir.join("run.json"), &json)
}

/// Reads `run.json`.
pub fn read_run_info(dir: &Path) -> Result<RunInfo, SessionError> {
    let path = dir.join("run.json");
    let bytes = std::fs::read(&path).map_err(at(&path))?;
    serde_json::from_slice(&bytes).map_err(|e| {
        SessionError::Mismatch(format!(
            "{}: not a run.json of cellagg: {e}",
            path.display()
        ))
    })
}

/// Why a session could not be opened, run or closed.
#[derive(Debug, thiserror::Error)]
pub enum SessionError {
    /// The request cannot be honoured (bad usage: exit code 2).
    #[error("{0}")]
    Request(String),
    /// The files beside a checkpoint are not its run's, or are damaged
    /// (bad input: exit code 2).
    #[error("{0}")]
    Mismatch(String),
    /// A file of the folder could not be written or read.
    #[error("{}: {error}", path.display())]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The OS error (its text is part of the message).
        error: io::Error,
    },
    /// Another process writes the folder.
    #[error(transparent)]
    Lock(#[from] LockError),
    /// The folder holds files of another run, or cannot be cleared.
    #[error(transparent)]
    Folder(#[from] FolderError),
    /// A checkpoint could not be written.
    #[error(transparent)]
    Checkpoint(#[from] CheckpointError),
    /// The run failed (an invariant check, or an observer could not write).
    #[error(transparent)]
    Run(#[from] RunError),
}

fn at(path: &Path) -> impl FnOnce(io::Error) -> SessionError + '_ {
    move |error| SessionError::Io {
        path: path.to_path_buf(),
        error,
    }
}

/// Files a run writes at times of their own, besides the samples.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Records {
    /// Times of the lattice pictures `snapshot-<t>.png`.
    pub snapshots: Vec<u64>,
    /// Times of the per-cluster tables `clusters-<t>.csv`.
    pub clusters_at: Vec<u64>,
}

impl Records {
    /// Every time these records need, unsorted.
    fn times(&self) -> impl Iterator<Item = u64> + '_ {
        self.snapshots.iter().chain(&self.clusters_at).copied()
    }

    /// Refuses times after `t_max` or, when resuming, not after the
    /// checkpoint's time `after`.
    fn check(&self, t_max: u64, after: Option<f64>) -> Result<(), SessionError> {
        for (flag, times) in [
            ("--snapshots", &self.snapshots),
            ("--clusters-at", &self.clusters_at),
        ] {
            if let Some(t) = times.iter().find(|&&t| t > t_max) {
                return Err(SessionError::Request(format!(
                    "{flag} {t}: after t_max = {t_max} sweeps"
                )));
            }
            if let Some(time) = after
                && let Some(t) = times.iter().find(|&&t| (t as f64) <= time)
            {
                return Err(SessionError::Request(format!(
                    "{flag} {t}: not after the checkpoint's time t = {time} sweeps \
                     (`cellagg snapshot` pictures a checkpoint itself)"
                )));
            }
        }
        Ok(())
    }
}

/// How [`Session::run`] behaves besides writing its files.
#[derive(Default)]
pub struct SessionOptions<'a> {
    /// Recompute the whole state every K simulated actions
    /// (`--check-invariants`).
    pub check_invariants: Option<u64>,
    /// Set (by a signal handler) to stop at the next safe point.
    pub stop: Option<&'a AtomicBool>,
    /// Called with the current time, about 200 times over the run.
    pub progress: Option<&'a dyn Fn(f64)>,
}

/// What a resume continues, and how (`cellagg resume`'s options).
#[derive(Clone, Debug)]
pub struct Resume<'a> {
    /// The checkpoint file; its folder holds the run so far.
    pub from: &'a Path,
    /// The run's sample times (the checkpoint's).
    pub samples: SampleSpec,
    /// Periodic checkpoints of the continuation.
    pub checkpoint_every: Option<u64>,
    /// Records of the continuation (all after the checkpoint's time).
    pub records: Records,
    /// Continue with this engine (`None`: the checkpoint's).
    pub engine: Option<EngineKind>,
    /// When the output folder is not the checkpoint's: remove the files
    /// cellagg wrote there first (`--force`), instead of refusing a
    /// non-empty folder.
    pub replace: bool,
    /// Notes for `run.json`.
    pub notes: Vec<String>,
}

/// One trajectory's output folder (see the module docs).
#[derive(Debug)]
pub struct Session {
    dir: PathBuf,
    info: RunInfo,
    samples: SampleSpec,
    checkpoint_every: Option<u64>,
    records: Records,
    /// Whether the run continues a checkpoint (no sample at its time).
    resumed: bool,
    started: Instant,
    warnings: Vec<String>,
    /// Held until the session ends.
    _lock: FolderLock,
    /// Whether `run.json` has its final status (else dropping the session
    /// records a failure).
    closed: bool,
}

/// Refuses schedules that would write an unreasonable number of rows or
/// checkpoint files ([`check_schedule`]), as a bad request.
pub fn check_limits(
    samples: SampleSpec,
    t_max: u64,
    checkpoint_every: Option<u64>,
) -> Result<(), SessionError> {
    check_schedule(samples, t_max, checkpoint_every)
        .map_err(|e| SessionError::Request(e.to_string()))
}

/// Creates `dir` if needed and takes its lock.
fn lock(dir: &Path) -> Result<FolderLock, SessionError> {
    std::fs::create_dir_all(dir).map_err(at(dir))?;
    Ok(FolderLock::acquire(dir)?)
}

/// The folder of a checkpoint file.
fn folder_of(file: &Path) -> &Path {
    match file.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    }
}

fn same_folder(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    }
}

impl Session {
    /// Opens `dir` (created if missing, and locked) for a fresh run of `sim`
    /// at t = 0: checks the request, refuses a folder that holds anything
    /// ([`folder::check_empty`]) and writes `run.json` with status
    /// `running`.
    pub fn start(
        dir: &Path,
        sim: &Simulation,
        samples: SampleSpec,
        checkpoint_every: Option<u64>,
        records: Records,
    ) -> Result<Session, SessionError> {
        Session::fresh(dir, sim, samples, checkpoint_every, records, false)
    }

    /// [`Session::start`] in a folder that may hold an earlier run: first
    /// removes every file cellagg writes there ([`folder::remove_outputs`],
    /// `cellagg run --force`); other files stay.
    pub fn start_replacing(
        dir: &Path,
        sim: &Simulation,
        samples: SampleSpec,
        checkpoint_every: Option<u64>,
        records: Records,
    ) -> Result<Session, SessionError> {
        Session::fresh(dir, sim, samples, checkpoint_every, records, true)
    }

    fn fresh(
        dir: &Path,
        sim: &Simulation,
        samples: SampleSpec,
        checkpoint_every: Option<u64>,
        records: Records,
        replace: bool,
    ) -> Result<Session, SessionError> {
        check_limits(samples, sim.state.params.t_max, checkpoint_every)?;
        records.check(sim.state.params.t_max, None)?;
        let lock = lock(dir)?;
        if replace {
            folder::remove_outputs(dir)?;
        } else {
            folder::check_empty(dir)?;
        }
        let info = RunInfo::new(sim, samples);
        Session::open(dir, lock, info, samples, checkpoint_every, records, false)
    }

    /// Opens `dir` to continue `sim`, restored from the checkpoint at
    /// `how.from` (whose folder holds the run so far), with `how.engine`
    /// when given. Checks the request and that the run beside the
    /// checkpoint is its own (see the module docs); carries the rows up to
    /// the checkpoint's time into `dir` ([`carry_checked`]); and writes
    /// `run.json` with the engine history and notes. `dir` is the
    /// checkpoint's folder (where records after the checkpoint's time of
    /// another trajectory are removed) or must be empty (see
    /// [`Resume::replace`]). A folder without the original `timeseries.csv`
    /// gives a warning ([`Session::warnings`]).
    pub fn resume(
        dir: &Path,
        sim: &mut Simulation,
        how: Resume<'_>,
    ) -> Result<Session, SessionError> {
        let time = sim.time();
        let t_max = sim.state.params.t_max;
        check_limits(how.samples, t_max, how.checkpoint_every)?;
        how.records.check(t_max, Some(time))?;
        let from_dir = folder_of(how.from);
        let dir_lock = lock(dir)?;
        let in_place = same_folder(dir, from_dir);
        // Held while the rows are read: no run may be writing them (other
        // resumes may read them at the same time).
        let _from_lock = if in_place {
            None
        } else {
            match FolderLock::acquire_shared(from_dir) {
                Ok(l) => Some(l),
                // A folder we may only read: nobody writes it either.
                Err(LockError::Io { .. }) => None,
                // A run writes it.
                Err(e) => return Err(e.into()),
            }
        };
        if in_place && how.replace {
            return Err(SessionError::Request(format!(
                "--force: {} is the checkpoint's own folder, whose files the resume continues; \
                 --force only clears another --out folder",
                dir.display()
            )));
        }
        if !in_place {
            if how.replace {
                folder::remove_outputs(dir)?;
            } else {
                folder::check_empty(dir)?;
            }
        }
        let from_engine = sim.engine.kind();
        let past = past_run(from_dir, how.from, sim, how.samples)?;
        let mut notes = how.notes;
        // The engine history up to the checkpoint's stretch, then the
        // continuation.
        let mut engines: Vec<Stretch> = match &past {
            Some(old) if !old.engines.is_empty() => {
                let last = covering(&old.engines, from_engine, time).unwrap_or(0);
                old.engines[..=last].to_vec()
            }
            _ => vec![Stretch {
                engine: from_engine,
                from: if past.is_some() { 0.0 } else { time },
            }],
        };
        let history_changes = past
            .as_ref()
            .is_some_and(|old| old.engines.len() > engines.len());
        let switch = how.engine.filter(|&k| k != from_engine);
        if let Some(kind) = switch {
            notes.push(format!(
                "engine switched from {from_engine} to {kind} on resume: the continuation has \
                 the same law but is not the trajectory the {from_engine} engine would have \
                 produced"
            ));
            sim.switch_engine(kind);
            engines.push(Stretch {
                engine: kind,
                from: time,
            });
        }
        let times = how.samples.times(t_max);
        let mut warnings = Vec::new();
        let expected = expected_rows(sim, time, &times);
        for (name, header, row) in [
            ("timeseries.csv", timeseries_header(), &expected.0),
            ("sizes.csv", SIZES_HEADER.to_string(), &expected.1),
        ] {
            let spec = Carry {
                name,
                header: &header,
                time,
                times: &times,
                row_at_time: row.as_deref(),
            };
            let carried = carry_checked(from_dir, dir, &spec)?;
            if carried == Carried::Missing && name == "timeseries.csv" {
                let note = format!(
                    "no timeseries.csv next to {}: the rows up to t = {time} are missing",
                    how.from.display()
                );
                warnings.push(note.clone());
                notes.push(note);
            }
        }
        if in_place && (switch.is_some() || history_changes) {
            let removed = folder::remove_records_after(dir, time)?;
            if !removed.is_empty() {
                notes.push(format!(
                    "removed {} records of times after t = {time} of the trajectory not taken",
                    removed.len()
                ));
            }
        }
        notes.push("wall_seconds counts this resume only".into());
        let info = RunInfo {
            engines,
            notes,
            ..RunInfo::new(sim, how.samples)
        };
        let mut session = Session::open(
            dir,
            dir_lock,
            info,
            how.samples,
            how.checkpoint_every,
            how.records,
            true,
        )?;
        session.warnings = warnings;
        Ok(session)
    }

    fn open(
        dir: &Path,
        lock: FolderLock,
        info: RunInfo,
        samples: SampleSpec,
        checkpoint_every: Option<u64>,
        records: Records,
        resumed: bool,
    ) -> Result<Session, SessionError> {
        let path = dir.join("run.json");
        write_run_info(dir, &info).map_err(at(&path))?;
        Ok(Session {
            dir: dir.to_path_buf(),
            info,
            samples,
            checkpoint_every,
            records,
            resumed,
            started: Instant::now(),
            warnings: Vec::new(),
            _lock: lock,
            closed: false,
        })
    }

    /// The folder.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// What `run.json` says so far.
    pub fn info(&self) -> &RunInfo {
        &self.info
    }

    /// Warnings raised while opening the folder (also in `run.json`'s notes).
    pub fn warnings(&self) -> &[String] {
        &self.warnings
    }

    /// Runs `sim` through the sample schedule up to its `t_max`, writing the
    /// folder's files (and `checkpoint-<t>.ckpt` every `checkpoint_every`
    /// sweeps). A stop request ends it early at a safe point
    /// ([`RunEnd::Interrupted`]). An error ends the session: `run.json`
    /// says `failed`, with the reason.
    pub fn run(
        &mut self,
        sim: &mut Simulation,
        opts: &SessionOptions<'_>,
    ) -> Result<RunEnd, SessionError> {
        let result = self.drive(sim, opts);
        if let Err(e) = &result {
            self.fail(sim, e);
        }
        result
    }

    fn drive(
        &mut self,
        sim: &mut Simulation,
        opts: &SessionOptions<'_>,
    ) -> Result<RunEnd, SessionError> {
        let t_max = sim.state.params.t_max;
        let times = self.samples.times(t_max);
        let append = self.resumed;
        let dir = self.dir.clone();
        let file = |name: &str| dir.join(name);
        let series = Timeseries::open(&dir, append).map_err(at(&file("timeseries.csv")))?;
        let sizes = Sizes::open(&dir, append).map_err(at(&file("sizes.csv")))?;
        let series = WholeRows::appended(file("timeseries.csv"), series)?;
        let sizes = WholeRows::appended(file("sizes.csv"), sizes)?;
        let mut series = AtTimes::new(times.iter().copied(), series);
        let mut sizes = AtTimes::new(times.iter().copied(), sizes);
        let snapshots = Snapshots::at(&dir, self.records.snapshots.iter().copied());
        let tables = ClusterTables::at(&dir, self.records.clusters_at.iter().copied());
        let mut snapshots = WholeRows::per_time(&dir, snapshot_path, snapshots);
        let mut tables = WholeRows::per_time(&dir, cluster_table_path, tables);
        let mut stops: Vec<u64> = times.iter().copied().chain(self.records.times()).collect();
        stops.sort_unstable();
        stops.dedup();
        let (samples, every) = (self.samples, self.checkpoint_every);
        let save = move |t: u64, sim: &Simulation| {
            Checkpoint::view(sim, samples, every)
                .write(&checkpoint::periodic_path(&dir, t))
                .map_err(|e| io::Error::other(e.to_string()))
        };
        let mut observers: Vec<&mut dyn Observer> =
            vec![&mut series, &mut sizes, &mut snapshots, &mut tables];
        let run_opts = RunOptions {
            check_invariants: opts.check_invariants,
            stop: opts.stop,
            progress: opts.progress,
            progress_ticks: 200,
            checkpoints: self
                .checkpoint_every
                .map(|every| Checkpoints { every, save: &save }),
        };
        Ok(driver::run(
            sim,
            &stops,
            !self.resumed,
            &mut observers,
            &run_opts,
        )?)
    }

    /// Records the failure `e` in `run.json` (best effort: the disk may be
    /// what failed).
    fn fail(&mut self, sim: &Simulation, e: &SessionError) {
        self.info.status = Status::Failed;
        self.info.error = Some(e.to_string());
        self.info.time = sim.time();
        self.info.wall_seconds += self.started.elapsed().as_secs_f64();
        self.info.counters = sim.state.counters;
        self.started = Instant::now();
        self.closed = write_run_info(&self.dir, &self.info).is_ok();
    }

    /// Ends the run: writes `checkpoint.ckpt` and `run.json` (status, time,
    /// wall-clock seconds, counters) and returns what `run.json` says.
    pub fn finish(mut self, sim: &Simulation, end: RunEnd) -> Result<RunInfo, SessionError> {
        if self.info.status == Status::Failed {
            return Err(SessionError::Request(format!(
                "the run in {} failed; it cannot be finished",
                self.dir.display()
            )));
        }
        if let Err(e) = Checkpoint::view(sim, self.samples, self.checkpoint_every)
            .write(&checkpoint::final_path(&self.dir))
        {
            let e = SessionError::from(e);
            self.fail(sim, &e);
            return Err(e);
        }
        self.info.status = match end {
            RunEnd::Finished => Status::Finished,
            RunEnd::Interrupted(_) => Status::Interrupted,
        };
        self.info.time = sim.time();
        self.info.wall_seconds += self.started.elapsed().as_secs_f64();
        self.info.counters = sim.state.counters;
        let path = self.dir.join("run.json");
        write_run_info(&self.dir, &self.info).map_err(at(&path))?;
        self.closed = true;
        Ok(self.info.clone())
    }
}

impl Drop for Session {
    /// A session dropped before [`Session::finish`] (a panic, or a caller
    /// that gave up) leaves `run.json` saying `failed`, not `running`.
    fn drop(&mut self) {
        if !self.closed {
            self.info.status = Status::Failed;
            self.info.error = Some(if std::thread::panicking() {
                "the program panicked (a bug: please report it)".into()
            } else {
                "the session ended before the run was finished".into()
            });
            let _ = write_run_info(&self.dir, &self.info);
        }
    }
}

/// The run beside a checkpoint (its folder's `run.json`), checked against
/// the checkpoint: `None` when the folder holds neither `run.json` nor rows.
fn past_run(
    from_dir: &Path,
    from: &Path,
    sim: &Simulation,
    samples: SampleSpec,
) -> Result<Option<RunInfo>, SessionError> {
    let has = |name: &str| from_dir.join(name).exists();
    if !has("run.json") {
        if let Some(name) = ["timeseries.csv", "sizes.csv"].into_iter().find(|n| has(n)) {
            return Err(SessionError::Mismatch(format!(
                "cannot tell whether {} belongs to {}: there is no run.json beside it \
                 (move the CSV files away to resume without the rows so far)",
                from_dir.join(name).display(),
                from.display()
            )));
        }
        return Ok(None);
    }
    let info = read_run_info(from_dir)?;
    let foreign = |what: String| {
        SessionError::Mismatch(format!(
            "{} is not the run of {}: {what}; resume into another --out folder, or from the \
             checkpoint of that run",
            from_dir.join("run.json").display(),
            from.display()
        ))
    };
    let params = &sim.state.params;
    let theirs = Params {
        t_max: params.t_max,
        ..info.params.clone()
    };
    if theirs != *params {
        return Err(foreign(format!(
            "its parameters differ ({})",
            differences(&info.params, params).join(", ")
        )));
    }
    if info.samples != samples.to_string() {
        return Err(foreign(format!(
            "its samples are {}, the checkpoint's {samples}",
            info.samples
        )));
    }
    let time = sim.time();
    let engine = sim.engine.kind();
    let stretches = &info.engines;
    if !stretches.is_empty() && covering(stretches, engine, time).is_none() {
        let history: Vec<String> = stretches
            .iter()
            .map(|s| format!("{} from t = {}", s.engine, s.from))
            .collect();
        return Err(foreign(format!(
            "the checkpoint is of the {engine} engine at t = {time}, but the run's engines were {}",
            history.join(", then ")
        )));
    }
    Ok(Some(info))
}

/// The last stretch of `stretches` in which `engine` ran at `time` (both
/// ends included: at a switch, a checkpoint of either engine fits).
fn covering(stretches: &[Stretch], engine: EngineKind, time: f64) -> Option<usize> {
    (0..stretches.len()).rev().find(|&i| {
        let s = stretches[i];
        let end = stretches.get(i + 1).map_or(f64::INFINITY, |n| n.from);
        s.engine == engine && s.from <= time && time <= end
    })
}

/// `key = x there, y in the checkpoint` for every parameter that differs
/// between `a` (a run.json's) and `b` (the checkpoint's), but `t_max`.
fn differences(a: &Params, b: &Params) -> Vec<String> {
    let as_map = |p: &Params| match serde_json::to_value(p) {
        Ok(serde_json::Value::Object(m)) => m,
        _ => serde_json::Map::new(),
    };
    let (a, b) = (as_map(a), as_map(b));
    a.iter()
        .filter(|(k, v)| *k != "t_max" && b.get(*k) != Some(v))
        .map(|(k, v)| {
            let other = b.get(k).map_or("?".to_string(), |w| w.to_string());
            format!("{k} = {v} there, {other} in the checkpoint")
        })
        .collect()
}

/// The header line of `timeseries.csv` (without its line end).
fn timeseries_header() -> String {
    std::iter::once("t")
        .chain(Column::ALL.iter().map(|c| c.name()))
        .collect::<Vec<_>>()
        .join(",")
}

/// The rows `timeseries.csv` and `sizes.csv` hold at the checkpoint's time,
/// when that is a sample time (otherwise nothing can be compared).
fn expected_rows(sim: &Simulation, time: f64, times: &[u64]) -> (Option<String>, Option<String>) {
    let t = time as u64;
    if t as f64 != time || times.binary_search(&t).is_err() {
        return (None, None);
    }
    let series = csv_text([Sample::of(&sim.state, t)]);
    let mut sizes = String::new();
    push_size_rows(&mut sizes, t, &size_histogram(&sim.state));
    (Some(series), Some(sizes))
}

/// The last column of `timeseries.csv` written by earlier builds (up to
/// 2122cf3: the validation controls' count of disconnected clusters), which
/// a resume drops.
const LEGACY_COLUMN: &str = "disconnected";

/// What [`carry_checked`] and [`carry_rows`] did.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Carried {
    /// The original file was found; this many rows were kept.
    Rows(usize),
    /// No original file was found; the new file starts empty.
    Missing,
}

/// What [`carry_checked`] carries and checks.
#[derive(Clone, Copy, Debug)]
pub struct Carry<'a> {
    /// The file name (`timeseries.csv`, `sizes.csv`).
    pub name: &'a str,
    /// Its header line, without the line end.
    pub header: &'a str,
    /// The checkpoint's time, in sweeps.
    pub time: f64,
    /// The new sample schedule, sorted.
    pub times: &'a [u64],
    /// The rows (with line ends) the file must hold at `time`, when known.
    pub row_at_time: Option<&'a str>,
}

/// Prepares `to_dir/<name>` (a CSV file of sample rows with a `t` column
/// first, sorted by t; several rows may share a t, as in `sizes.csv`) for a
/// resume at `time`: the header and the rows of `from_dir/<name>` whose `t`
/// is at most `time` and belongs to the new sample schedule `times`, written
/// atomically. `from_dir` and `to_dir` may be the same folder. Rows after
/// `time` (written after the checkpoint by a run that was killed later) are
/// dropped: the resumed run writes them again, identically; so are rows the
/// new schedule does not contain (the old t_max when a finished run is
/// extended), and a partial last row.
///
/// Nothing is written, and the error names the file and line, when the
/// header is not `header`, a whole row up to `time` cannot be read (wrong
/// number of fields, a `t` that is not a whole number, times out of order),
/// a sample time up to `time` has no row (or two, in a file of one row per
/// time), or the rows at `time` are not `row_at_time`.
pub fn carry_checked(
    from_dir: &Path,
    to_dir: &Path,
    c: &Carry<'_>,
) -> Result<Carried, SessionError> {
    let from = from_dir.join(c.name);
    let text = match std::fs::read(&from) {
        Ok(bytes) => bytes,
        Err(e) if e.kind() == io::ErrorKind::NotFound => {
            let to = to_dir.join(c.name);
            if to.exists() {
                write_atomic(&to, b"").map_err(at(&to))?;
            }
            return Ok(Carried::Missing);
        }
        Err(e) => return Err(at(&from)(e)),
    };
    let bad = |line: usize, what: String| {
        SessionError::Mismatch(format!(
            "{}, line {line}: {what}; nothing was changed",
            from.display()
        ))
    };
    let mut lines = text.split_inclusive(|&b| b == b'\n');
    let header = lines.next().unwrap_or_default();
    // A series written before the controls' `disconnected` column left
    // `timeseries.csv` ends with it (always 0 in a run of the model): its
    // rows are carried without it.
    let legacy = format!("{},{LEGACY_COLUMN}", c.header);
    let strip_last = header.strip_suffix(b"\n") == Some(legacy.as_bytes());
    if header.strip_suffix(b"\n") != Some(c.header.as_bytes()) && !strip_last {
        return Err(bad(
            1,
            format!(
                "the header is not this version's `{}` (written by another version of \
                 cellagg?)",
                c.header
            ),
        ));
    }
    let fields = c.header.split(',').count() + usize::from(strip_last);
    let one_row_per_time = c.name == "timeseries.csv";
    let mut out: Vec<u8> = format!("{}\n", c.header).into_bytes();
    let mut at_time = String::new();
    let mut kept: Vec<u64> = Vec::new();
    let mut last: Option<u64> = None;
    for (i, line) in lines.enumerate() {
        let number = i + 2;
        let Some(row) = line.strip_suffix(b"\n") else {
            break; // a partial last row, written when the run was killed
        };
        let row = std::str::from_utf8(row)
            .map_err(|_| bad(number, "an unreadable row (not text)".into()))?;
        let n = row.split(',').count();
        if n != fields {
            return Err(bad(
                number,
                format!("an unreadable row ({n} fields, the header has {fields})"),
            ));
        }
        let row = if strip_last {
            match row.rsplit_once(',') {
                Some((kept, "0")) => kept,
                _ => {
                    return Err(bad(
                        number,
                        format!("a {LEGACY_COLUMN} count other than 0 (not a run of the model)"),
                    ));
                }
            }
        } else {
            row
        };
        let line = format!("{row}\n");
        let line = line.as_bytes();
        let t: u64 = row
            .split(',')
            .next()
            .and_then(|f| f.parse().ok())
            .ok_or_else(|| bad(number, "an unreadable row (t is not a whole number)".into()))?;
        if last.is_some_and(|l| t < l || (one_row_per_time && t == l)) {
            return Err(bad(
                number,
                format!(
                    "a row out of order (t = {t} after t = {})",
                    last.unwrap_or(0)
                ),
            ));
        }
        last = Some(t);
        if t as f64 > c.time {
            break;
        }
        if c.times.binary_search(&t).is_ok() {
            out.extend_from_slice(line);
            if kept.last() != Some(&t) {
                kept.push(t);
            }
            if t as f64 == c.time {
                at_time.push_str(row);
                at_time.push('\n');
            }
        }
    }
    let wanted = c.times.iter().take_while(|&&t| t as f64 <= c.time);
    if let Some(t) = wanted.clone().find(|t| kept.binary_search(t).is_err()) {
        return Err(SessionError::Mismatch(format!(
            "{}: no row for the sample time t = {t}, before the checkpoint's time {}: the \
             series is not the whole run so far; nothing was changed",
            from.display(),
            c.time
        )));
    }
    if let Some(want) = c.row_at_time
        && at_time != want
    {
        return Err(SessionError::Mismatch(format!(
            "{}: the rows at t = {} differ from the checkpoint's state there: the series is \
             of another run; nothing was changed",
            from.display(),
            c.time
        )));
    }
    let to = to_dir.join(c.name);
    write_atomic(&to, &out).map_err(at(&to))?;
    Ok(Carried::Rows(kept.len()))
}

/// [`carry_checked`] of `timeseries.csv` or `sizes.csv` (named by `name`,
/// with this version's header) without a row to compare at `time`, for
/// callers that keep their own provenance (the replicas of an ensemble): an
/// unreadable or missing row is an `InvalidData` error whose text names
/// the file and line.
pub fn carry_rows(
    from_dir: &Path,
    to_dir: &Path,
    name: &str,
    time: f64,
    times: &[u64],
) -> io::Result<Carried> {
    let header = match name {
        "timeseries.csv" => timeseries_header(),
        "sizes.csv" => SIZES_HEADER.to_string(),
        _ => {
            return Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                format!("{name}: not a file of sample rows"),
            ));
        }
    };
    let spec = Carry {
        name,
        header: &header,
        time,
        times,
        row_at_time: None,
    };
    carry_checked(from_dir, to_dir, &spec).map_err(|e| match e {
        SessionError::Io { ref error, .. } => io::Error::new(error.kind(), e.to_string()),
        e => io::Error::new(io::ErrorKind::InvalidData, e.to_string()),
    })
}

/// What to do with a file whose write failed.
enum Repair {
    /// An appended file: cut it back to `whole` bytes, its length after the
    /// last sample that was written whole.
    Truncate { path: PathBuf, whole: u64 },
    /// Files of one time each (`path(dir, t)`): remove the one being
    /// written.
    Remove {
        dir: PathBuf,
        path: fn(&Path, u64) -> PathBuf,
    },
}

/// An observer whose file is repaired when a write fails (see [`Repair`]):
/// the folder ends on whole rows and whole files, and the error names the
/// file. After a failure the observer writes nothing more.
struct WholeRows<O> {
    inner: Option<O>,
    repair: Repair,
}

impl<O: Observer> WholeRows<O> {
    /// `inner` appends to `path`, which holds whole rows now.
    fn appended(path: PathBuf, inner: O) -> Result<WholeRows<O>, SessionError> {
        let whole = std::fs::metadata(&path).map_err(at(&path))?.len();
        Ok(WholeRows {
            inner: Some(inner),
            repair: Repair::Truncate { path, whole },
        })
    }

    /// `inner` writes `path(dir, t)` at time t.
    fn per_time(dir: &Path, path: fn(&Path, u64) -> PathBuf, inner: O) -> WholeRows<O> {
        WholeRows {
            inner: Some(inner),
            repair: Repair::Remove {
                dir: dir.to_path_buf(),
                path,
            },
        }
    }
}

impl<O: Observer> WholeRows<O> {
    /// Runs `op` on the inner observer for the file `path`, and repairs the
    /// folder when it fails.
    fn guarded(
        &mut self,
        path: PathBuf,
        op: impl FnOnce(&mut O) -> io::Result<()>,
    ) -> io::Result<()> {
        let Some(inner) = self.inner.as_mut() else {
            return Err(io::Error::other(format!(
                "{}: not written after an earlier failure",
                path.display()
            )));
        };
        let error = match op(inner) {
            Ok(()) => {
                if let Repair::Truncate { path, whole } = &mut self.repair {
                    *whole = std::fs::metadata(&*path)?.len();
                }
                return Ok(());
            }
            Err(e) => e,
        };
        // Dropped first: its buffer may still flush part of a row.
        drop(self.inner.take());
        let repaired = match &self.repair {
            Repair::Truncate { path, whole } => std::fs::OpenOptions::new()
                .write(true)
                .open(path)
                .and_then(|f| f.set_len(*whole)),
            Repair::Remove { .. } => match std::fs::remove_file(&path) {
                Err(e) if e.kind() != io::ErrorKind::NotFound => Err(e),
                _ => Ok(()),
            },
        };
        let message = match repaired {
            Ok(()) => format!("{}: {error}", path.display()),
            Err(r) => format!(
                "{}: {error} (and it could not be cut back to whole rows: {r})",
                path.display()
            ),
        };
        Err(io::Error::new(error.kind(), message))
    }
}

impl<O: Observer> Observer for WholeRows<O> {
    fn observe(&mut self, t: u64, state: &crate::model::state::State) -> io::Result<()> {
        let path = match &self.repair {
            Repair::Truncate { path, .. } => path.clone(),
            Repair::Remove { dir, path } => path(dir, t),
        };
        self.guarded(path, |inner| inner.observe(t, state))
    }

    /// A per-time file is whole once `observe` returns; an appended one
    /// may have a row pending, whose failure cuts it back like one of
    /// `observe`.
    fn flush(&mut self) -> io::Result<()> {
        match &self.repair {
            Repair::Truncate { path, .. } => {
                let path = path.clone();
                self.guarded(path, |inner| inner.flush())
            }
            Repair::Remove { .. } => self.inner.as_mut().map_or(Ok(()), |inner| inner.flush()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_checkpoint_at_an_engine_switch_fits_either_engine() {
        use EngineKind::{Kmc, Sweep};
        let history = [
            Stretch {
                engine: Kmc,
                from: 0.0,
            },
            Stretch {
                engine: Sweep,
                from: 40.0,
            },
        ];
        assert_eq!(covering(&history, Kmc, 20.0), Some(0));
        assert_eq!(covering(&history, Kmc, 40.0), Some(0));
        assert_eq!(covering(&history, Sweep, 40.0), Some(1));
        assert_eq!(covering(&history, Sweep, 1e9), Some(1));
        assert_eq!(covering(&history, Kmc, 40.5), None);
        assert_eq!(covering(&history, Sweep, 39.0), None);
    }
}
