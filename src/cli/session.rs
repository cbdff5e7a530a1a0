//! What `run` and `resume` share on the command line: SIGINT/SIGTERM
//! handling, driving a [`Session`] with a progress bar, and the end of a run
//! (one line on stderr and the exit code: 0 finished, 130 interrupted).
//!
//! Interruption: the first SIGINT or SIGTERM sets a flag; the driver stops
//! at the engine's next safe point (after the current event for `kmc`, at
//! the end of the current sweep for `sweep`), the session writes
//! `checkpoint.ckpt` and `run.json` (every sample row is already flushed) and
//! the process exits with 130, naming the checkpoint. A second signal exits
//! at once with 130; the files on disk are still whole, because every one of
//! them is written atomically or row by row.
//!
//! A run that fails (a full disk, an invariant mismatch) exits with code 1
//! and an error naming the file; `run.json` then says `failed`, with the
//! reason, and the folder ends on whole rows.

use super::UsageError;
use super::progress;
use cellagg::engine::Simulation;
use cellagg::io::checkpoint;
use cellagg::io::folder::FolderError;
use cellagg::run::driver::RunEnd;
use cellagg::run::session::{Session, SessionError, SessionOptions};
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

/// Exit code of an interrupted run (128 + SIGINT, the shell convention).
pub const EXIT_INTERRUPTED: u8 = 130;

/// Installs the SIGINT/SIGTERM handlers and returns the stop flag they set.
/// A signal that arrives while the flag is already set exits at once.
pub fn install_signal_handlers() -> anyhow::Result<Arc<AtomicBool>> {
    use signal_hook::consts::{SIGINT, SIGTERM};
    let stop = Arc::new(AtomicBool::new(false));
    for sig in [SIGINT, SIGTERM] {
        // The shutdown must be registered first: it fires only when the
        // flag was already set by an earlier signal.
        signal_hook::flag::register_conditional_shutdown(
            sig,
            EXIT_INTERRUPTED as i32,
            Arc::clone(&stop),
        )?;
        signal_hook::flag::register(sig, Arc::clone(&stop))?;
    }
    Ok(stop)
}

/// A session error as the command line reports it: a bad request, a used
/// output folder and files beside a checkpoint that are not its run's are
/// bad usage (exit code 2).
pub fn usage(e: SessionError) -> anyhow::Error {
    match e {
        SessionError::Request(m) | SessionError::Mismatch(m) => UsageError(m).into(),
        SessionError::Folder(e @ FolderError::NotEmpty { .. }) => UsageError(e.to_string()).into(),
        e => e.into(),
    }
}

/// Runs `sim` in `session` to its t_max with a progress bar and signal
/// handling, finishes the session and reports.
pub fn drive(
    mut session: Session,
    sim: &mut Simulation,
    check_invariants: Option<u64>,
    quiet: bool,
) -> anyhow::Result<ExitCode> {
    for w in session.warnings() {
        eprintln!("warning: {w}");
    }
    let stop = install_signal_handlers()?;
    let bar = progress::bar(sim.state.params.t_max, "sweeps", quiet);
    bar.set_position(sim.time() as u64);
    let progress = |t: f64| bar.set_position(t as u64);
    let opts = SessionOptions {
        check_invariants,
        stop: Some(stop.as_ref()),
        progress: Some(&progress),
    };
    let end = session.run(sim, &opts).map_err(usage)?;
    bar.finish_and_clear();
    let dir = session.dir().to_path_buf();
    let info = session.finish(sim, end).map_err(usage)?;
    match end {
        RunEnd::Finished => {
            eprintln!(
                "{} engine: t = {} sweeps, {} clusters, largest {}, {:.3} s -> {}",
                info.engine,
                info.time,
                sim.state.clusters.count(),
                sim.state.largest(),
                info.wall_seconds,
                dir.display()
            );
            Ok(ExitCode::SUCCESS)
        }
        RunEnd::Interrupted(t) => {
            eprintln!(
                "interrupted at t = {t} sweeps: checkpoint written to {p}; \
                 continue with `cellagg resume {p}`",
                p = checkpoint::final_path(&dir).display()
            );
            Ok(ExitCode::from(EXIT_INTERRUPTED))
        }
    }
}
