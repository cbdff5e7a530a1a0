//! Input and output beyond the core: figures of the M9 observables
//! ([`plot`]), pictures of the lattice ([`snapshot`]) and the record files of
//! an output folder with their observers ([`records`]: size distribution,
//! per-cluster tables, snapshots at chosen times, ensemble statistics).
//!
//! Plots and snapshots write plain files (PNG, SVG) and report failures
//! through their own `thiserror` enums, which name the offending file.

pub mod plot;
pub mod records;
pub mod snapshot;
