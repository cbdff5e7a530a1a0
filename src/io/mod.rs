//! Input and output beyond the core: checkpoints ([`checkpoint`]), figures
//! of the M9 observables ([`plot`]), pictures of the lattice ([`snapshot`]),
//! the record files of an output folder ([`records`]: size distribution,
//! per-cluster tables, snapshots at chosen times) and atomic whole-file
//! writes ([`files`]).
//!
//! Each reports failures through its own `thiserror` enum (records through
//! `std::io::Error`), which names the offending file. Nothing here runs a
//! simulation: files are written from a state or read into numbers.

pub mod checkpoint;
pub mod files;
pub mod plot;
pub mod png;
pub mod records;
pub mod snapshot;
pub mod style;
