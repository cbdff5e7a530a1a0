//! # cellagg
//!
//! Aggregation of randomly migrating cells on a non-adhesive surface, after
//! the cellular automaton of Mukhopadhyay & De. Two engines simulate the same
//! model (`docs/model.md`, rules M1 to M10):
//!
//! - the **sweep engine** ([`engine::sweep`]): the paper's algorithm step by
//!   step, the ground truth;
//! - the **event-driven engine** ([`engine::kmc`], the default): per-cluster
//!   rates and Gillespie selection in continuous time measured in sweeps; it
//!   never simulates a certain "stay put".
//!
//! The physics of an action lives only in [`model::rules`]; engines choose
//! who acts and advance the clock; the driver ([`run::driver`]) owns the
//! time loop and the observers.
//!
//! Layers, each a folder, imports only downwards: [`model`] (M1-M7) ->
//! [`engine`] (M5, M8) -> [`observe`] (M9) -> [`io`] -> [`run`]; beside
//! them [`analysis`] (M10 fits) and, on top, [`validate`] (the validation
//! suite and its positive controls), [`paper`] (the reproduction of the
//! paper's figures and claims) and the command line.
//!
//! A simulation from typed parameters, one sample of its observables, and
//! an output folder written by the same session code as `cellagg run`:
//!
//! ```
//! use cellagg::engine::{EngineKind, Simulation};
//! use cellagg::model::params::Params;
//! use cellagg::observe::schedule::SampleSpec;
//! use cellagg::observe::series::{Column, Sample};
//! use cellagg::run::session::{Records, Session, SessionOptions};
//!
//! // 60 cells on a 40 x 40 torus, 200 sweeps, the event-driven engine.
//! let params = Params::builder().l(40).n0(60).t_max(200).build()?;
//! let mut sim = Simulation::new(&params, EngineKind::Kmc)?;
//! let before = sim.state.clusters.count();
//! sim.advance(100.0);
//! let sample = Sample::of(&sim.state, 100);
//! assert!(sample.clusters <= before); // clusters only merge
//! assert_eq!(sample.value(Column::Clusters), sample.clusters as f64);
//!
//! // The rest of the run into a folder: run.json, timeseries.csv, sizes.csv
//! // and checkpoint.ckpt, as `cellagg run --samples lin:50` writes them.
//! let dir = std::env::temp_dir().join(format!("cellagg-doc-{}", std::process::id()));
//! let mut sim = Simulation::new(&params, EngineKind::Kmc)?;
//! let mut session = Session::start(&dir, &sim, SampleSpec::Lin(50), None, Records::default())?;
//! let end = session.run(&mut sim, &SessionOptions::default())?;
//! let info = session.finish(&sim, end)?;
//! assert_eq!(info.time, 200.0);
//! let rows = std::fs::read_to_string(dir.join("timeseries.csv"))?.lines().count();
//! assert_eq!(rows, 1 + 5); // header, then t = 0, 50, 100, 150, 200
//! # std::fs::remove_dir_all(&dir)?;
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod analysis;
pub mod engine;
pub mod io;
pub mod model;
pub mod observe;
pub mod paper;
pub mod run;
pub mod validate;

/// Crate version.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");

/// The git commit the binary was built from, when known.
pub fn git_commit() -> Option<&'static str> {
    let c = env!("CELLAGG_GIT_COMMIT");
    (!c.is_empty()).then_some(c)
}
