//! `cellagg paper`: the reproduction of the paper (its figures, fits and a
//! report that checks each claim).

use cellagg::paper::plan::Overrides;
use cellagg::paper::{Event, PaperOptions, run_paper};
use clap::Args;
use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Mutex;

/// Arguments of `cellagg paper`.
#[derive(Args, Debug)]
pub struct PaperArgs {
    /// Output folder: `report.md`, `summary.json`, `figures/`, `runs/`. A
    /// second run into the same folder reads the finished ensembles back.
    #[arg(long, default_value = "out/paper")]
    pub out: PathBuf,
    /// The reduced plan (L = 100, 8 replicas, times / 10): a few minutes.
    #[arg(long)]
    pub quick: bool,
    /// Replicas per ensemble (default 32, or 8 with --quick).
    #[arg(long, value_parser = clap::value_parser!(u64).range(2..=100_000))]
    pub replicas: Option<u64>,
    /// Lattice side (n0 scaled to keep the densities).
    #[arg(long, value_name = "L")]
    pub lattice: Option<usize>,
    /// Factor on every time above 100 sweeps, in (0, 1].
    #[arg(long = "time-scale", value_name = "F")]
    pub time_scale: Option<f64>,
    /// Worker threads (default: one per core). The results do not depend on
    /// it.
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// Run every ensemble again (removes DIR/runs first) instead of reading
    /// the finished ones back; needed after a change of an engine.
    #[arg(long)]
    pub fresh: bool,
    /// No progress lines.
    #[arg(long, short)]
    pub quiet: bool,
}

/// Runs the reproduction and prints where the report is and the verdicts.
pub fn run(args: PaperArgs) -> anyhow::Result<ExitCode> {
    let opts = PaperOptions {
        out: args.out.clone(),
        quick: args.quick,
        overrides: Overrides {
            replicas: args.replicas,
            l: args.lattice,
            time_scale: args.time_scale,
        },
        threads: args.threads,
        fresh: args.fresh,
    };
    let bar = Mutex::new(None::<indicatif::ProgressBar>);
    let quiet = args.quiet;
    let on_event = |event: Event<'_>| {
        let mut bar = bar.lock().expect("the progress lock is never poisoned");
        match event {
            Event::Start {
                index,
                total,
                spec,
                reused,
            } => {
                if let Some(b) = bar.take() {
                    b.finish_and_clear();
                }
                if quiet {
                    return;
                }
                let what = format!(
                    "[{}/{total}] {}: {} × {} engine to t = {}",
                    index + 1,
                    spec.name,
                    spec.replicas,
                    spec.engine,
                    spec.params.t_max
                );
                if reused {
                    eprintln!("{what} (read back)");
                } else {
                    eprintln!("{what}");
                    let b = super::progress::bar(
                        spec.replicas * spec.params.t_max,
                        "replica-sweeps",
                        false,
                    );
                    *bar = Some(b);
                }
            }
            Event::Advance(dt) => {
                if let Some(b) = bar.as_ref() {
                    b.inc(dt.round() as u64);
                }
            }
            Event::Analysis => {
                if let Some(b) = bar.take() {
                    b.finish_and_clear();
                }
                if !quiet {
                    eprintln!("fits, claims, figures, report");
                }
            }
        }
    };
    let outcome = run_paper(&opts, &on_event).map_err(|e| match e {
        cellagg::paper::PaperError::Plan(p) => super::UsageError(p.to_string()).into(),
        other => anyhow::Error::from(other),
    })?;
    let count = |v| outcome.claims.iter().filter(|c| c.verdict == v).count();
    use cellagg::paper::claims::Verdict;
    // A closed stdout (`| head`) is not an error: the files are written.
    let mut out = std::io::stdout().lock();
    let _ = writeln!(
        out,
        "{} claims: {} hold, {} fail, {} undetermined, {} not checkable; {} figures; {:.0} s ({} ensembles read back) -> {}",
        outcome.claims.len(),
        count(Verdict::Holds),
        count(Verdict::Fails),
        count(Verdict::Undetermined),
        count(Verdict::NotCheckable),
        outcome.figures.len() / 2,
        outcome.wall_seconds,
        outcome.reused,
        outcome.report.display()
    );
    Ok(ExitCode::SUCCESS)
}
