//! cellagg: aggregation of randomly migrating cells on a non-adhesive surface
//! (Mukhopadhyay & De), with a faithful sweep engine and an event-driven engine.
pub mod stats;
