//! `kmc` beside `sweep` on the scenarios of issue 3 (criterion).
//!
//! Groups: `default_run` (the paper's Fig. 3 run, docs/model.md defaults),
//! `early_large` (the first 100 sweeps at L = 1000, n0 = 50000) and
//! `long_compaction` (L = 200, n0 = 2000, beta = 0.0005, t_max = 300000).
//! Each has one id per engine, `BenchmarkId::new("kmc", L)` and
//! `("sweep", L)`. The throughput is in sweeps, so criterion's `elem/s` reads
//! as sweeps per second. Seeds are fixed (replica 0 of `seed = 1`), so every
//! iteration simulates the same trajectory; deposition and engine set-up run
//! in `iter_batched`'s setup and are not timed.
//!
//! `cargo bench --bench engines` takes a few minutes, most of it the sweep
//! engine's long compaction run; pass a group name to run one group.

use cellagg::engine::EngineKind;
use cellagg::engine::Simulation;
use cellagg::model::params::Params;
use criterion::{
    BatchSize, BenchmarkId, Criterion, SamplingMode, Throughput, criterion_group, criterion_main,
};
use std::time::Duration;

/// One scenario: a group name, its parameters and a measurement time.
struct Scenario {
    group: &'static str,
    params: Params,
    measurement: Duration,
}

fn scenarios() -> Vec<Scenario> {
    vec![
        Scenario {
            group: "default_run",
            params: Params::default(),
            measurement: Duration::from_secs(5),
        },
        Scenario {
            group: "early_large",
            params: Params {
                l: 1000,
                n0: 50_000,
                t_max: 100,
                ..Params::default()
            },
            measurement: Duration::from_secs(15),
        },
        Scenario {
            group: "long_compaction",
            params: Params {
                beta: 0.0005,
                t_max: 300_000,
                ..Params::default()
            },
            measurement: Duration::from_secs(20),
        },
    ]
}

fn engines(c: &mut Criterion) {
    for scenario in scenarios() {
        let params = scenario.params;
        params.validate().expect("benchmark parameters are valid");
        let mut group = c.benchmark_group(scenario.group);
        group
            .sampling_mode(SamplingMode::Flat)
            .sample_size(10)
            .warm_up_time(Duration::from_secs(1))
            .measurement_time(scenario.measurement)
            .throughput(Throughput::Elements(params.t_max));
        for kind in [EngineKind::Kmc, EngineKind::Sweep] {
            group.bench_with_input(
                BenchmarkId::new(kind.to_string(), params.l),
                &params,
                |b, p| {
                    b.iter_batched(
                        || Simulation::new(p, kind).expect("valid parameters"),
                        |mut sim| {
                            sim.advance(p.t_max as f64);
                            sim
                        },
                        BatchSize::PerIteration,
                    )
                },
            );
        }
        group.finish();
    }
}

criterion_group! {
    name = benches;
    // No plots: they need system fonts, and the numbers are what matters.
    config = Criterion::default().without_plots();
    targets = engines
}
criterion_main!(benches);
