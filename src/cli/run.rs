//! `cellagg run`: one trajectory.

use super::UsageError;
use super::records::RecordArgs;
use super::session::{drive, usage};
use cellagg::engine::{EngineKind, Simulation};
use cellagg::model::params::Params;
use cellagg::observe::schedule::SampleSpec;
use cellagg::run::session::Session;
use clap::Args;
use std::path::PathBuf;
use std::process::ExitCode;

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
        let mut params =
            Params::read_sources(text.as_deref().map(|t| (name.as_str(), t)), &self.sets)?;
        if let Some(seed) = self.seed {
            params.seed = seed;
        }
        if let Some(t_max) = self.t_max {
            params.t_max = t_max;
        }
        Ok(params.validated()?)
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
    /// Output folder (created if missing; it must be empty, see --force).
    #[arg(long, default_value = "out")]
    pub out: PathBuf,
    /// Replace an earlier run in the output folder: first remove the files
    /// cellagg wrote there (other files stay).
    #[arg(long)]
    pub force: bool,
    /// Also write `checkpoint-<t>.ckpt` every T sweeps (every run ends
    /// with `checkpoint.ckpt`).
    #[arg(long, value_name = "T", value_parser = clap::value_parser!(u64).range(1..))]
    pub checkpoint_every: Option<u64>,
}

pub fn run(args: RunArgs) -> anyhow::Result<ExitCode> {
    let params = args.params.resolve()?;
    let mut sim = Simulation::new(&params, args.engine)?;
    let open = if args.force {
        Session::start_replacing
    } else {
        Session::start
    };
    let session = open(
        &args.out,
        &sim,
        args.output.samples,
        args.checkpoint_every,
        args.records.records(),
    )
    .map_err(usage)?;
    drive(
        session,
        &mut sim,
        args.output.check_invariants,
        args.output.quiet,
    )
}
