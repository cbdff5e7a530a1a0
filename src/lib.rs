//! # cellagg
//!
//! Aggregation of randomly migrating cells on a non-adhesive surface, after
//! the cellular automaton of Mukhopadhyay & De. Two engines simulate the same
//! model (`MODEL.md`, rules M1 to M10):
//!
//! - the **sweep engine** ([`engine::sweep`]): the paper's algorithm step by
//!   step, the ground truth;
//! - the **event-driven engine** ([`engine::kmc`], the default): per-cluster
//!   rates and Gillespie selection in continuous time measured in sweeps; it
//!   never simulates a certain "stay put".
//!
//! The physics of an action (M6, M7) lives only in [`rules`]; engines choose
//! who acts and advance the clock; the [`driver`] owns the time loop and the
//! observers.
//!
//! Dependencies point one way: CLI -> [`driver`] -> [`engine`] -> [`rules`]
//! -> [`clusters`], [`energy`], [`lattice`].
//!
//! ```
//! use cellagg::driver::Simulation;
//! use cellagg::engine::EngineKind;
//! use cellagg::params::Params;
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
//! cellagg: aggregation of randomly migrating cells on a non-adhesive surface
//! (Mukhopadhyay & De), with a faithful sweep engine and an event-driven engine.

pub mod clusters;
pub mod deposit;
pub mod driver;
pub mod energy;
pub mod engine;
pub mod ensemble;
pub mod fit;
pub mod io;
pub mod lattice;
pub mod observe;
pub mod output;
pub mod params;
pub mod rules;
pub mod schedule;
pub mod state;
pub mod stats;
pub mod validate;
