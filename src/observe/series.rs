//! One row of `timeseries.csv` per sample time, and the writer of that file.
//!
//! A [`Sample`] is computed from the state alone, only at sample times, so
//! observables cost nothing between samples. Rows are written whole and
//! flushed one at a time: a killed run leaves every row up to its last
//! sample.

use crate::state::State;
use serde::{Deserialize, Serialize};
use std::fs::{File, OpenOptions};
use std::io::{self, BufWriter, Write};
use std::path::Path;

/// The columns of `timeseries.csv` (INTERFACE.md).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Sample {
    /// Time in sweeps.
    pub t: u64,
    /// Number of clusters N(t).
    pub clusters: usize,
    /// Size of the largest cluster.
    pub largest: usize,
    /// Total pair energy.
    pub energy: f64,
    /// Accepted translations, cumulative.
    pub moves: u64,
    /// Accepted rolls, cumulative.
    pub rolls: u64,
}

impl Sample {
    /// The observables of `state` at sample time `t`.
    pub fn of(state: &State, t: u64) -> Sample {
        Sample {
            t,
            clusters: state.clusters.count(),
            largest: state.largest(),
            energy: state.energy.total(),
            moves: state.counters.moves,
            rolls: state.counters.rolls,
        }
    }
}

/// Appends rows to a CSV file, header first when the file is new.
pub struct CsvSeries {
    out: BufWriter<File>,
    header_written: bool,
}

impl CsvSeries {
    /// Creates (truncates) `path`.
    pub fn create(path: &Path) -> io::Result<CsvSeries> {
        Ok(CsvSeries {
            out: BufWriter::new(File::create(path)?),
            header_written: false,
        })
    }

    /// Opens `path` for appending; the header is written only if the file is
    /// empty.
    pub fn append(path: &Path) -> io::Result<CsvSeries> {
        let file = OpenOptions::new().create(true).append(true).open(path)?;
        let header_written = file.metadata()?.len() > 0;
        Ok(CsvSeries {
            out: BufWriter::new(file),
            header_written,
        })
    }

    /// Writes one row (and the header before the first) and flushes it.
    pub fn write<T: Serialize>(&mut self, row: &T) -> io::Result<()> {
        let mut w = csv::WriterBuilder::new()
            .has_headers(!self.header_written)
            .from_writer(Vec::new());
        w.serialize(row).map_err(io::Error::other)?;
        let bytes = w
            .into_inner()
            .map_err(|e| io::Error::other(e.to_string()))?;
        self.header_written = true;
        self.out.write_all(&bytes)?;
        self.out.flush()
    }
}
