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
//! Resuming: a checkpoint at time t is written after every sample at or
//! before t (see [`crate::run::driver::run`]), so a resume takes the samples
//! after t only and keeps the rows at or before t of the original
//! `timeseries.csv` and `sizes.csv` ([`carry_rows`]): the continued files
//! are byte-identical to those of an uninterrupted run.
//!
//! `run.json` is rewritten atomically at the start (status `running`) and at
//! the end; sample rows are flushed one at a time; so an interrupted or
//! killed run leaves whole files.

use crate::engine::{EngineKind, Simulation};
use crate::io::checkpoint::{self, Checkpoint, CheckpointError};
use crate::io::files::write_atomic;
use crate::model::params::Params;
use crate::model::state::Counters;
use crate::observe::schedule::SampleSpec;
use crate::run::driver::{self, AtTimes, Checkpoints, Observer, RunEnd, RunError, RunOptions};
use crate::run::observers::{ClusterTables, Sizes, Snapshots, Timeseries};
use serde::{Deserialize, Serialize};
use std::io;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::time::Instant;

/// Most sample rows a run may be asked for (`--samples lin:K` with a huge
/// t_max would otherwise allocate forever).
pub const MAX_SAMPLES: u64 = 10_000_000;

/// Most periodic checkpoints a run may be asked for.
pub const MAX_CHECKPOINTS: u64 = 1_000_000;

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
}

/// Contents of `run.json`.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct RunInfo {
    /// Crate version.
    pub version: String,
    /// Git commit, when known.
    pub git_commit: Option<String>,
    /// Engine that produced the trajectory.
    pub engine: EngineKind,
    /// Every resolved parameter.
    pub params: Params,
    /// RNG seed (also in `params`).
    pub seed: u64,
    /// The `--samples` specification.
    pub samples: String,
    /// Where the run is.
    pub status: Status,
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

/// Writes `run.json` atomically.
pub fn write_run_info(dir: &Path, info: &RunInfo) -> io::Result<()> {
    let json = serde_json::to_vec_pretty(info).map_err(io::Error::other)?;
    write_atomic(&dir.join("run.json"), &json)
}

