//! `cellagg ensemble`: independent replicas in parallel, their statistics;
//! `cellagg ensemble --resume DIR` continues an interrupted one (the folder
//! is a replica block, `cellagg::run::replicas`).

use super::UsageError;
use super::run::{ParamArgs, parse_samples};
use super::session::{EXIT_INTERRUPTED, install_signal_handlers};
use anyhow::Context;
use cellagg::engine::EngineKind;
use cellagg::io::lock::FolderLock;
use cellagg::observe::schedule::SampleSpec;
use cellagg::run::ensemble::cap_threads;
use cellagg::run::replicas::{
    Block, BlockOptions, BlockReport, ReplicaEnd, Start, read_ensemble_info, run_block,
};
use clap::Args;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

/// Arguments of `cellagg ensemble`.
#[derive(Args, Debug)]
pub struct EnsembleArgs {
    /// Number of replicas R (replica k uses the k-th `jump()` of the seed's
    /// stream).
    #[arg(long, required_unless_present = "resume", value_parser = clap::value_parser!(u64).range(1..))]
    pub replicas: Option<u64>,
    /// Worker threads (default: one per core; at most one per replica and
    /// per core). The output does not depend on it.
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
    /// Continue the interrupted ensemble in DIR with its own settings
    /// (`DIR/ensemble.json`): finished replicas are kept, checkpointed ones
    /// continue exactly, the others start. The result is byte-identical to
    /// an uninterrupted ensemble.
    #[arg(
        long,
        value_name = "DIR",
        conflicts_with_all = ["replicas", "engine", "config", "sets", "seed", "t_max", "samples", "out"]
    )]
    pub resume: Option<PathBuf>,
}

/// Runs (or continues) the replicas and writes `ensemble.csv`, `sizes.csv`,
/// `ensemble.json` and `replicas/replica-<k>/`. A SIGINT or SIGTERM keeps
/// every finished replica, checkpoints the running ones and exits with 130.
pub fn run(args: EnsembleArgs) -> anyhow::Result<ExitCode> {
    let (dir, block, start) = match &args.resume {
        Some(dir) => {
            let info = read_ensemble_info(dir)?.ok_or_else(|| {
                UsageError(format!(
                    "--resume {}: no ensemble.json there (not an ensemble folder)",
                    dir.display()
                ))
            })?;
            let block = Block::from_info(&info)
                .map_err(|e| UsageError(format!("{}: {e}", dir.join("ensemble.json").display())))?;
            (dir.clone(), block, Start::Resume)
        }
        None => {
            let params = args.params.resolve()?;
            cellagg::run::session::check_limits(args.samples, params.t_max, None)
                .map_err(super::session::usage)?;
            let replicas = args.replicas.expect("clap requires --replicas");
            if replicas > 1_000_000 {
                return Err(UsageError(format!("--replicas {replicas}: at most 1000000")).into());
            }
            let block = Block {
                engine: args.engine,
                params,
                samples: args.samples,
                replicas: 0..replicas,
            };
            (args.out.clone(), block, Start::Fresh)
        }
    };
    std::fs::create_dir_all(&dir)
        .with_context(|| format!("cannot create output folder {}", dir.display()))?;
    let lock = FolderLock::acquire(&dir)?;
    let started = Instant::now();
    let count = block.replicas.end - block.replicas.start;
    let (threads, note) = cap_threads(args.threads, count);
    if let Some(note) = note {
        eprintln!("note: {note}");
    }
    let stop = install_signal_handlers()?;
    let bar = super::progress::bar(count * block.params.t_max, "replica-sweeps", args.quiet);
    bar.set_message(format!("{count} replicas"));
    let progress = |sweeps: f64| bar.inc(sweeps.round() as u64);
    let opts = BlockOptions {
        start,
        threads,
        stop: Some(stop.as_ref()),
        progress: Some(&progress),
    };
    let report = run_block(&block, &lock, &opts)?;
    bar.finish_and_clear();
    Ok(summary(&block, &dir, &report, started))
}

/// One line on stderr about the block, and the exit code.
fn summary(block: &Block, dir: &Path, report: &BlockReport, started: Instant) -> ExitCode {
    let count = report.replicas.len();
    let Some(samples) = &report.samples else {
        if report.was_complete() {
            eprintln!(
                "{}: all {count} replicas were already finished; nothing to do",
                dir.display()
            );
            return ExitCode::SUCCESS;
        }
        let done = report.count(|e| matches!(e, ReplicaEnd::Kept | ReplicaEnd::Finished { .. }));
        let checkpointed = report.count(|e| matches!(e, ReplicaEnd::Interrupted(_)));
        eprintln!(
            "interrupted: {done} of {count} replicas finished, {checkpointed} checkpointed, {} \
             not started; continue with `cellagg ensemble --resume {}`",
            count - done - checkpointed,
            dir.display()
        );
        return ExitCode::from(EXIT_INTERRUPTED);
    };
    let last: Vec<f64> = samples
        .iter()
        .filter_map(|s| s.last())
        .map(|s| s.clusters as f64)
        .collect();
    eprintln!(
        "{} engine: {count} replicas to t = {} sweeps, mean {:.1} clusters at the end, {:.3} s -> {}",
        block.engine,
        block.params.t_max,
        last.iter().sum::<f64>() / last.len() as f64,
        started.elapsed().as_secs_f64(),
        dir.display()
    );
    ExitCode::SUCCESS
}
