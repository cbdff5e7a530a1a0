//! Resumable blocks of replicas: the output folder of `ensemble` and of
//! every task of a `scan`.
//!
//! A [`Block`] is replicas `first .. first + count` of one parameter set,
//! engine and sample schedule. Replica k uses the k-th `jump()` of the
//! seed's stream ([`crate::engine::replica_stream`]), so its files depend
//! only on (parameters, engine, samples, k), wherever, whenever and on how
//! many threads it runs. The folder of a block:
//!
//! - `ensemble.json` ([`EnsembleInfo`]): the block, with status `running`,
//!   `interrupted` or `finished`;
//! - `replicas/replica-<k>/` (four digits at least): `timeseries.csv` and
//!   `sizes.csv`, streamed row by row while the replica runs;
//!   `checkpoint.ckpt` while it is interrupted; `replica.json`
//!   ([`ReplicaInfo`]), whose status `finished` marks the replica complete;
//! - `ensemble.csv` and `sizes.csv`: the statistics over the block's
//!   replicas ([`crate::run::ensemble`]), written once every replica is
//!   finished, from the replicas' files read back, so they are the same
//!   whether the replicas ran in one go or were resumed.
//!
//! [`run_block`] runs a block in a folder it holds the [`FolderLock`] of. A
//! stop request (SIGINT, SIGTERM) stops every running replica at the
//! engine's next safe point and checkpoints it; replicas not yet started
//! are not started. [`Start::Resume`] skips the finished replicas,
//! continues the checkpointed ones exactly from their checkpoints (the rows
//! up to the checkpoint's time are kept, later ones, written before a kill,
//! are dropped and written again: [`crate::run::session::carry_rows`]) and
//! starts the others from t = 0; [`Start::Fresh`] starts every replica from
//! t = 0. Either way a finished folder is byte-identical to that of an
//! uninterrupted run with the same binary.
//!
//! Cost: the replicas' own run time, in parallel ([`par_replicas`]); the
//! statistics read every replica's files once, O(replicas x samples).

use crate::engine::{EngineKind, Simulation};
use crate::io::checkpoint::{self, Checkpoint};
use crate::io::files::write_atomic;
use crate::io::lock::FolderLock;
use crate::io::records::Histogram;
use crate::io::table::{TableError, read_rows};
use crate::model::params::Params;
use crate::model::state::{Counters, StateError};
use crate::observe::schedule::SampleSpec;
use crate::observe::series::Sample;
use crate::run::driver::RunEnd;
use crate::run::ensemble::{
    EnsembleInfo, ReplicaOptions, par_replicas, run_replica_with, write_ensemble_csv,
    write_ensemble_info, write_ensemble_sizes_csv,
};
use crate::run::observers::{Sizes, Timeseries, replica_dir};
use crate::run::session::{Status, carry_rows};
use serde::{Deserialize, Serialize};
use std::io;
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

/// Name of a replica's completion marker inside its folder.
pub const REPLICA_INFO: &str = "replica.json";

/// Replicas `replicas` of one parameter set (whose `seed` is the base of
/// every replica's stream), engine and sample schedule.
#[derive(Clone, Debug, PartialEq)]
pub struct Block {
    /// Engine of every replica.
    pub engine: EngineKind,
    /// Every parameter.
    pub params: Params,
    /// Sample times.
    pub samples: SampleSpec,
    /// The replicas; replica k uses the k-th jump of `params.seed`.
    pub replicas: Range<u64>,
}

impl Block {
    /// What `ensemble.json` says of this block with `status`.
    pub fn info(&self, status: Status) -> EnsembleInfo {
        EnsembleInfo {
            version: crate::VERSION.to_string(),
            git_commit: crate::git_commit().map(str::to_string),
            engine: self.engine,
            params: self.params.clone(),
            seed: self.params.seed,
            first_replica: self.replicas.start,
            replicas: self.replicas.end - self.replicas.start,
            samples: self.samples.to_string(),
            status,
        }
    }

    /// The block an `ensemble.json` describes.
    pub fn from_info(info: &EnsembleInfo) -> Result<Block, String> {
        let samples = info.samples.parse().map_err(|e| format!("{e}"))?;
        let end = info
            .first_replica
            .checked_add(info.replicas)
            .ok_or("replica range overflows")?;
        Ok(Block {
            engine: info.engine,
            params: info.params.clone(),
            samples,
            replicas: info.first_replica..end,
        })
    }

