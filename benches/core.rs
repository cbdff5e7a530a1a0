//! Benchmarks of the core (issue 2).
//!
//! - `default_run`: the paper's Fig. 3 run (default parameters, L = 200,
//!   n0 = 2000, 4000 sweeps) with each engine; building the simulation
//!   (deposition, clusters, energy field) is outside the timing.
//! - `late_phase_action`: per-action cost in the late phase (the default run
//!   advanced to t = 4000 once, outside the timing). `actions`: a batch of
//!   cluster actions, each a uniform pick of a cluster, the M6 draw
//!   (`decide_sweep`) and whatever it decides (`perform`); `sweep`: one whole
//!   sweep of the sweep engine, per cluster that acts in it; `kmc`: events of
//!   the event-driven engine (each one a translation or rolling attempt,
//!   never a stay-put).
//!
//! Run with `cargo bench --bench core` (add `-- --quick` for a fast look).

use cellagg::engine::{AnyEngine, EngineKind, Simulation};
use cellagg::model::params::Params;
use cellagg::model::rules::{Model, Physics, perform};
use criterion::{BatchSize, BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use rand::RngExt;
use std::hint::black_box;
use std::time::Duration;

fn default_run(c: &mut Criterion) {
    let params = Params::default();
    let mut group = c.benchmark_group("default_run");
    group
        .sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(6));
    for kind in [EngineKind::Sweep, EngineKind::Kmc] {
        group.bench_function(BenchmarkId::new(kind.to_string(), params.l), |b| {
            b.iter_batched(
                || Simulation::new(&params, kind).expect("default parameters are valid"),
                |mut sim| {
                    sim.advance(params.t_max as f64);
                    sim
                },
                BatchSize::PerIteration,
            )
        });
    }
    group.finish();
}

/// Cluster actions per timed batch.
const BATCH: u64 = 10_000;

fn late_phase_action(c: &mut Criterion) {
    let params = Params::default();
    let mut late =
        Simulation::new(&params, EngineKind::Sweep).expect("default parameters are valid");
    late.advance(params.t_max as f64);
    let clusters = late.state.clusters.count() as u64;
    eprintln!(
        "late phase (t = {}): {clusters} clusters, largest {}",
        late.time(),
        late.state.largest()
    );
    let mut group = c.benchmark_group("late_phase_action");
    group.measurement_time(Duration::from_secs(4));

    let physics = Model::new(&params);
    group.throughput(Throughput::Elements(BATCH));
    group.bench_function(BenchmarkId::new("actions", params.l), |b| {
        b.iter_batched(
            || (late.state.clone(), late.rng.clone()),
            |(mut state, mut rng)| {
                for _ in 0..BATCH {
                    let alive = state.clusters.alive();
                    let id = alive[rng.random_range(0..alive.len())];
                    let decision = physics.decide_sweep(state.clusters.size(id), &mut rng);
                    black_box(perform(&mut state, &physics, id, None, decision, &mut rng));
                }
                (state, rng)
            },
            BatchSize::LargeInput,
        )
    });

    group.throughput(Throughput::Elements(clusters));
    group.bench_function(BenchmarkId::new("sweep", params.l), |b| {
        b.iter_batched(
            || late.clone(),
            |mut sim| {
                sim.advance(sim.time() + 1.0);
                sim
            },
            BatchSize::LargeInput,
        )
    });

    let mut late_kmc = late.clone();
    late_kmc.switch_engine(EngineKind::Kmc);
    group.throughput(Throughput::Elements(BATCH));
    group.bench_function(BenchmarkId::new("kmc", params.l), |b| {
        b.iter_batched(
            || late_kmc.clone(),
            |mut sim| {
                let AnyEngine::Kmc(kmc) = &mut sim.engine else {
                    unreachable!("switched to kmc")
                };
                for _ in 0..BATCH {
                    black_box(kmc.step(&mut sim.state, &mut sim.rng));
                }
                sim
            },
            BatchSize::LargeInput,
        )
    });
    group.finish();
}

criterion_group! {
    name = benches;
    // Plots need a system font, which headless machines often lack.
    config = Criterion::default().without_plots();
    targets = default_run, late_phase_action
}
criterion_main!(benches);
