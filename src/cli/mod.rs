//! Subcommands of the `cellagg` binary (INTERFACE.md). Each one parses its
//! arguments into library types and calls the library.

mod compare;
mod ensemble;
mod fit;
mod paper;
mod plot;
mod progress;
mod records;
mod resume;
mod run;
mod scan;
mod session;
mod snapshot;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// Aggregation of randomly migrating cells on a non-adhesive surface
/// (Mukhopadhyay & De cellular automaton).
#[derive(Parser, Debug)]
#[command(name = "cellagg", version, about, long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Run one trajectory.
    Run(run::RunArgs),
    /// Statistical comparison of the two engines: the validation suite.
    Compare(compare::CompareArgs),
    /// Continue a run from a checkpoint (exactly, with the same engine).
    Resume(resume::ResumeArgs),
    /// Run independent replicas in parallel and average them.
    Ensemble(ensemble::EnsembleArgs),
    /// Fit the theory curves (K; tau_c and A_final) to a run or ensemble.
    Fit(fit::FitArgs),
    /// Draw figures (PNG and SVG) of one or several output folders.
    Plot(plot::PlotArgs),
    /// Picture the lattice saved in checkpoints (PNG).
    Snapshot(snapshot::SnapshotArgs),
    /// Parameter scans: run a grid of ensembles here, as shards or as a
    /// Slurm array, and merge them into one table.
    Scan(scan::ScanArgs),
    /// Reproduce the paper: every figure, the fits and a report that checks
    /// each claim.
    Paper(paper::PaperArgs),
}

/// An error caused by the user's input (exit code 2).
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct UsageError(pub String);

/// Runs the chosen subcommand.
pub fn dispatch(cli: Cli) -> anyhow::Result<ExitCode> {
    match cli.command {
        Command::Run(args) => run::run(args),
        Command::Compare(args) => compare::run(args),
        Command::Resume(args) => resume::resume(args),
        Command::Ensemble(args) => ensemble::run(args),
        Command::Fit(args) => fit::run(args),
        Command::Plot(args) => plot::run(args),
        Command::Snapshot(args) => snapshot::run(args),
        Command::Scan(args) => scan::run(args),
        Command::Paper(args) => paper::run(args),
    }
}
