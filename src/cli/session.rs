//! What `run` and `resume` share: SIGINT/SIGTERM handling, periodic and
//! final checkpoints in the output folder, limits on what a run may be asked
//! to write, and the end of a run (`run.json`, one line on stderr, the exit
//! code: 0 finished, 130 interrupted).
//!
//! Interruption: the first SIGINT or SIGTERM sets a flag; the driver stops
//! at the engine's next safe point (after the current event for `kmc`, at
//! the end of the current sweep for `sweep`), the run writes
//! `checkpoint.ckpt` and `run.json` (every sample row is already flushed) and
//! exits with 130, naming the checkpoint. A second signal exits at once with
//! 130; the files on disk are still whole, because every one of them is
//! written atomically or row by row.

use super::UsageError;
use cellagg::engine::Simulation;
use cellagg::io::checkpoint::{self, Checkpoint};
use cellagg::observe::schedule::SampleSpec;
use cellagg::run::driver::RunEnd;
use cellagg::run::session::{RunInfo, write_run_info};
use std::path::Path;
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

/// Exit code of an interrupted run (128 + SIGINT, the shell convention).
pub const EXIT_INTERRUPTED: u8 = 130;

/// Most sample rows a run may be asked for (`--samples lin:K` with a huge
/// t_max would otherwise allocate forever).
pub const MAX_SAMPLES: u64 = 10_000_000;

/// Most periodic checkpoints a run may be asked for.
pub const MAX_CHECKPOINTS: u64 = 1_000_000;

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

/// Refuses schedules that would write an unreasonable number of rows or
/// checkpoint files.
pub fn check_limits(
    samples: SampleSpec,
    t_max: u64,
    checkpoint_every: Option<u64>,
) -> Result<(), UsageError> {
    if let SampleSpec::Lin(k) = samples
        && t_max / k > MAX_SAMPLES
    {
        return Err(UsageError(format!(
            "--samples {samples} with t_max = {t_max} asks for {} sample rows; at most {MAX_SAMPLES} are allowed (use a larger K or log:K)",
            t_max / k
        )));
    }
    if let Some(every) = checkpoint_every
        && t_max / every > MAX_CHECKPOINTS
    {
        return Err(UsageError(format!(
            "--checkpoint-every {every} with t_max = {t_max} asks for {} checkpoint files; at most {MAX_CHECKPOINTS} are allowed",
            t_max / every
        )));
    }
    Ok(())
}

/// The writer of `checkpoint-<t>.ckpt` for `--checkpoint-every`.
pub fn periodic_saver(
    out: &Path,
    samples: SampleSpec,
    checkpoint_every: Option<u64>,
) -> impl Fn(u64, &Simulation) -> std::io::Result<()> + '_ {
    move |t, sim| {
        Checkpoint::capture(sim, samples, checkpoint_every)
            .write(&checkpoint::periodic_path(out, t))
            .map_err(std::io::Error::other)
    }
}

/// Ends a run: writes `checkpoint.ckpt` and `run.json`, reports on stderr
/// and returns the exit code (0 finished, 130 interrupted).
pub fn finish(
    out: &Path,
    sim: &Simulation,
    end: RunEnd,
    info: &mut RunInfo,
    samples: SampleSpec,
    checkpoint_every: Option<u64>,
    started: Instant,
) -> anyhow::Result<ExitCode> {
    let path = checkpoint::final_path(out);
    Checkpoint::capture(sim, samples, checkpoint_every).write(&path)?;
    info.status = match end {
        RunEnd::Finished => "finished".into(),
        RunEnd::Interrupted(_) => "interrupted".into(),
    };
    info.time = sim.time();
    info.wall_seconds += started.elapsed().as_secs_f64();
    info.counters = sim.state.counters;
    write_run_info(out, info)?;
    match end {
        RunEnd::Finished => {
            eprintln!(
                "{} engine: t = {} sweeps, {} clusters, largest {}, {:.3} s -> {}",
                info.engine,
                info.time,
                sim.state.clusters.count(),
                sim.state.largest(),
                info.wall_seconds,
                out.display()
            );
            Ok(ExitCode::SUCCESS)
        }
        RunEnd::Interrupted(t) => {
            eprintln!(
                "interrupted at t = {t} sweeps: checkpoint written to {p}; \
                 continue with `cellagg resume {p}`",
                p = path.display()
            );
            Ok(ExitCode::from(EXIT_INTERRUPTED))
        }
    }
}
