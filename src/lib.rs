//! cellagg: aggregation of randomly migrating cells on a non-adhesive surface
//! (Mukhopadhyay & De), with a faithful sweep engine and an event-driven engine.

pub mod clusters;
pub mod deposit;
pub mod energy;
pub mod engine;
pub mod lattice;
pub mod observe;
pub mod params;
pub mod rules;
pub mod state;
pub mod schedule;
pub mod driver;
