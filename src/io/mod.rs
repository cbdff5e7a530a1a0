//! Input and output beyond the core: checkpoints ([`checkpoint`]), figures
//! of the M9 observables ([`plot`]) and pictures of the lattice
//! ([`snapshot`]).
//!
//! Each reports failures through its own `thiserror` enum, which names the
//! offending file.

pub mod checkpoint;
pub mod plot;
pub mod snapshot;
