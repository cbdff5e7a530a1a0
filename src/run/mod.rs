//! Orchestration: the time loop and what happens around it.
//!
//! - [`driver`]: the one time loop (samples, progress, checkpoints, stop
//!   requests, invariant checks) and the [`driver::Observer`] trait with its
//!   one time filter, [`driver::AtTimes`];
//! - [`observers`]: the observers that write an output folder's files;
//! - [`ensemble`]: the one replica runner, replicas in parallel, and the
//!   ensemble's statistics files;
//! - [`replicas`]: resumable blocks of replicas in a folder (the output of
//!   `ensemble` and of every task of a scan), with their checkpoints and
//!   completion markers;
//! - [`scan`]: grids of ensembles (`cellagg scan`): the spec, its tasks,
//!   running them anywhere, merging their results, Slurm array scripts;
//! - [`session`]: the output folder of `run` and `resume` (`run.json`).
//!
//! Engines only advance a state to a requested time; everything that
//! decides *when* to stop, sample or save lives here.

pub mod driver;
pub mod ensemble;
pub mod observers;
pub mod replicas;
pub mod scan;
pub mod session;