    /// The sample times of every replica.
    pub fn times(&self) -> Vec<u64> {
        self.samples.times(self.params.t_max)
    }

    /// How the block that `info` describes differs from this one, in words
    /// (empty when it is this block).
    pub fn differences(&self, info: &EnsembleInfo) -> Vec<String> {
        let mut out = Vec::new();
        if info.engine != self.engine {
            out.push(format!("engine {} (expected {})", info.engine, self.engine));
        }
        out.extend(param_differences(&info.params, &self.params));
        if info.samples != self.samples.to_string() {
            out.push(format!(
                "samples {} (expected {})",
                info.samples, self.samples
            ));
        }
        let (first, count) = (self.replicas.start, self.replicas.end - self.replicas.start);
        if (info.first_replica, info.replicas) != (first, count) {
            out.push(format!(
                "replicas {}..{} (expected {first}..{})",
                info.first_replica,
                info.first_replica.saturating_add(info.replicas),
                first + count
            ));
        }
        out
    }
}

/// The parameters that differ between `found` and `expected`, as
/// `name = found (expected value)`.
pub fn param_differences(found: &Params, expected: &Params) -> Vec<String> {
    let as_map = |p: &Params| match serde_json::to_value(p) {
        Ok(serde_json::Value::Object(map)) => map,
        _ => unreachable!("parameters serialise to a JSON object"),
    };
    let (found, expected) = (as_map(found), as_map(expected));
    expected
        .iter()
        .filter(|(k, v)| found.get(*k) != Some(v))
        .map(|(k, v)| {
            let got = found
                .get(k)
                .map_or("nothing".to_string(), |f| f.to_string());
            format!("{k} = {got} (expected {v})")
        })
        .collect()
}

/// A replica's `replica.json`: written when it finishes (status
/// `finished`, the completion marker) or is interrupted (status
/// `interrupted`, beside its `checkpoint.ckpt`). No wall-clock time, so a
/// resumed replica's folder equals an uninterrupted one's.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ReplicaInfo {
    /// The replica's index (its stream is the seed's after this many jumps).
    pub replica: u64,
    /// `finished` or `interrupted`.
    pub status: Status,
    /// Simulated time reached, in sweeps.
    pub time: f64,
    /// Counts of actions by kind.
    pub counters: Counters,
}

/// Whether [`run_block`] starts every replica anew or continues the folder.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Start {
    /// Every replica from t = 0 (earlier files of these replicas are
    /// replaced).
    Fresh,
    /// Finished replicas are kept, checkpointed ones continued, the others
    /// started.
    Resume,
}

/// How [`run_block`] runs.
pub struct BlockOptions<'a> {
    /// Fresh or resumed.
    pub start: Start,
    /// Worker threads (0 = the current rayon pool; see [`par_replicas`]).
    pub threads: usize,
    /// Set (by a signal handler) to stop at the next safe point.
    pub stop: Option<&'a AtomicBool>,
    /// Called with replica-sweeps done (finished or checkpointed work
    /// counts at once), so that the calls add up to replicas x t_max.
    pub progress: Option<&'a (dyn Fn(f64) + Sync)>,
}

/// What became of one replica in [`run_block`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ReplicaEnd {
    /// Finished before this run: kept as it was.
    Kept,
    /// Ran to the end; `resumed` when it continued a checkpoint.
    Finished {
        /// Whether it continued a checkpoint.
        resumed: bool,
    },
    /// Stopped at this time and checkpointed.
    Interrupted(f64),
    /// Not started because a stop was requested first.
    NotStarted,
}

/// What [`run_block`] did.
#[derive(Debug)]
pub struct BlockReport {
    /// Every replica of the block, in order, with what became of it.
    pub replicas: Vec<(u64, ReplicaEnd)>,
    /// When every replica is finished: their samples, in replica order
    /// (as `ensemble.csv` was computed from them).
    pub samples: Option<Vec<Vec<Sample>>>,
}

impl BlockReport {
    /// Whether every replica is finished and the statistics are written.
    pub fn finished(&self) -> bool {
        self.samples.is_some()
    }

    /// Whether the block was complete before this run (nothing ran).
    pub fn was_complete(&self) -> bool {
        self.replicas.iter().all(|(_, e)| *e == ReplicaEnd::Kept)
    }

