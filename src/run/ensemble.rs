//! Independent replicas of one parameter set, run in parallel, and their
//! statistics (`ensemble.csv`, the ensemble's `sizes.csv`, `ensemble.json`).
//!
//! Replica k uses the k-th `jump()` of the seed's stream
//! ([`crate::engine::replica_stream`]), so its trajectory depends only on
//! (parameters, engine, k): results are identical for any number of threads.
//! [`run_replica_with`] is the one replica runner (the `ensemble` and `scan`
//! commands through [`crate::run::replicas`], and the validation suite
//! through [`run_replica`]); [`par_replicas`] runs many in parallel and
//! returns them in replica order, on at most [`cap_threads`] threads.

use crate::engine::{Engine, Simulation};
use crate::io::records::Histogram;
use crate::io::table::{Num, write_csv};
use crate::observe::series::{Column, Sample};
use crate::run::driver::{self, Observer, RunEnd, RunOptions};
use crate::run::session::Status;
use rayon::prelude::*;
use std::collections::BTreeMap;
use std::io;
use std::path::Path;
use std::sync::atomic::AtomicBool;

/// The number of worker threads for `replicas` replicas when `requested`
/// were asked for (0 = one per core): at most one per replica and one per
/// core (more only cost memory and start-up time), at least one. The note
/// says why, when fewer than `requested` are used.
pub fn cap_threads(requested: usize, replicas: u64) -> (usize, Option<String>) {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let wanted = if requested == 0 { cores } else { requested };
    let threads = wanted
        .min(cores)
        .min(usize::try_from(replicas).unwrap_or(usize::MAX))
        .max(1);
    let note = (requested > threads).then(|| {
        format!(
            "--threads {requested} capped to {threads} ({replicas} replica{} to run, {cores} \
             core{})",
            if replicas == 1 { "" } else { "s" },
            if cores == 1 { "" } else { "s" }
        )
    });
    (threads, note)
}

/// Runs `replica(k)` for every k in `replicas` and returns the results in
/// replica order, whatever the number of threads. `threads` = 0 runs them
/// in the current rayon pool (the global one, one thread per core, unless
/// the caller installed another: how a scan runs the replicas of many tasks
/// in one pool); otherwise in a pool of [`cap_threads`] threads.
pub fn par_replicas<T: Send>(
    replicas: std::ops::Range<u64>,
    threads: usize,
    replica: impl Fn(u64) -> T + Sync + Send,
) -> Vec<T> {
    if threads == 0 {
        return replicas.into_par_iter().map(&replica).collect();
    }
    let (threads, _) = cap_threads(threads, replicas.end.saturating_sub(replicas.start));
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("a thread pool can be built");
    pool.install(|| replicas.into_par_iter().map(&replica).collect())
}

/// How [`run_replica_with`] runs a replica besides sampling.
#[derive(Default)]
pub struct ReplicaOptions<'a> {
    /// Called with the sweeps advanced since its previous call (about 50
    /// calls over the run), so one bar can follow a whole ensemble.
    pub progress: Option<&'a dyn Fn(f64)>,
    /// Set (by a signal handler) to stop at the engine's next safe point.
    pub stop: Option<&'a AtomicBool>,
    /// The simulation continues a checkpoint: no sample at its current
    /// time (the interrupted run took it).
    pub resumed: bool,
}

