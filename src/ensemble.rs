//! Independent replicas of one parameter set, run in parallel.
//!
//! Replica k uses the k-th `jump()` of the seed's stream
//! ([`crate::driver::replica_stream`]), so its trajectory depends only on
//! (parameters, engine, k): results are identical for any number of threads.
//! Each replica is collected in memory as its list of [`Sample`] rows.

use crate::driver::{self, Observer, RunOptions, Simulation};
use crate::engine::kmc::KmcVariant;
use crate::engine::{AnyEngine, EngineKind};
use crate::observe::series::Sample;
use crate::params::Params;
use crate::rules::Variant;
use crate::state::StateError;
use rayon::prelude::*;

/// What to run: parameters, engine and (for positive controls only) a
/// deliberately wrong variant.
#[derive(Clone, Debug)]
pub struct Setup {
    /// Validated parameters.
    pub params: Params,
    /// Engine.
    pub engine: EngineKind,
    /// Physics variant (M6/M7); `Faithful` is the model.
    pub variant: Variant,
    /// Selection/clock variant of the event-driven engine.
    pub kmc_variant: KmcVariant,
}

impl Setup {
    /// The model as written, with `engine`.
    pub fn faithful(params: Params, engine: EngineKind) -> Setup {
        Setup {
            params,
            engine,
            variant: Variant::Faithful,
            kmc_variant: KmcVariant::Faithful,
        }
    }

    /// Replica `k` at t = 0, variants applied.
    pub fn simulation(&self, k: u64) -> Result<Simulation, StateError> {
        let mut sim = Simulation::replica(&self.params, self.engine, k)?;
        if self.variant != Variant::Faithful || self.kmc_variant != KmcVariant::Faithful {
            sim.state.set_variant(self.variant);
            sim.engine = AnyEngine::new(self.engine, &sim.state, sim.time());
            if let AnyEngine::Kmc(kmc) = &mut sim.engine {
                kmc.set_variant(self.kmc_variant);
            }
        }
        Ok(sim)
    }
}

/// Collects samples in memory.
#[derive(Default)]
pub struct Collect(pub Vec<Sample>);

impl Observer for Collect {
    fn observe(&mut self, t: u64, sim: &Simulation) -> std::io::Result<()> {
        self.0.push(Sample::of(&sim.state, t));
        Ok(())
    }
}

/// Runs replica `k` through `times` and returns its samples.
pub fn run_replica(setup: &Setup, k: u64, times: &[u64]) -> Result<Vec<Sample>, StateError> {
    let mut sim = setup.simulation(k)?;
    let mut collect = Collect::default();
    driver::run(
        &mut sim,
        times,
        true,
        &mut [&mut collect],
        &RunOptions::default(),
    )
    .expect("in-memory observers do not fail and no invariant check is requested");
    Ok(collect.0)
}

/// Runs replicas `replicas` (indices into the seed's streams) on `threads`
/// threads (0 = rayon's default); the result is in replica order and
/// independent of `threads`. `done` is called after each replica.
pub fn run_replicas(
    setup: &Setup,
    replicas: std::ops::Range<u64>,
    times: &[u64],
    threads: usize,
    done: &(dyn Fn() + Sync),
) -> Result<Vec<Vec<Sample>>, StateError> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("a thread pool can be built");
    pool.install(|| {
        replicas
            .into_par_iter()
            .map(|k| {
                let r = run_replica(setup, k, times);
                done();
                r
            })
            .collect()
    })
}

/// Runs replicas `replicas` like [`run_replicas`], each with its own
/// observer built by `make(k)`, and returns the observers in replica order
/// (independent of `threads`). `progress` is called, from the thread running
/// a replica, with the sweeps that replica advanced since its previous call
/// (about 50 calls per replica), so one bar can follow the whole ensemble.
pub fn run_replicas_observed<O, M>(
    setup: &Setup,
    replicas: std::ops::Range<u64>,
    times: &[u64],
    threads: usize,
    make: &M,
    progress: &(dyn Fn(f64) + Sync),
) -> Result<Vec<O>, StateError>
where
    O: Observer + Send,
    M: Fn(u64) -> O + Sync,
{
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("a thread pool can be built");
    pool.install(|| {
        replicas
            .into_par_iter()
            .map(|k| {
                let mut sim = setup.simulation(k)?;
                let mut observer = make(k);
                let last = std::cell::Cell::new(sim.time());
                let report = |t: f64| {
                    progress(t - last.get());
                    last.set(t);
                };
                let opts = RunOptions {
                    progress: Some(&report),
                    progress_ticks: 50,
                    ..RunOptions::default()
                };
                driver::run(&mut sim, times, true, &mut [&mut observer], &opts)
                    .expect("in-memory observers do not fail and no invariant check is requested");
                Ok(observer)
            })
            .collect()
    })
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

/// The columns of [`Sample`] as `(name, value)` pairs, in file order, read
/// through serde (so they follow the struct without a second list). `t` is
/// included.
pub fn sample_columns(sample: &Sample) -> Vec<(String, f64)> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.serialize(sample).expect("a Sample serialises to CSV");
    let bytes = w.into_inner().expect("writing to memory does not fail");
    let mut r = csv::Reader::from_reader(bytes.as_slice());
    let headers = r.headers().expect("header row").clone();
    let record = r
        .records()
        .next()
        .expect("one data row")
        .expect("valid row");
    headers
        .iter()
        .zip(record.iter())
        .map(|(h, v)| (h.to_string(), v.parse::<f64>().unwrap_or(f64::NAN)))
        .collect()
}

/// The statistics of `ensemble.csv`: for every sample time (row) and every
/// column of [`Sample`] but `t`, the [`Moments`] over replicas.
///
/// # Panics
/// If the replicas do not share the same sample times (they do when run
/// through one schedule).
pub fn ensemble_moments(replicas: &[Vec<Sample>]) -> Vec<(u64, Vec<(String, Moments)>)> {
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
            let columns: Vec<Vec<(String, f64)>> =
                replicas.iter().map(|r| sample_columns(&r[row])).collect();
            let stats = columns[0]
                .iter()
                .enumerate()
                .filter(|(_, (name, _))| name != "t")
                .map(|(j, (name, _))| (name.clone(), Moments::of(columns.iter().map(|c| c[j].1))))
                .collect();
            (first[row].t, stats)
        })
        .collect()
}
