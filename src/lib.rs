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
//! suite and its positive controls) and the command line.
//!
//! ```
//! use cellagg::engine::{EngineKind, Simulation};
//! use cellagg::model::params::Params;
//!
//! // A small system: 60 cells on a 40 x 40 torus, 200 sweeps.
//! let params = Params::from_sources(None, &["L=40".into(), "n0=60".into(), "t_max=200".into()])?;
//! let mut sim = Simulation::new(&params, EngineKind::Kmc)?;
//! let before = sim.state.clusters.count();
//! sim.advance(params.t_max as f64);
//! assert!(sim.state.clusters.count() <= before); // clusters only merge
//! assert_eq!(sim.state.clusters.cells(), 60); // cells are conserved
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod analysis;
pub mod engine;
pub mod io;
pub mod model;
pub mod observe;
pub mod run;
pub mod validate;

/// Crate version.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");

/// The git commit the binary was built from, when known.
pub fn git_commit() -> Option<&'static str> {
    let c = env!("CELLAGG_GIT_COMMIT");
    (!c.is_empty()).then_some(c)
}