/// The one replica runner: runs `sim` from its current time through the
/// sample times `times` with `observers` (the sample at t = 0 included for
/// a fresh replica), stopping early at a safe point when `opts.stop` is set
/// ([`RunEnd::Interrupted`]; the simulation can then be checkpointed and
/// continued exactly). No periodic checkpoints, no invariant checks.
pub fn run_replica_with<E: Engine>(
    sim: &mut Simulation<E>,
    times: &[u64],
    observers: &mut [&mut dyn Observer],
    opts: &ReplicaOptions<'_>,
) -> io::Result<RunEnd> {
    let last = std::cell::Cell::new(sim.time());
    let report = |t: f64| {
        if let Some(p) = opts.progress {
            p(t - last.get());
            last.set(t);
        }
    };
    let run_opts = RunOptions {
        progress: Some(&report),
        progress_ticks: if opts.progress.is_some() { 50 } else { 0 },
        stop: opts.stop,
        ..RunOptions::default()
    };
    match driver::run(sim, times, !opts.resumed, observers, &run_opts) {
        Ok(end) => Ok(end),
        Err(driver::RunError::Io(e)) => Err(e),
        Err(e) => Err(io::Error::other(e.to_string())),
    }
}

/// Runs one replica from t = 0 through the sample times `times` (the first
/// sample at t = 0 included) with `observers`: [`run_replica_with`] without
/// a stop request. `progress` as in [`ReplicaOptions::progress`].
pub fn run_replica<E: Engine>(
    sim: &mut Simulation<E>,
    times: &[u64],
    observers: &mut [&mut dyn Observer],
    progress: Option<&dyn Fn(f64)>,
) -> io::Result<()> {
    let opts = ReplicaOptions {
        progress,
        ..ReplicaOptions::default()
    };
    run_replica_with(sim, times, observers, &opts).map(|_| ())
}

/// Collects samples in memory.
#[derive(Default)]
pub struct Collect(pub Vec<Sample>);

impl Observer for Collect {
    fn observe(&mut self, t: u64, state: &crate::model::state::State) -> io::Result<()> {
        self.0.push(Sample::of(state, t));
        Ok(())
    }
}

/// Mean, standard error and count of one column over replicas.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Moments {
    /// Mean of the finite values (NaN when there are none).
    pub mean: f64,
    /// Standard error of the mean, `s / sqrt(n)` with the n - 1 sample
    /// standard deviation (NaN for n < 2).
    pub se: f64,
    /// Number of finite values.
    pub n: usize,
}

impl Moments {
    /// Moments of the finite values of `values`, summed in order (so the
    /// result depends only on the order of the replicas).
    pub fn of(values: impl IntoIterator<Item = f64>) -> Moments {
        let finite: Vec<f64> = values.into_iter().filter(|v| v.is_finite()).collect();
        let n = finite.len();
        if n == 0 {
            return Moments {
                mean: f64::NAN,
                se: f64::NAN,
                n,
            };
        }
        let mean = finite.iter().sum::<f64>() / n as f64;
        let se = if n >= 2 {
            let ss: f64 = finite.iter().map(|v| (v - mean) * (v - mean)).sum();
            (ss / (n - 1) as f64 / n as f64).sqrt()
        } else {
            f64::NAN
        };
        Moments { mean, se, n }
    }
}

/// The statistics of `ensemble.csv`: for every sample time (row) and every
/// column of [`Sample`] but `t`, the [`Moments`] over replicas.
///
/// # Panics
/// If the replicas do not share the same sample times (they do when run
/// through one schedule).
pub fn ensemble_moments(replicas: &[Vec<Sample>]) -> Vec<(u64, Vec<(Column, Moments)>)> {
    let Some(first) = replicas.first() else {
        return Vec::new();
    };
    for r in replicas {
        assert!(
            r.len() == first.len() && r.iter().zip(first).all(|(a, b)| a.t == b.t),
            "replicas with different sample times"
        );
    }
    (0..first.len())
        .map(|row| {
            let stats = Column::ALL
                .iter()
                .map(|&c| (c, Moments::of(replicas.iter().map(|r| r[row].value(c)))))
                .collect();
            (first[row].t, stats)
        })
        .collect()
}

