//! The observers that write an output folder's files at sample times:
//! `timeseries.csv` ([`Timeseries`]), `sizes.csv` ([`Sizes`]), per-cluster
//! tables `clusters-<t>.csv` ([`ClusterTables`]) and lattice pictures
//! `snapshot-<t>.png` ([`Snapshots`]); and [`ReplicaRecord`], a replica's
//! samples and size distributions kept in memory. Formats are in
//! [`crate::io::records`] and [`crate::observe::series`].
//!
//! Observers that fire only at chosen times are wrapped in
//! [`AtTimes`]; none of them filters times itself. Every file is written
//! row by row (flushed) or whole, so a killed run leaves whole rows.

use crate::io::records::{
    Histogram, SIZES_HEADER, cluster_table_path, push_size_rows, snapshot_path,
    write_cluster_table, write_state_snapshot,
};
use crate::io::snapshot::Scale;
use crate::model::state::State;
use crate::observe::census::{census, size_histogram};
use crate::observe::series::{CsvSeries, Sample};
use crate::run::driver::{AtTimes, Observer};
use std::fs::{File, OpenOptions};
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};

/// Appends the rows of `timeseries.csv`.
pub struct Timeseries {
    csv: CsvSeries,
}

impl Timeseries {
    /// Creates `dir/timeseries.csv` (or appends to it, for a resume).
    pub fn open(dir: &Path, append: bool) -> io::Result<Timeseries> {
        let path = dir.join("timeseries.csv");
        let csv = if append {
            CsvSeries::append(&path)?
        } else {
            CsvSeries::create(&path)?
        };
        Ok(Timeseries { csv })
    }
}

impl Observer for Timeseries {
    fn observe(&mut self, t: u64, state: &State) -> io::Result<()> {
        self.csv.write(&Sample::of(state, t))
    }
}

/// Streams `sizes.csv` of a run, one sample time at a time (flushed).
pub struct Sizes {
    out: BufWriter<File>,
}

impl Sizes {
    /// Creates `dir/sizes.csv`, or appends to it when `append` (a resumed
    /// run; the header is written only into an empty file).
    pub fn open(dir: &Path, append: bool) -> io::Result<Sizes> {
        let path = dir.join("sizes.csv");
        let file = if append {
            OpenOptions::new().create(true).append(true).open(&path)?
        } else {
            File::create(&path)?
        };
        let empty = file.metadata()?.len() == 0;
        let mut out = BufWriter::new(file);
        if empty {
            writeln!(out, "{SIZES_HEADER}")?;
        }
        Ok(Sizes { out })
    }
}

impl Observer for Sizes {
    fn observe(&mut self, t: u64, state: &State) -> io::Result<()> {
        let mut rows = String::new();
        push_size_rows(&mut rows, t, &size_histogram(state));
        self.out.write_all(rows.as_bytes())?;
        self.out.flush()
    }
}

/// Writes `clusters-<t>.csv` into a folder at every time it observes.
pub struct ClusterTables {
    dir: PathBuf,
}

impl ClusterTables {
    /// Tables at `times` into `dir`.
    pub fn at(dir: &Path, times: impl IntoIterator<Item = u64>) -> AtTimes<ClusterTables> {
        AtTimes::new(
            times,
            ClusterTables {
                dir: dir.to_path_buf(),
            },
        )
    }
}

impl Observer for ClusterTables {
    fn observe(&mut self, t: u64, state: &State) -> io::Result<()> {
        write_cluster_table(&cluster_table_path(&self.dir, t), &census(state))
    }
}

/// Writes `snapshot-<t>.png` into a folder at every time it observes, at
/// the scale [`Scale::fit`] chooses from the lattice side.
pub struct Snapshots {
    dir: PathBuf,
}

impl Snapshots {
    /// Snapshots at `times` into `dir`.
    pub fn at(dir: &Path, times: impl IntoIterator<Item = u64>) -> AtTimes<Snapshots> {
        AtTimes::new(
            times,
            Snapshots {
                dir: dir.to_path_buf(),
            },
        )
    }
}

impl Observer for Snapshots {
    fn observe(&mut self, t: u64, state: &State) -> io::Result<()> {
        let title = format!("t = {t} sweeps");
        let scale = Scale::fit(state.lattice.side());
        write_state_snapshot(&snapshot_path(&self.dir, t), state, scale, &title)
    }
}

/// A replica's time series and its size distribution at every sample time,
/// in memory.
#[derive(Debug, Default)]
pub struct ReplicaRecord {
    /// The `timeseries.csv` rows.
    pub samples: Vec<Sample>,
    /// The `sizes.csv` histograms.
    pub sizes: Vec<(u64, Histogram)>,
}

impl Observer for ReplicaRecord {
    fn observe(&mut self, t: u64, state: &State) -> io::Result<()> {
        self.samples.push(Sample::of(state, t));
        self.sizes.push((t, size_histogram(state)));
        Ok(())
    }
}

/// The folder of replica `k` inside an ensemble folder:
/// `replicas/replica-0007` (four digits at least).
pub fn replica_dir(dir: &Path, k: u64) -> PathBuf {
    dir.join("replicas").join(format!("replica-{k:04}"))
}
