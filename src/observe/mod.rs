//! Observables of docs/model.md M9, computed from the lattice state without
//! touching an engine.
//!
//! Role: pure functions from a set of occupied sites to numbers. Observers call
//! them at the sample times the driver chooses; nothing here mutates the state
//! or draws random numbers.
//!
//! Conventions: sites are indexed `s = y * L + x` with `x, y` in `0..L`; a
//! cluster is handed over as the slice of its site indices. Lengths are in
//! lattice spacings, areas in lattice cells.
//!
//! Costs: each per-cluster observable is O(n) or O(n log n) in the cluster's
//! size n and never allocates O(L^2) scratch space (see the submodules).

pub mod census;
pub mod geometry;
pub mod schedule;
pub mod series;
