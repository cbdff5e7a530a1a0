//! Input and output beyond the core: figures of the M9 observables
//! ([`plot`]) and pictures of the lattice ([`snapshot`]).
//!
//! Both write plain files (PNG, SVG) and report failures through their own
//! `thiserror` enums, which name the offending file.

pub mod plot;
pub mod snapshot;
