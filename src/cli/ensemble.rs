//! `cellagg ensemble`: independent replicas in parallel, their statistics.

use super::UsageError;
use super::run::{ParamArgs, parse_samples};
use anyhow::Context;
use cellagg::engine::EngineKind;
use cellagg::engine::Simulation;
use cellagg::observe::schedule::SampleSpec;
use cellagg::run::ensemble::{
    EnsembleInfo, par_replicas, run_replica, write_ensemble_csv, write_ensemble_info,
    write_ensemble_sizes_csv,
};
use cellagg::run::observers::{ReplicaRecord, replica_dir};
use cellagg::{VERSION, git_commit};
use clap::Args;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

/// Arguments of `cellagg ensemble`.
#[derive(Args, Debug)]
pub struct EnsembleArgs {
    /// Number of replicas R (replica k uses the k-th `jump()` of the seed's
    /// stream).
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
    pub replicas: u64,
    /// Worker threads (default: one per core). The output does not depend
    /// on it.
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// Engine: `kmc` (event-driven, default) or `sweep` (the paper's).
    #[arg(long, value_enum, default_value_t = EngineKind::Kmc)]
    pub engine: EngineKind,
    #[command(flatten)]
    pub params: ParamArgs,
    /// Sample times: `log:K` (K per decade) or `lin:K` (every K sweeps).
    #[arg(long, default_value = "log:20", value_parser = parse_samples)]
    pub samples: SampleSpec,
    /// No progress bar.
    #[arg(long, short)]
    pub quiet: bool,
    /// Output folder (created if missing).
    #[arg(long, default_value = "out")]
    pub out: PathBuf,
}

/// Runs the replicas and writes `ensemble.csv`, `sizes.csv`,
/// `ensemble.json` and `replicas/replica-<k>/{timeseries,sizes}.csv`.
pub fn run(args: EnsembleArgs) -> anyhow::Result<ExitCode> {
    let params = args.params.resolve()?;
    cellagg::run::session::check_limits(args.samples, params.t_max, None)
        .map_err(super::session::usage)?;
    if args.replicas > 1_000_000 {
        return Err(UsageError(format!("--replicas {}: at most 1000000", args.replicas)).into());
    }
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create output folder {}", args.out.display()))?;
    let started = Instant::now();
    let times = args.samples.times(params.t_max);
    let total = args.replicas * params.t_max;
    let bar = super::progress::bar(total, "replica-sweeps", args.quiet);
    bar.set_message(format!("{} replicas", args.replicas));
    let progress = |sweeps: f64| bar.inc(sweeps.round() as u64);
    let records: Vec<ReplicaRecord> = par_replicas(0..args.replicas, args.threads, |k| {
        let mut sim = Simulation::replica(&params, args.engine, k)?;
        let mut record = ReplicaRecord::default();
        run_replica(&mut sim, &times, &mut [&mut record], Some(&progress))?;
        Ok::<_, anyhow::Error>(record)
    })
    .into_iter()
    .collect::<Result<_, _>>()?;
    bar.finish_and_clear();
    for (k, r) in records.iter().enumerate() {
        let dir = replica_dir(&args.out, k as u64);
        r.write(&dir)
            .with_context(|| format!("cannot write {}", dir.display()))?;
    }
    let samples: Vec<_> = records.iter().map(|r| r.samples.clone()).collect();
    let path = args.out.join("ensemble.csv");
    write_ensemble_csv(&path, &samples)
        .with_context(|| format!("cannot write {}", path.display()))?;
    let sizes: Vec<&[_]> = records.iter().map(|r| r.sizes.as_slice()).collect();
    let path = args.out.join("sizes.csv");
    write_ensemble_sizes_csv(&path, &sizes)
        .with_context(|| format!("cannot write {}", path.display()))?;
    let info = EnsembleInfo {
        version: VERSION.to_string(),
        git_commit: git_commit().map(str::to_string),
        engine: args.engine,
        seed: params.seed,
        params: params.clone(),
        replicas: args.replicas,
        samples: args.samples.to_string(),
        status: "finished".into(),
    };
    write_ensemble_info(&args.out, &info)?;
    let last: Vec<f64> = samples
        .iter()
        .filter_map(|s| s.last())
        .map(|s| s.clusters as f64)
        .collect();
    eprintln!(
        "{} engine: {} replicas to t = {} sweeps, mean {:.1} clusters at the end, {:.3} s -> {}",
        args.engine,
        args.replicas,
        params.t_max,
        last.iter().sum::<f64>() / last.len() as f64,
        started.elapsed().as_secs_f64(),
        args.out.display()
    );
    Ok(ExitCode::SUCCESS)
}