    /// How many replicas ended as `which` says.
    pub fn count(&self, which: impl Fn(&ReplicaEnd) -> bool) -> usize {
        self.replicas.iter().filter(|(_, e)| which(e)).count()
    }
}

/// Why a block could not be run or read.
#[derive(Debug, thiserror::Error)]
pub enum BlockError {
    /// The folder holds another block.
    #[error(
        "{} holds replicas of other settings: {}; remove that folder to run them anew",
        dir.display(),
        differences.join(", ")
    )]
    Other {
        /// The folder.
        dir: PathBuf,
        /// What differs, in words.
        differences: Vec<String>,
    },
    /// A file could not be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The OS error.
        source: io::Error,
    },
    /// A file of the folder is not what this block writes.
    #[error("{}: {reason}", path.display())]
    Invalid {
        /// The file.
        path: PathBuf,
        /// What is wrong with it.
        reason: String,
    },
    /// A replica's checkpoint cannot be continued.
    #[error(
        "cannot continue {}: {reason}; remove it to run replica {replica} again from t = 0",
        path.display()
    )]
    Checkpoint {
        /// The checkpoint.
        path: PathBuf,
        /// Its replica.
        replica: u64,
        /// Why.
        reason: String,
    },
    /// A replica could not be deposited.
    #[error("replica {replica}: {source}")]
    State {
        /// The replica.
        replica: u64,
        /// The deposition's error.
        source: StateError,
    },
    /// A replica's table could not be read back.
    #[error(transparent)]
    Table(#[from] TableError),
}

fn at(path: &Path) -> impl FnOnce(io::Error) -> BlockError + '_ {
    move |source| BlockError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// Reads a JSON file written by this module; `None` when it is absent.
fn read_json<T: serde::de::DeserializeOwned>(path: &Path) -> Result<Option<T>, BlockError> {
    let bytes = match std::fs::read(path) {
        Ok(b) => b,
        Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(at(path)(e)),
    };
    serde_json::from_slice(&bytes)
        .map(Some)
        .map_err(|e| BlockError::Invalid {
            path: path.to_path_buf(),
            reason: e.to_string(),
        })
}

/// The `ensemble.json` of `dir`, if there is one.
pub fn read_ensemble_info(dir: &Path) -> Result<Option<EnsembleInfo>, BlockError> {
    read_json(&dir.join("ensemble.json"))
}

fn write_info(dir: &Path, info: &EnsembleInfo) -> Result<(), BlockError> {
    write_ensemble_info(dir, info).map_err(at(&dir.join("ensemble.json")))
}

fn remove_if_present(path: &Path) -> Result<(), BlockError> {
    match std::fs::remove_file(path) {
        Err(e) if e.kind() != io::ErrorKind::NotFound => Err(at(path)(e)),
        _ => Ok(()),
    }
}

/// Where a block's folder stands.
#[derive(Clone, Debug, PartialEq)]
pub enum BlockState {
    /// No `ensemble.json`: never started.
    Missing,
    /// The folder holds another block (what differs, in words).
    Other(Vec<String>),
    /// Started: this many of its replicas are finished.
    Unfinished(u64),
    /// Every replica finished and the statistics written.
    Complete,
}

/// Where the folder `dir` of `block` stands (reads `ensemble.json` and
/// the replicas' markers).
pub fn block_state(block: &Block, dir: &Path) -> Result<BlockState, BlockError> {
    let Some(info) = read_ensemble_info(dir)? else {
        return Ok(BlockState::Missing);
    };
    let differences = block.differences(&info);
    if !differences.is_empty() {
        return Ok(BlockState::Other(differences));
    }
    let mut finished = 0;
    for k in block.replicas.clone() {
        if replica_finished(&replica_dir(dir, k), k)? {
            finished += 1;
        }
    }
    let complete = info.status == Status::Finished
        && finished == block.replicas.end - block.replicas.start
        && dir.join("ensemble.csv").is_file();
    Ok(if complete {
        BlockState::Complete
    } else {
        BlockState::Unfinished(finished)
    })
}

fn replica_finished(rdir: &Path, k: u64) -> Result<bool, BlockError> {
    let info: Option<ReplicaInfo> = read_json(&rdir.join(REPLICA_INFO))?;
    Ok(info.is_some_and(|i| i.replica == k && i.status == Status::Finished))
}

