//! The `cellagg` command line: parse, build, call the library, map errors to
//! exit codes (0 success, 1 failure, 2 bad usage, 130 interrupted).

mod cli;

use clap::Parser;
use std::process::ExitCode;

fn main() -> ExitCode {
    let args = cli::Cli::parse();
    match cli::dispatch(args) {
        Ok(code) => code,
        Err(e) => {
            let usage = e.downcast_ref::<cli::UsageError>().is_some()
                || e.downcast_ref::<cellagg::model::params::ParamError>()
                    .is_some()
                || e.downcast_ref::<cellagg::model::state::StateError>()
                    .is_some();
            eprintln!("error: {e:#}");
            ExitCode::from(if usage { 2 } else { 1 })
        }
    }
}
