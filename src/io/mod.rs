//! Input and output beyond the core: checkpoints ([`checkpoint`]), CSV
//! tables ([`table`]: the one reader, with its NaN rule, and the one serde
//! writer), the files of the M10 fits ([`fits`]: their input, `fit.json`,
//! `theory.csv`), figures of the M9 observables ([`plot`]), pictures of the
//! lattice ([`snapshot`]), the record files of an output folder
//! ([`records`]: size distribution, per-cluster tables, snapshots at chosen
//! times) and atomic whole-file writes ([`files`]); [`style`] (font,
//! palette, tick labels) and [`png`] (the one PNG encoder) are shared by
//! every picture. [`lock`] and [`folder`] keep output folders whole: one
//! writer at a time, and no files of another run.
//!
//! Each reports failures through its own `thiserror` enum (records through
//! `std::io::Error`), which names the offending file. Nothing here runs a
//! simulation: files are written from a state or read into numbers.

pub mod checkpoint;
pub mod files;
pub mod fits;
pub mod folder;
pub mod lock;
pub mod plot;
pub mod png;
pub mod records;
pub mod snapshot;
pub mod style;
pub mod table;
