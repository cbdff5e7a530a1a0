//! Cost of sampling the M9 observables: the default run (the paper's Fig. 3
//! parameters, seed 1) with minimal sampling (`lin:4000`: only t = 0 and
//! t_max) against `log:20` (20 samples per decade, the default; 64 samples),
//! each sample computing the full `timeseries.csv` row and the size
//! distribution, as `cellagg run` and `cellagg ensemble` do. Same
//! trajectory in both (sample stops never change it), so the difference is
//! the observables alone. A second group times one sample on the states at
//! t = 0 (1621 clusters, the most) and t = 4000.
//!
//! Run with `cargo bench --bench sampling`; the budget is a ratio
//! log:20 / lin:4000 below 1.10.

use cellagg::engine::{EngineKind, Simulation};
use cellagg::model::params::Params;
use cellagg::observe::census::size_histogram;
use cellagg::observe::schedule::SampleSpec;
use cellagg::observe::series::Sample;
use cellagg::run::ensemble::run_replica;
use cellagg::run::observers::ReplicaRecord;
use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use std::time::Duration;

fn run_with(spec: SampleSpec) -> ReplicaRecord {
    let params = Params::default();
    let times = spec.times(params.t_max);
    let mut sim = Simulation::new(&params, EngineKind::Kmc).expect("default parameters are valid");
    let mut record = ReplicaRecord::default();
    run_replica(&mut sim, &times, &mut [&mut record], None).expect("in memory");
    record
}

fn default_run(c: &mut Criterion) {
    let mut group = c.benchmark_group("default_run");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(12));
    for spec in ["lin:4000", "log:20"] {
        let spec: SampleSpec = spec.parse().expect("valid spec");
        group.bench_with_input(BenchmarkId::new("kmc", spec), &spec, |b, &spec| {
            b.iter(|| black_box(run_with(spec)))
        });
    }
    group.finish();
}

fn one_sample(c: &mut Criterion) {
    let mut group = c.benchmark_group("one_sample");
    for t in [0u64, 4000] {
        let mut sim = Simulation::new(&Params::default(), EngineKind::Kmc)
            .expect("default parameters are valid");
        sim.advance(t as f64);
        group.bench_with_input(BenchmarkId::new("kmc", t), &t, |b, &t| {
            b.iter(|| black_box((Sample::of(&sim.state, t), size_histogram(&sim.state))))
        });
    }
    // The early phase of a large lattice (L = 1000, n0 = 50 000): many
    // small clusters, where sampling costs most per sweep.
    let mut params = Params::default();
    (params.l, params.n0) = (1000, 50_000);
    for t in [3u64, 30] {
        let mut sim = Simulation::new(&params, EngineKind::Kmc).expect("valid parameters");
        sim.advance(t as f64);
        group.bench_with_input(BenchmarkId::new("kmc_L1000", t), &t, |b, &t| {
            b.iter(|| black_box((Sample::of(&sim.state, t), size_histogram(&sim.state))))
        });
    }
    group.finish();
}

criterion_group! {
    name = benches;
    // No plots: criterion's plotting needs a system font, which the build
    // machines may lack.
    config = Criterion::default().without_plots();
    targets = default_run, one_sample
}
criterion_main!(benches);
