//! The `cellagg` command line: parse, build, call the library, map errors to
//! exit codes (0 success, 1 failure, 2 bad usage, 130 interrupted).
//!
//! Errors are printed once: the message of each cause in turn, leaving out
//! a cause whose text its outer error already contains. A write past a file
//! size limit (`ulimit -f`) fails with an error instead of killing the
//! process (SIGXFSZ is caught), so that the run can record it.

mod cli;

use clap::Parser;
use std::process::ExitCode;

/// Large blocks on huge pages (`cellagg::model::pages`): on a large lattice
/// most reads of the per-cell arrays would otherwise also miss the
/// address-translation cache.
#[global_allocator]
static ALLOC: cellagg::model::pages::HugePageAlloc = cellagg::model::pages::HugePageAlloc;

/// The error and its causes, each said once.
fn message(e: &anyhow::Error) -> String {
    let mut out = String::new();
    for cause in e.chain() {
        let text = cause.to_string();
        if out.contains(&text) {
            continue;
        }
        if !out.is_empty() {
            out.push_str(": ");
        }
        out.push_str(&text);
    }
    out
}

fn main() -> ExitCode {
    let args = cli::Cli::parse();
    // Caught, so that writes past `ulimit -f` return EFBIG.
    let _ = signal_hook::flag::register(
        signal_hook::consts::SIGXFSZ,
        std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false)),
    );
    match cli::dispatch(args) {
        Ok(code) => code,
        Err(e) => {
            let usage = e.downcast_ref::<cli::UsageError>().is_some()
                || e.downcast_ref::<cellagg::model::params::ParamError>()
                    .is_some()
                || e.downcast_ref::<cellagg::model::state::StateError>()
                    .is_some()
                || e.downcast_ref::<cellagg::io::folder::StaleInput>()
                    .is_some();
            eprintln!("error: {}", message(&e));
            ExitCode::from(if usage { 2 } else { 1 })
        }
    }
}
