//! `cellagg resume CHECKPOINT [--t-max T] [--out DIR] [--engine E]`:
//! continue a run from a checkpoint (INTERFACE.md).
//!
//! With the checkpoint's engine the continuation is exact: the sample rows
//! (and the final state) are byte-identical to those of an uninterrupted run
//! with the same t_max. The output folder defaults to the checkpoint's
//! folder; another folder (empty, or cleared with `--force`) first receives
//! the original rows up to the checkpoint time, so that it holds the whole
//! series. The rows beside the checkpoint must be its run's (see
//! `cellagg::run::session`). A different `--engine` is allowed: the
//! continuation then has the same law but is a different trajectory, and
//! `run.json` says so.

use super::UsageError;
use super::records::RecordArgs;
use super::session::{drive, usage};
use cellagg::engine::EngineKind;
use cellagg::io::checkpoint::{self, Checkpoint};
use cellagg::run::session::{Resume, Session};
use clap::Args;
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `cellagg resume`.
#[derive(Args, Debug)]
pub struct ResumeArgs {
    /// A checkpoint written by `run` or `resume` (`checkpoint.ckpt` or
    /// `checkpoint-<t>.ckpt`).
    pub checkpoint: PathBuf,
    /// New end of the run in sweeps (default: the run's t_max); not before
    /// the checkpoint's time.
    #[arg(long = "t-max", value_name = "SWEEPS")]
    pub t_max: Option<u64>,
    /// Output folder (default: the checkpoint's folder). Another folder
    /// must be empty or new (see --force).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// With --out: first remove the files cellagg wrote in that folder
    /// (other files stay).
    #[arg(long)]
    pub force: bool,
    /// Continue with this engine (default: the checkpoint's).
    #[arg(long, value_enum)]
    pub engine: Option<EngineKind>,
    /// Write `checkpoint-<t>.ckpt` every T sweeps (default: as the original
    /// run did).
    #[arg(long, value_name = "T", value_parser = clap::value_parser!(u64).range(1..))]
    pub checkpoint_every: Option<u64>,
    /// Recompute the whole state from scratch every K actions and stop at
    /// the first mismatch.
    #[arg(long, value_name = "K", value_parser = clap::value_parser!(u64).range(1..))]
    pub check_invariants: Option<u64>,
    /// No progress bar.
    #[arg(long, short)]
    pub quiet: bool,
    #[command(flatten)]
    pub records: RecordArgs,
}

pub fn resume(args: ResumeArgs) -> anyhow::Result<ExitCode> {
    let path = &args.checkpoint;
    let refuse = |e: checkpoint::CheckpointError| {
        UsageError(format!("cannot resume from {}: {e}", path.display()))
    };
    let ckpt = Checkpoint::read(path).map_err(refuse)?;
    let mut sim = ckpt.restore().map_err(refuse)?;
    let time = ckpt.time();
    let old_t_max = ckpt.params.t_max;
    let t_max = args.t_max.unwrap_or(old_t_max);
    if (t_max as f64) < time {
        return Err(UsageError(format!(
            "--t-max {t_max} lies before the checkpoint's time t = {time} sweeps"
        ))
        .into());
    }
    sim.state.params = sim.state.params.with_t_max(t_max)?;
    let mut notes = vec![format!(
        "resumed from {} at t = {time} sweeps ({} engine)",
        path.display(),
        ckpt.engine_kind()
    )];
    if t_max != old_t_max {
        notes.push(format!(
            "t_max changed from {old_t_max} to {t_max} on resume"
        ));
    }
    let out = match (&args.out, path.parent()) {
        (Some(out), _) => out.clone(),
        (None, Some(p)) if !p.as_os_str().is_empty() => p.to_path_buf(),
        (None, _) => PathBuf::from("."),
    };
    let how = Resume {
        from: path,
        samples: ckpt.samples,
        checkpoint_every: args.checkpoint_every.or(ckpt.checkpoint_every),
        records: args.records.records(),
        engine: args.engine,
        replace: args.force,
        notes,
    };
    let session = Session::resume(&out, &mut sim, how).map_err(usage)?;
    drive(session, &mut sim, args.check_invariants, args.quiet)
}
