//! Input and output beyond the core: checkpoints ([`checkpoint`]), figures
//! of the M9 observables ([`plot`]), pictures of the lattice ([`snapshot`])
//! and the record files of an output folder with their observers
//! ([`records`]: size distribution, per-cluster tables, snapshots at chosen
//! times, ensemble statistics).
//!
//! Each reports failures through its own `thiserror` enum (records through
//! `std::io::Error`), which names the offending file.

pub mod checkpoint;
pub mod plot;
pub mod records;
pub mod snapshot;
