//! `cellagg resume CHECKPOINT [--t-max T] [--out DIR] [--engine E]`:
//! continue a run from a checkpoint (INTERFACE.md).
//!
//! With the checkpoint's engine the continuation is exact: the sample rows
//! (and the final state) are byte-identical to those of an uninterrupted run
//! with the same t_max. The output folder defaults to the checkpoint's
//! folder; another folder first receives the original rows up to the
//! checkpoint time, so that it holds the whole series. A different
//! `--engine` is allowed: the continuation then has the same law but is a
//! different trajectory, and `run.json` says so.

use super::records::RecordArgs;
use super::{UsageError, session};
use anyhow::Context;
use cellagg::engine::EngineKind;
use cellagg::io::checkpoint::{self, Carried, Checkpoint};
use cellagg::run::driver::{self, AtTimes, Checkpoints, Observer, RunOptions};
use cellagg::run::observers::{Sizes, Timeseries};
use cellagg::run::session::{RunInfo, write_run_info};
use cellagg::{VERSION, git_commit};
use clap::Args;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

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
    /// Output folder (default: the checkpoint's folder).
    #[arg(long)]
    pub out: Option<PathBuf>,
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
    let started = Instant::now();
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
    let mut params = sim.state.params.clone();
    params.t_max = t_max;
    params.validate()?;
    sim.state.params = params;
    args.records.check(t_max)?;
    if let Some(t) = args
        .records
        .times()
        .into_iter()
        .find(|&t| (t as f64) <= time)
    {
        return Err(UsageError(format!(
            "--snapshots/--clusters-at {t}: not after the checkpoint's time t = {time} sweeps \
             (`cellagg snapshot` pictures a checkpoint itself)"
        ))
        .into());
    }
    let samples = ckpt.samples;
    let every = args.checkpoint_every.or(ckpt.checkpoint_every);
    session::check_limits(samples, t_max, every)?;
    let stop = session::install_signal_handlers()?;

    let from_dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let out = args.out.clone().unwrap_or_else(|| from_dir.clone());
    std::fs::create_dir_all(&out)
        .with_context(|| format!("cannot create output folder {}", out.display()))?;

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
    if let Some(kind) = args.engine
        && kind != sim.engine.kind()
    {
        notes.push(format!(
            "engine switched from {} to {kind} on resume: the continuation has the \
             same law but is not the trajectory the {} engine would have produced",
            sim.engine.kind(),
            sim.engine.kind()
        ));
        sim.switch_engine(kind);
    }
    let times = samples.times(t_max);
    let carried = checkpoint::carry_timeseries(&from_dir, &out, time, &times)
        .with_context(|| format!("cannot prepare {}", out.join("timeseries.csv").display()))?;
    if carried == Carried::Missing {
        let note = format!(
            "no timeseries.csv next to {}: the rows up to t = {time} are missing",
            path.display()
        );
        eprintln!("warning: {note}");
        notes.push(note);
    }
    checkpoint::carry_rows(&from_dir, &out, "sizes.csv", time, &times)
        .with_context(|| format!("cannot prepare {}", out.join("sizes.csv").display()))?;
    notes.push("wall_seconds counts this resume only".into());

    let mut info = RunInfo {
        version: VERSION.to_string(),
        git_commit: git_commit().map(str::to_string),
        engine: sim.engine.kind(),
        seed: sim.state.params.seed,
        params: sim.state.params.clone(),
        samples: samples.to_string(),
        status: "running".into(),
        time,
        wall_seconds: 0.0,
        counters: sim.state.counters,
        notes,
    };
    write_run_info(&out, &info)?;
    let series = Timeseries::open(&out, true)
        .with_context(|| format!("cannot write {}", out.join("timeseries.csv").display()))?;
    let sizes = Sizes::open(&out, true)
        .with_context(|| format!("cannot write {}", out.join("sizes.csv").display()))?;
    // As in `run`: samples go to timeseries.csv and sizes.csv; snapshots
    // and per-cluster tables add stops of their own.
    let mut series = AtTimes::new(times.iter().copied(), series);
    let mut sizes = AtTimes::new(times.iter().copied(), sizes);
    let mut records = args.records.observers(&out);
    let stops = driver::stop_times(&times, &args.records.times());
    let mut observers: Vec<&mut dyn Observer> = vec![&mut series, &mut sizes];
    observers.extend(records.iter_mut().map(|o| o.as_mut() as &mut dyn Observer));
    let bar = super::run::progress_bar(t_max, args.quiet);
    bar.set_position(time as u64);
    let progress = |t: f64| bar.set_position(t as u64);
    let save = session::periodic_saver(&out, samples, every);
    let opts = RunOptions {
        check_invariants: args.check_invariants,
        stop: Some(stop.as_ref()),
        progress: Some(&progress),
        progress_ticks: 200,
        checkpoints: every.map(|every| Checkpoints { every, save: &save }),
    };
    let end = driver::run(&mut sim, &stops, false, &mut observers, &opts)?;
    bar.finish_and_clear();
    drop(observers);
    drop(series);
    drop(sizes);
    session::finish(&out, &sim, end, &mut info, samples, every, started)
}