/// Runs `block` in the folder held by `lock` (see the module docs) and
/// writes its statistics once every replica is finished. With
/// [`Start::Resume`], a complete folder is left as it is.
pub fn run_block(
    block: &Block,
    lock: &FolderLock,
    opts: &BlockOptions<'_>,
) -> Result<BlockReport, BlockError> {
    let dir = lock.dir();
    let every = || block.replicas.clone();
    if opts.start == Start::Resume {
        match block_state(block, dir)? {
            BlockState::Other(differences) => {
                return Err(BlockError::Other {
                    dir: dir.to_path_buf(),
                    differences,
                });
            }
            BlockState::Complete => {
                if let Some(p) = opts.progress {
                    p((block.params.t_max * (block.replicas.end - block.replicas.start)) as f64);
                }
                return Ok(BlockReport {
                    replicas: every().map(|k| (k, ReplicaEnd::Kept)).collect(),
                    samples: None,
                });
            }
            BlockState::Missing | BlockState::Unfinished(_) => {}
        }
    } else {
        for name in ["ensemble.csv", "sizes.csv"] {
            remove_if_present(&dir.join(name))?;
        }
    }
    write_info(dir, &block.info(Status::Running))?;
    let times = block.times();
    let ends = par_replicas(every(), opts.threads, |k| {
        run_one(block, dir, k, &times, opts)
    });
    let mut replicas = Vec::with_capacity(ends.len());
    for (k, end) in every().zip(ends) {
        replicas.push((k, end?));
    }
    let all_finished = replicas
        .iter()
        .all(|(_, e)| matches!(e, ReplicaEnd::Kept | ReplicaEnd::Finished { .. }));
    if !all_finished {
        write_info(dir, &block.info(Status::Interrupted))?;
        return Ok(BlockReport {
            replicas,
            samples: None,
        });
    }
    let samples = every()
        .map(|k| read_replica_series(dir, k, &times))
        .collect::<Result<Vec<_>, _>>()?;
    let path = dir.join("ensemble.csv");
    write_ensemble_csv(&path, &samples).map_err(at(&path))?;
    let sizes = every()
        .map(|k| read_replica_sizes(dir, k, &times))
        .collect::<Result<Vec<_>, _>>()?;
    let sizes: Vec<&[_]> = sizes.iter().map(Vec::as_slice).collect();
    let path = dir.join("sizes.csv");
    write_ensemble_sizes_csv(&path, &sizes).map_err(at(&path))?;
    write_info(dir, &block.info(Status::Finished))?;
    Ok(BlockReport {
        replicas,
        samples: Some(samples),
    })
}

/// Runs (or keeps, or continues) replica `k` of `block` in `dir`.
fn run_one(
    block: &Block,
    dir: &Path,
    k: u64,
    times: &[u64],
    opts: &BlockOptions<'_>,
) -> Result<ReplicaEnd, BlockError> {
    let rdir = replica_dir(dir, k);
    let ckpt = checkpoint::final_path(&rdir);
    let marker = rdir.join(REPLICA_INFO);
    let advanced = |sweeps: f64| {
        if let Some(p) = opts.progress {
            p(sweeps);
        }
    };
    let resume = opts.start == Start::Resume;
    if resume && replica_finished(&rdir, k)? {
        // A checkpoint left by a kill between the marker and its removal.
        remove_if_present(&ckpt)?;
        advanced(block.params.t_max as f64);
        return Ok(ReplicaEnd::Kept);
    }
    if opts.stop.is_some_and(|s| s.load(Ordering::Relaxed)) {
        return Ok(ReplicaEnd::NotStarted);
    }
    let (mut sim, resumed) = if resume && ckpt.is_file() {
        let sim = continue_checkpoint(block, k, &ckpt)?;
        for name in ["timeseries.csv", "sizes.csv"] {
            let path = rdir.join(name);
            carry_rows(&rdir, &rdir, name, sim.time(), times).map_err(at(&path))?;
        }
        advanced(sim.time());
        (sim, true)
    } else {
        std::fs::create_dir_all(&rdir).map_err(at(&rdir))?;
        remove_if_present(&marker)?;
        remove_if_present(&ckpt)?;
        let sim = Simulation::replica(&block.params, block.engine, k)
            .map_err(|source| BlockError::State { replica: k, source })?;
        (sim, false)
    };
    let series_path = rdir.join("timeseries.csv");
    let sizes_path = rdir.join("sizes.csv");
    let mut series = Timeseries::open(&rdir, resumed).map_err(at(&series_path))?;
    let mut sizes = Sizes::open(&rdir, resumed).map_err(at(&sizes_path))?;
    let replica_opts = ReplicaOptions {
        progress: Some(&advanced),
        stop: opts.stop,
        resumed,
    };
    let end = run_replica_with(
        &mut sim,
        times,
        &mut [&mut series, &mut sizes],
        &replica_opts,
    )
    .map_err(at(&rdir))?;
    drop((series, sizes));
    let info = |status| ReplicaInfo {
        replica: k,
        status,
        time: sim.time(),
        counters: sim.state.counters,
    };
    let write_marker = |info: &ReplicaInfo| {
        let json = serde_json::to_vec_pretty(info).map_err(io::Error::other);
        json.and_then(|j| write_atomic(&marker, &j))
            .map_err(at(&marker))
    };
    match end {
        RunEnd::Finished => {
            for path in [&series_path, &sizes_path] {
                std::fs::File::open(path)
                    .and_then(|f| f.sync_all())
                    .map_err(at(path))?;
            }
            write_marker(&info(Status::Finished))?;
            remove_if_present(&ckpt)?;
            Ok(ReplicaEnd::Finished { resumed })
        }
        RunEnd::Interrupted(t) => {
            Checkpoint::view(&sim, block.samples, None)
                .write(&ckpt)
                .map_err(|e| BlockError::Checkpoint {
                    path: ckpt.clone(),
                    replica: k,
                    reason: e.to_string(),
                })?;
            write_marker(&info(Status::Interrupted))?;
            Ok(ReplicaEnd::Interrupted(t))
        }
    }
}

