//! Options of `run` that add record files at chosen times: lattice snapshots
//! and per-cluster tables (formats in `cellagg::io::records`).

use super::UsageError;
use cellagg::run::driver::Observer;
use cellagg::run::observers::{ClusterTables, Snapshots};
use clap::Args;
use std::path::Path;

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
    /// Refuses times after `t_max`.
    pub fn check(&self, t_max: u64) -> Result<(), UsageError> {
        for (flag, times) in [
            ("--snapshots", &self.snapshots),
            ("--clusters-at", &self.clusters_at),
        ] {
            if let Some(t) = times.iter().find(|&&t| t > t_max) {
                return Err(UsageError(format!(
                    "{flag} {t}: after t_max = {t_max} sweeps"
                )));
            }
        }
        Ok(())
    }

    /// The stop times these records need besides the samples.
    pub fn times(&self) -> Vec<u64> {
        self.snapshots
            .iter()
            .chain(&self.clusters_at)
            .copied()
            .collect()
    }

    /// The observers writing these records into `dir`.
    pub fn observers(&self, dir: &Path) -> Vec<Box<dyn Observer>> {
        let mut out: Vec<Box<dyn Observer>> = Vec::new();
        if !self.snapshots.is_empty() {
            out.push(Box::new(Snapshots::at(dir, self.snapshots.iter().copied())));
        }
        if !self.clusters_at.is_empty() {
            out.push(Box::new(ClusterTables::at(
                dir,
                self.clusters_at.iter().copied(),
            )));
        }
        out
    }
}
