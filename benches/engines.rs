//! The three engines side by side on the scenarios of issues 3 and 10
//! (criterion): `kmc` (rejection-free rolling, the default), `kmc-attempts`
//! and `sweep`.
//!
//! Groups, each with one id per engine (`BenchmarkId::new("kmc", L)`,
//! `("kmc-attempts", L)`, `("sweep", L)`):
//! - `default_run`: the paper's Fig. 3 run (docs/model.md defaults);
//! - `early_large`: the first 100 sweeps at L = 1000, n0 = 50000;
//! - `late_compaction`: the default run's late phase at the paper's
//!   beta = 0.05, continued from t = 4000 to t = 100000;
//! - `late_compaction_slow`: the same at beta = 0.0005;
//! - `setup_large`: building an L = 8000 simulation (deposition to the
//!   first event), issue 11.
//!
//! The late phases start from one state at t = 4000 (made once, by
//! `kmc-attempts`, as `cellagg run` then `resume --engine E` would) handed
//! to a fresh engine of each kind. The throughput is in sweeps, so
//! criterion's `elem/s` reads as sweeps per second. Seeds are fixed, so
//! every iteration simulates the same trajectory; deposition, the late start
//! and engine set-up run in `iter_batched`'s setup and are not timed.
//!
//! `cargo bench --bench engines` takes several minutes, most of it the
//! sweep engine's late phases; pass a group name to run one group.

use cellagg::engine::EngineKind;
use cellagg::engine::Simulation;
use cellagg::model::params::Params;
use criterion::{
    BatchSize, BenchmarkId, Criterion, SamplingMode, Throughput, criterion_group, criterion_main,
};
use std::time::Duration;

/// One scenario: a group name, its parameters, the time it starts from
/// (0: a fresh deposition) and a measurement time.
struct Scenario {
    group: &'static str,
    params: Params,
    start: u64,
    measurement: Duration,
}

const ENGINES: [EngineKind; 3] = [EngineKind::Kmc, EngineKind::KmcAttempts, EngineKind::Sweep];

fn scenarios() -> Vec<Scenario> {
    vec![
        Scenario {
            group: "default_run",
            params: Params::default(),
            start: 0,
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
            start: 0,
            measurement: Duration::from_secs(15),
        },
        Scenario {
            group: "late_compaction",
            params: Params {
                t_max: 100_000,
                ..Params::default()
            },
            start: 4000,
            measurement: Duration::from_secs(20),
        },
        Scenario {
            group: "late_compaction_slow",
            params: Params {
                beta: 0.0005,
                t_max: 100_000,
                ..Params::default()
            },
            start: 4000,
            measurement: Duration::from_secs(20),
        },
    ]
}

fn engines(c: &mut Criterion) {
    for scenario in scenarios() {
        let params = scenario.params;
        params.validate().expect("benchmark parameters are valid");
        let mut start =
            Simulation::new(&params, EngineKind::KmcAttempts).expect("valid parameters");
        start.advance(scenario.start as f64);
        let mut group = c.benchmark_group(scenario.group);
        group
            .sampling_mode(SamplingMode::Flat)
            .sample_size(10)
            .warm_up_time(Duration::from_secs(1))
            .measurement_time(scenario.measurement)
            .throughput(Throughput::Elements(params.t_max - scenario.start));
        for kind in ENGINES {
            group.bench_with_input(
                BenchmarkId::new(kind.to_string(), params.l),
                &params,
                |b, p| {
                    b.iter_batched(
                        || {
                            let mut sim = start.clone();
                            sim.switch_engine(kind);
                            sim
                        },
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

/// `setup_large`: deposition, cluster labelling, energy field and engine
/// set-up of an L = 8000 lattice at density 0.05 (n0 = 3 200 000), for
/// each engine: what a run pays before its first event.
fn setup_large(c: &mut Criterion) {
    let params = Params {
        l: 8000,
        n0: 3_200_000,
        ..Params::default()
    };
    params.validate().expect("benchmark parameters are valid");
    let mut group = c.benchmark_group("setup_large");
    group
        .sampling_mode(SamplingMode::Flat)
        .sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(15));
    for kind in ENGINES {
        group.bench_with_input(
            BenchmarkId::new(kind.to_string(), params.l),
            &params,
            |b, p| b.iter(|| Simulation::new(p, kind).expect("valid parameters")),
        );
    }
    group.finish();
}

criterion_group! {
    name = benches;
    // No plots: they need system fonts, and the numbers are what matters.
    config = Criterion::default().without_plots();
    targets = engines, setup_large
}
criterion_main!(benches);