/// Why a session could not be opened, run or closed.
#[derive(Debug, thiserror::Error)]
pub enum SessionError {
    /// The request cannot be honoured (bad usage: exit code 2).
    #[error("{0}")]
    Request(String),
    /// A file of the folder could not be written or read.
    #[error("{path}: {source}")]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The OS error.
        source: io::Error,
    },
    /// A checkpoint could not be written.
    #[error(transparent)]
    Checkpoint(#[from] CheckpointError),
    /// The run failed (an invariant check, or an observer could not write).
    #[error(transparent)]
    Run(#[from] RunError),
}

fn at(path: &Path) -> impl FnOnce(io::Error) -> SessionError + '_ {
    move |source| SessionError::Io {
        path: path.to_path_buf(),
        source,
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
}

/// Refuses schedules that would write an unreasonable number of rows or
/// checkpoint files.
pub fn check_limits(
    samples: SampleSpec,
    t_max: u64,
    checkpoint_every: Option<u64>,
) -> Result<(), SessionError> {
    if let SampleSpec::Lin(k) = samples
        && t_max / k > MAX_SAMPLES
    {
        return Err(SessionError::Request(format!(
            "--samples {samples} with t_max = {t_max} asks for {} sample rows; at most \
             {MAX_SAMPLES} are allowed (use a larger K or log:K)",
            t_max / k
        )));
    }
    if let Some(every) = checkpoint_every
        && t_max / every > MAX_CHECKPOINTS
    {
        return Err(SessionError::Request(format!(
            "--checkpoint-every {every} with t_max = {t_max} asks for {} checkpoint files; \
             at most {MAX_CHECKPOINTS} are allowed",
            t_max / every
        )));
    }
    Ok(())
}

impl Session {
    /// Opens `dir` (created if missing) for a fresh run of `sim` at t = 0:
    /// checks the request and writes `run.json` with status `running`.
    pub fn start(
        dir: &Path,
        sim: &Simulation,
        samples: SampleSpec,
        checkpoint_every: Option<u64>,
        records: Records,
    ) -> Result<Session, SessionError> {
        Session::open(
            dir,
            sim,
            samples,
            checkpoint_every,
            records,
            None,
            Vec::new(),
        )
    }

    /// Opens `dir` to continue `sim`, restored from the checkpoint at
    /// `from` (whose folder holds the run so far): checks the request,
    /// carries the rows up to the checkpoint's time into `dir` (see
    /// [`carry_rows`]) and writes `run.json` with `notes`. A folder without
    /// the original `timeseries.csv` gives a warning ([`Session::warnings`]).
    pub fn resume(
        dir: &Path,
        from: &Path,
        sim: &Simulation,
        samples: SampleSpec,
        checkpoint_every: Option<u64>,
        records: Records,
        mut notes: Vec<String>,
    ) -> Result<Session, SessionError> {
        let time = sim.time();
        check_limits(samples, sim.state.params.t_max, checkpoint_every)?;
        records.check(sim.state.params.t_max, Some(time))?;
        std::fs::create_dir_all(dir).map_err(at(dir))?;
        let from_dir = match from.parent() {
            Some(p) if !p.as_os_str().is_empty() => p,
            _ => Path::new("."),
        };
        let times = samples.times(sim.state.params.t_max);
        let mut warnings = Vec::new();
        for name in ["timeseries.csv", "sizes.csv"] {
            let carried =
                carry_rows(from_dir, dir, name, time, &times).map_err(at(&dir.join(name)))?;
            if carried == Carried::Missing && name == "timeseries.csv" {
                let note = format!(
                    "no timeseries.csv next to {}: the rows up to t = {time} are missing",
                    from.display()
                );
                warnings.push(note.clone());
                notes.push(note);
            }
        }
        notes.push("wall_seconds counts this resume only".into());
        let mut session = Session::open(
            dir,
            sim,
            samples,
            checkpoint_every,
            records,
            Some(time),
            notes,
        )?;
        session.warnings = warnings;
        Ok(session)
    }

    fn open(
        dir: &Path,
        sim: &Simulation,
        samples: SampleSpec,
        checkpoint_every: Option<u64>,
        records: Records,
        resumed_at: Option<f64>,
        notes: Vec<String>,
    ) -> Result<Session, SessionError> {
        let params = &sim.state.params;
        check_limits(samples, params.t_max, checkpoint_every)?;
        records.check(params.t_max, resumed_at)?;
        std::fs::create_dir_all(dir).map_err(at(dir))?;
        let info = RunInfo {
            version: crate::VERSION.to_string(),
            git_commit: crate::git_commit().map(str::to_string),
            engine: sim.engine.kind(),
            seed: params.seed,
            params: params.clone(),
            samples: samples.to_string(),
            status: Status::Running,
            time: sim.time(),
            wall_seconds: 0.0,
            counters: sim.state.counters,
            notes,
        };
        let path = dir.join("run.json");
        write_run_info(dir, &info).map_err(at(&path))?;
        Ok(Session {
            dir: dir.to_path_buf(),
            info,
            samples,
            checkpoint_every,
            records,
            resumed: resumed_at.is_some(),
            started: Instant::now(),
            warnings: Vec::new(),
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
    /// ([`RunEnd::Interrupted`]).
    pub fn run(
        &mut self,
        sim: &mut Simulation,
        opts: &SessionOptions<'_>,
    ) -> Result<RunEnd, SessionError> {
        let t_max = sim.state.params.t_max;
        let times = self.samples.times(t_max);
        let append = self.resumed;
        let file = |name: &str| self.dir.join(name);
        let series = Timeseries::open(&self.dir, append).map_err(at(&file("timeseries.csv")))?;
        let sizes = Sizes::open(&self.dir, append).map_err(at(&file("sizes.csv")))?;
        let mut series = AtTimes::new(times.iter().copied(), series);
        let mut sizes = AtTimes::new(times.iter().copied(), sizes);
        let mut snapshots = Snapshots::at(&self.dir, self.records.snapshots.iter().copied());
        let mut tables = ClusterTables::at(&self.dir, self.records.clusters_at.iter().copied());
        let mut stops: Vec<u64> = times.iter().copied().chain(self.records.times()).collect();
        stops.sort_unstable();
        stops.dedup();
        let (dir, samples, every) = (self.dir.clone(), self.samples, self.checkpoint_every);
        let save = move |t: u64, sim: &Simulation| {
            Checkpoint::capture(sim, samples, every)
                .write(&checkpoint::periodic_path(&dir, t))
                .map_err(io::Error::other)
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

    /// Ends the run: writes `checkpoint.ckpt` and `run.json` (status, time,
    /// wall-clock seconds, counters) and returns what `run.json` says.
    pub fn finish(mut self, sim: &Simulation, end: RunEnd) -> Result<RunInfo, SessionError> {
        Checkpoint::capture(sim, self.samples, self.checkpoint_every)
            .write(&checkpoint::final_path(&self.dir))?;
        self.info.status = match end {
            RunEnd::Finished => Status::Finished,
            RunEnd::Interrupted(_) => Status::Interrupted,
        };
        self.info.time = sim.time();
        self.info.wall_seconds += self.started.elapsed().as_secs_f64();
        self.info.counters = sim.state.counters;
        let path = self.dir.join("run.json");
        write_run_info(&self.dir, &self.info).map_err(at(&path))?;
        Ok(self.info)
    }
}

/// What [`carry_rows`] did.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Carried {
    /// The original file was found; this many rows were kept.
    Rows(usize),
    /// No original file was found; the new file starts empty.
    Missing,
}

/// Prepares `to_dir/<name>` (a CSV file of sample rows with a `t` column,
/// sorted by t; several rows may share a t, as in `sizes.csv`) for a resume
/// at `time`: the header and the complete rows of `from_dir/<name>` whose
/// `t` is at most `time` and belongs to the new sample schedule `times`
/// (sorted), written atomically. `from_dir` and `to_dir` may be the same
/// folder. Rows after `time` (written after the checkpoint by a run that
/// was killed later) are dropped: the resumed run writes them again,
/// identically; so are rows the new schedule does not contain (the old
/// t_max when a finished run is extended).
pub fn carry_rows(
    from_dir: &Path,
    to_dir: &Path,
    name: &str,
    time: f64,
    times: &[u64],
) -> io::Result<Carried> {
    let from = from_dir.join(name);
    let text = match std::fs::read(&from) {
        Ok(bytes) => bytes,
        Err(e) if e.kind() == io::ErrorKind::NotFound => {
            let to = to_dir.join(name);
            if to.exists() {
                write_atomic(&to, b"")?;
            }
            return Ok(Carried::Missing);
        }
        Err(e) => return Err(e),
    };
    let mut out: Vec<u8> = Vec::with_capacity(text.len());
    let mut rows = 0;
    let mut lines = text.split_inclusive(|&b| b == b'\n');
    let mut t_column = None;
    if let Some(header) = lines.next()
        && header.ends_with(b"\n")
    {
        t_column = std::str::from_utf8(header)
            .ok()
            .and_then(|h| h.trim_end().split(',').position(|c| c == "t"));
        if t_column.is_some() {
            out.extend_from_slice(header);
        }
    }
    if let Some(col) = t_column {
        for line in lines {
            if !line.ends_with(b"\n") {
                break; // a partial last row
            }
            let t = std::str::from_utf8(line)
                .ok()
                .and_then(|l| l.trim_end().split(',').nth(col))
                .and_then(|f| f.parse::<u64>().ok());
            match t {
                Some(t) if (t as f64) <= time => {
                    if times.binary_search(&t).is_ok() {
                        out.extend_from_slice(line);
                        rows += 1;
                    }
                }
                _ => break,
            }
        }
    }
    write_atomic(&to_dir.join(name), &out)?;
    Ok(Carried::Rows(rows))
}
