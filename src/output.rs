//! The output folder of a run (INTERFACE.md): `run.json` with the resolved
//! parameters and metadata, written atomically (temporary file, then
//! rename), and the `timeseries.csv` observer.

use crate::driver::{Observer, Simulation};
use crate::engine::EngineKind;
use crate::observe::series::{CsvSeries, Sample};
use crate::params::Params;
use crate::state::Counters;
use serde::{Deserialize, Serialize};
use std::io;
use std::path::Path;

/// Crate version.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");

/// The git commit the binary was built from, when known.
pub fn git_commit() -> Option<&'static str> {
    let c = env!("CELLAGG_GIT_COMMIT");
    (!c.is_empty()).then_some(c)
}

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

/// Writes `contents` to `path` atomically: a temporary file in the same
/// folder, flushed to disk, then renamed over `path`.
pub fn write_atomic(path: &Path, contents: &[u8]) -> io::Result<()> {
    use std::io::Write;
    let name = path
        .file_name()
        .ok_or_else(|| io::Error::other(format!("{} is not a file path", path.display())))?;
    let tmp = path.with_file_name(format!(".{}.tmp", name.to_string_lossy()));
    {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(contents)?;
        f.sync_all()?;
    }
    std::fs::rename(&tmp, path)
}

/// Writes `run.json` atomically.
pub fn write_run_info(dir: &Path, info: &RunInfo) -> io::Result<()> {
    let json = serde_json::to_vec_pretty(info).map_err(io::Error::other)?;
    write_atomic(&dir.join("run.json"), &json)
}

/// The `timeseries.csv` observer.
pub struct TimeseriesObserver {
    csv: CsvSeries,
}

impl TimeseriesObserver {
    /// Creates `dir/timeseries.csv` (or appends to it, for a resume).
    pub fn open(dir: &Path, append: bool) -> io::Result<TimeseriesObserver> {
        let path = dir.join("timeseries.csv");
        let csv = if append {
            CsvSeries::append(&path)?
        } else {
            CsvSeries::create(&path)?
        };
        Ok(TimeseriesObserver { csv })
    }
}

impl Observer for TimeseriesObserver {
    fn observe(&mut self, t: u64, sim: &Simulation) -> io::Result<()> {
        self.csv.write(&Sample::of(&sim.state, t))
    }
}
