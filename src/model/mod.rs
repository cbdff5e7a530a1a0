//! The model of `docs/model.md`, rules M1 to M7, with no engine in it.
//!
//! | rule | file |
//! |---|---|
//! | parameters and their ranges | [`params`] |
//! | M1 lattice, boundaries | [`lattice`] |
//! | M2 deposition | [`deposit`] |
//! | M3 neighbourhoods, energy | [`energy`] |
//! | M4 clusters, stickiness; M7's connectivity veto | [`clusters`] |
//! | M6, M8 probabilities and rates, the n_c rule | [`rates`] |
//! | M6, M7 what an action does | [`rules`] |
//! | the whole system and its invariants | [`state`] |
//! | large arrays on huge pages (and the program's allocator) | [`pages`] |
//!
//! Imports go downwards in that table's order of dependence: `lattice`
//! knows only `params`; `energy`, `deposit` and `clusters` know the
//! lattice; `rates` knows only `params`; `rules` acts on a [`state::State`]
//! and is the only file that changes one.

pub mod clusters;
pub mod deposit;
pub mod energy;
pub mod lattice;
pub mod lists;
pub mod pages;
pub mod params;
pub mod rates;
pub mod rules;
pub mod state;