/// Writes an ensemble's `sizes.csv`: at every sample time and every size
/// present in some replica, the mean and standard error over all replicas of
/// the number of clusters of that size (0 where absent).
///
/// # Panics
/// If the replicas do not share the same sample times.
pub fn write_ensemble_sizes_csv(path: &Path, replicas: &[&[(u64, Histogram)]]) -> io::Result<()> {
    let times = replicas.first().map_or(&[][..], |first| *first);
    let rows = times.iter().enumerate().flat_map(|(row, &(t, _))| {
        let mut counts: BTreeMap<usize, Vec<f64>> = BTreeMap::new();
        for (k, r) in replicas.iter().enumerate() {
            assert_eq!(r[row].0, t, "replicas with different sample times");
            for &(size, count) in &r[row].1 {
                counts
                    .entry(size)
                    .or_insert_with(|| vec![0.0; replicas.len()])[k] = count as f64;
            }
        }
        counts.into_iter().map(move |(size, c)| {
            let m = Moments::of(c);
            (t, size, Num(m.mean), Num(m.se))
        })
    });
    write_csv(path, ["t", "size", "count_mean", "count_se"], rows)
}

/// One row of `ensemble.csv`: `t`, then `mean,se` (and `n` where the column
/// may be undefined) of every column, then the number of replicas.
struct EnsembleRow<'a> {
    t: u64,
    stats: &'a [(Column, Moments)],
    replicas: usize,
}

impl serde::Serialize for EnsembleRow<'_> {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeSeq;
        let mut seq = serializer.serialize_seq(None)?;
        seq.serialize_element(&self.t)?;
        for (column, m) in self.stats {
            seq.serialize_element(&Num(m.mean))?;
            seq.serialize_element(&Num(m.se))?;
            if column.may_be_undefined() {
                seq.serialize_element(&m.n)?;
            }
        }
        seq.serialize_element(&self.replicas)?;
        seq.end()
    }
}

/// Writes `ensemble.csv` (format in [`crate::io::records`]) from the
/// per-replica samples, in replica order.
pub fn write_ensemble_csv(path: &Path, replicas: &[Vec<Sample>]) -> io::Result<()> {
    let mut header = vec!["t".to_string()];
    for column in Column::ALL {
        header.push(format!("{column}_mean"));
        header.push(format!("{column}_se"));
        if column.may_be_undefined() {
            header.push(format!("{column}_n"));
        }
    }
    header.push("replicas".to_string());
    let rows = ensemble_moments(replicas);
    let rows = rows.iter().map(|(t, stats)| EnsembleRow {
        t: *t,
        stats,
        replicas: replicas.len(),
    });
    write_csv(path, header, rows)
}

/// Contents of an ensemble's `ensemble.json`: what was run, and where it
/// is. It holds no wall-clock time or thread count (the command prints
/// those), so that the whole folder is byte-identical for any number of
/// threads, and after an interruption and `--resume`.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct EnsembleInfo {
    /// Crate version.
    pub version: String,
    /// Git commit, when known.
    pub git_commit: Option<String>,
    /// Engine of every replica.
    pub engine: crate::engine::EngineKind,
    /// Every resolved parameter.
    pub params: crate::model::params::Params,
    /// RNG seed; replica k uses its stream after k `jump()`s.
    pub seed: u64,
    /// The first replica (0 for an ensemble; a scan's task runs a block of
    /// replicas further on). Left out of the file when 0.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub first_replica: u64,
    /// Number of replicas: `first_replica .. first_replica + replicas`.
    pub replicas: u64,
    /// The `--samples` specification.
    pub samples: String,
    /// `running` while replicas run, `interrupted` when stopped (continue
    /// with `cellagg ensemble --resume`), `finished` with every file
    /// written.
    pub status: Status,
}

fn is_zero(v: &u64) -> bool {
    *v == 0
}

/// Writes `ensemble.json` atomically.
pub fn write_ensemble_info(dir: &Path, info: &EnsembleInfo) -> io::Result<()> {
    let json = serde_json::to_vec_pretty(info).map_err(io::Error::other)?;
    crate::io::files::write_atomic(&dir.join("ensemble.json"), &json)
}
