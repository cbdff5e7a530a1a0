//! The output folder of `run` and `resume` (INTERFACE.md): `run.json` with
//! the resolved parameters and metadata, written atomically.

use crate::engine::EngineKind;
use crate::io::files::write_atomic;
use crate::model::params::Params;
use crate::model::state::Counters;
use serde::{Deserialize, Serialize};
use std::io;
use std::path::Path;

/// Contents of `run.json`.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct RunInfo {
    /// Crate version.
    pub version: String,
    /// Git commit, when known.
    pub git_commit: Option<String>,
    /// Engine that produced the trajectory.
    pub engine: EngineKind,
    /// Every resolved parameter.
    pub params: Params,
    /// RNG seed (also in `params`).
    pub seed: u64,
    /// The `--samples` specification.
    pub samples: String,
    /// `running`, `finished` or `interrupted`.
    pub status: String,
    /// Simulated time reached, in sweeps.
    pub time: f64,
    /// Wall-clock seconds of the run.
    pub wall_seconds: f64,
    /// Counts of actions by kind.
    pub counters: Counters,
    /// Free-form notes (for example an engine switch on resume).
    #[serde(default)]
    pub notes: Vec<String>,
}

/// Writes `run.json` atomically.
pub fn write_run_info(dir: &Path, info: &RunInfo) -> io::Result<()> {
    let json = serde_json::to_vec_pretty(info).map_err(io::Error::other)?;
    write_atomic(&dir.join("run.json"), &json)
}
