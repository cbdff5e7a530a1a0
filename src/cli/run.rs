//! `cellagg run`: one trajectory.

use super::records::RecordArgs;
use super::{UsageError, session};
use anyhow::Context;
use cellagg::engine::EngineKind;
use cellagg::engine::Simulation;
use cellagg::model::params::Params;
use cellagg::observe::schedule::SampleSpec;
use cellagg::run::driver::{self, AtTimes, Checkpoints, Observer, RunOptions};
use cellagg::run::observers::{Sizes, Timeseries};
use cellagg::run::session::{RunInfo, write_run_info};
use cellagg::{VERSION, git_commit};
use clap::Args;
use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

/// Parameters shared by `run` and `ensemble`.
#[derive(Args, Debug, Clone)]
pub struct ParamArgs {
    /// TOML file with parameters (docs/model.md names; unknown keys are errors).
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Override one parameter, e.g. `--set beta=0.005` (repeatable; wins
    /// over the file).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub sets: Vec<String>,
    /// RNG seed (wins over --set and the file).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Simulated time in sweeps (wins over --set and the file).
    #[arg(long = "t-max", value_name = "SWEEPS")]
    pub t_max: Option<u64>,
}

impl ParamArgs {
    /// Resolves defaults, file, `--set` and flags into validated parameters.
    pub fn resolve(&self) -> anyhow::Result<Params> {
        let text = match &self.config {
            Some(path) => Some(std::fs::read_to_string(path).map_err(|e| {
                UsageError(format!("cannot read --config {}: {e}", path.display()))
            })?),
            None => None,
        };
        let name = self
            .config
            .as_ref()
            .map(|p| p.display().to_string())
            .unwrap_or_default();
        let mut sets = self.sets.clone();
        if let Some(seed) = self.seed {
            sets.push(format!("seed={seed}"));
        }
        if let Some(t) = self.t_max {
            sets.push(format!("t_max={t}"));
        }
        Ok(Params::from_sources(
            text.as_deref().map(|t| (name.as_str(), t)),
            &sets,
        )?)
    }
}

/// Options of one trajectory's output.
#[derive(Args, Debug, Clone)]
pub struct OutputArgs {
    /// Sample times: `log:K` (K per decade) or `lin:K` (every K sweeps).
    #[arg(long, default_value = "log:20", value_parser = parse_samples)]
    pub samples: SampleSpec,
    /// Recompute the whole state from scratch every K actions and stop at
    /// the first mismatch.
    #[arg(long, value_name = "K", value_parser = clap::value_parser!(u64).range(1..))]
    pub check_invariants: Option<u64>,
    /// No progress bar.
    #[arg(long, short)]
    pub quiet: bool,
}

pub fn parse_samples(s: &str) -> Result<SampleSpec, String> {
    s.parse()
        .map_err(|e: cellagg::observe::schedule::SampleSpecError| e.to_string())
}

/// Arguments of `cellagg run`.
#[derive(Args, Debug)]
pub struct RunArgs {
    /// Engine: `kmc` (event-driven, default) or `sweep` (the paper's).
    #[arg(long, value_enum, default_value_t = EngineKind::Kmc)]
    pub engine: EngineKind,
    #[command(flatten)]
    pub params: ParamArgs,
    #[command(flatten)]
    pub output: OutputArgs,
    #[command(flatten)]
    pub records: RecordArgs,
    /// Output folder (created if missing).
    #[arg(long, default_value = "out")]
    pub out: PathBuf,
    /// Also write `checkpoint-<t>.ckpt` every T sweeps (every run ends
    /// with `checkpoint.ckpt`).
    #[arg(long, value_name = "T", value_parser = clap::value_parser!(u64).range(1..))]
    pub checkpoint_every: Option<u64>,
}

/// A progress bar on stderr when it is a terminal, hidden otherwise.
pub fn progress_bar(len: u64, quiet: bool) -> indicatif::ProgressBar {
    if quiet || !std::io::stderr().is_terminal() {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::new(len);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{elapsed_precise} [{bar:40}] {pos}/{len} sweeps ({eta} left) {msg}",
        )
        .expect("valid template")
        .progress_chars("=> "),
    );
    bar
}

pub fn run(args: RunArgs) -> anyhow::Result<ExitCode> {
    let params = args.params.resolve()?;
    session::check_limits(args.output.samples, params.t_max, args.checkpoint_every)?;
    args.records.check(params.t_max)?;
    let stop = session::install_signal_handlers()?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create output folder {}", args.out.display()))?;
    let started = Instant::now();
    let mut sim = Simulation::new(&params, args.engine)?;
    let times = args.output.samples.times(params.t_max);
    let mut info = RunInfo {
        version: VERSION.to_string(),
        git_commit: git_commit().map(str::to_string),
        engine: args.engine,
        seed: params.seed,
        params: params.clone(),
        samples: args.output.samples.to_string(),
        status: "running".into(),
        time: 0.0,
        wall_seconds: 0.0,
        counters: sim.state.counters,
        notes: Vec::new(),
    };
    write_run_info(&args.out, &info)?;
    let series = Timeseries::open(&args.out, false)
        .with_context(|| format!("cannot write {}", args.out.join("timeseries.csv").display()))?;
    let sizes = Sizes::open(&args.out, false)
        .with_context(|| format!("cannot write {}", args.out.join("sizes.csv").display()))?;
    // Samples go to timeseries.csv and sizes.csv; snapshots and per-cluster
    // tables add stops of their own.
    let mut series = AtTimes::new(times.iter().copied(), series);
    let mut sizes = AtTimes::new(times.iter().copied(), sizes);
    let mut records = args.records.observers(&args.out);
    let stops = driver::stop_times(&times, &args.records.times());
    let mut observers: Vec<&mut dyn Observer> = vec![&mut series, &mut sizes];
    observers.extend(records.iter_mut().map(|o| o.as_mut() as &mut dyn Observer));
    let bar = progress_bar(params.t_max, args.output.quiet);
    let progress = |t: f64| bar.set_position(t as u64);
    let save = session::periodic_saver(&args.out, args.output.samples, args.checkpoint_every);
    let opts = RunOptions {
        check_invariants: args.output.check_invariants,
        stop: Some(stop.as_ref()),
        progress: Some(&progress),
        progress_ticks: 200,
        checkpoints: args
            .checkpoint_every
            .map(|every| Checkpoints { every, save: &save }),
    };
    let end = driver::run(&mut sim, &stops, true, &mut observers, &opts)?;
    bar.finish_and_clear();
    drop(observers);
    drop((series, sizes, records));
    session::finish(
        &args.out,
        &sim,
        end,
        &mut info,
        args.output.samples,
        args.checkpoint_every,
        started,
    )
}
