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