/// Restores replica `k`'s checkpoint, refusing one of another block.
fn continue_checkpoint(block: &Block, k: u64, path: &Path) -> Result<Simulation, BlockError> {
    let refuse = |reason: String| BlockError::Checkpoint {
        path: path.to_path_buf(),
        replica: k,
        reason,
    };
    let ckpt = Checkpoint::read(path).map_err(|e| refuse(e.to_string()))?;
    let mut differences = param_differences(&ckpt.params, &block.params);
    if ckpt.engine_kind() != block.engine {
        differences.push(format!(
            "engine {} (expected {})",
            ckpt.engine_kind(),
            block.engine
        ));
    }
    if ckpt.samples != block.samples {
        differences.push(format!(
            "samples {} (expected {})",
            ckpt.samples, block.samples
        ));
    }
    if !differences.is_empty() {
        return Err(refuse(format!(
            "it belongs to another run: {}",
            differences.join(", ")
        )));
    }
    ckpt.restore().map_err(|e| refuse(e.to_string()))
}

/// Replica `k`'s `timeseries.csv` in the block folder `dir`, read back;
/// its sample times must be `times`.
pub fn read_replica_series(dir: &Path, k: u64, times: &[u64]) -> Result<Vec<Sample>, BlockError> {
    let path = replica_dir(dir, k).join("timeseries.csv");
    let samples: Vec<Sample> = read_rows(&path)?;
    if !samples.iter().map(|s| s.t).eq(times.iter().copied()) {
        return Err(BlockError::Invalid {
            path,
            reason: format!(
                "{} sample rows, not the {} of the schedule",
                samples.len(),
                times.len()
            ),
        });
    }
    Ok(samples)
}

/// Replica `k`'s `sizes.csv` in the block folder `dir`, read back as one
/// histogram per sample time of `times`.
fn read_replica_sizes(
    dir: &Path,
    k: u64,
    times: &[u64],
) -> Result<Vec<(u64, Histogram)>, BlockError> {
    let path = replica_dir(dir, k).join("sizes.csv");
    let rows: Vec<(u64, usize, usize)> = read_rows(&path)?;
    let mut out: Vec<(u64, Histogram)> = times.iter().map(|&t| (t, Vec::new())).collect();
    let mut at_time = 0;
    for (t, size, count) in rows {
        while at_time < out.len() && out[at_time].0 < t {
            at_time += 1;
        }
        match out.get_mut(at_time) {
            Some((time, hist)) if *time == t => hist.push((size, count)),
            _ => {
                return Err(BlockError::Invalid {
                    path,
                    reason: format!("a row at t = {t}, not a sample time in order"),
                });
            }
        }
    }
    Ok(out)
}
