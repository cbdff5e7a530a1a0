//! Options of `run` and `resume` that add record files at chosen times:
//! lattice snapshots and per-cluster tables (see `cellagg::run::session`).

use cellagg::run::session::Records;
use clap::Args;

/// `--snapshots` and `--clusters-at`.
#[derive(Args, Debug, Clone, Default)]
pub struct RecordArgs {
    /// Write a lattice picture `snapshot-<t>.png` at these times (sweeps,
    /// comma-separated, each <= t_max), e.g. `--snapshots 10,100,4000`.
    #[arg(long, value_name = "T1,T2,...", value_delimiter = ',')]
    pub snapshots: Vec<u64>,
    /// Write a per-cluster table `clusters-<t>.csv` (size, perimeter, Rg,
    /// bonds, D_mr, centroid, ...) at these times (sweeps, comma-separated).
    #[arg(long = "clusters-at", value_name = "T1,T2,...", value_delimiter = ',')]
    pub clusters_at: Vec<u64>,
}

impl RecordArgs {
    /// The records a session writes.
    pub fn records(&self) -> Records {
        Records {
            snapshots: self.snapshots.clone(),
            clusters_at: self.clusters_at.clone(),
        }
    }
}
