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
