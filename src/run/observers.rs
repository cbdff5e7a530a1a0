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
use crate::observe::series::{CsvSeries, Frame, Sample};
use crate::run::driver::{AtTimes, Observer};
use std::fs::{File, OpenOptions};
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::mpsc;

/// Appends the rows of `timeseries.csv`.
///
/// A row is measured on a thread of its own while the simulation goes on:
/// `observe` copies out what the row reads ([`Frame`], O(cells)) and hands
/// it to the thread, and the row is written by the next `observe` or by
/// [`Observer::flush`], which wait for it. The rows are those of
/// [`Sample::of`] at the same states, in the same order; at most one frame
/// is out at a time, and it is freed as soon as it is measured, so memory
/// is what a census in place needs. Measuring is most of a sample's cost
/// (the clusters' shapes), and on a large lattice sampling is a fifth of
/// the early phase.
pub struct Timeseries {
    csv: CsvSeries,
    worker: Option<Measurer>,
    /// A frame is out: its row comes back from the worker.
    pending: bool,
}

/// The thread that measures frames, one at a time.
struct Measurer {
    frames: mpsc::Sender<Frame>,
    rows: mpsc::Receiver<Sample>,
}

impl Measurer {
    /// The thread, or the error of starting it.
    fn start() -> io::Result<Measurer> {
        let (frames, inbox) = mpsc::channel::<Frame>();
        let (outbox, rows) = mpsc::channel();
        std::thread::Builder::new()
            .name("timeseries".into())
            .spawn(move || {
                for frame in inbox {
                    // Measuring consumes the frame: it is held only until
                    // its row is made.
                    let row = frame.sample();
                    if outbox.send(row).is_err() {
                        break;
                    }
                }
            })?;
        Ok(Measurer { frames, rows })
    }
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
        Ok(Timeseries {
            csv,
            worker: None,
            pending: false,
        })
    }

    /// Waits for the frame that is out, if any, and writes its row.
    fn collect(&mut self) -> io::Result<()> {
        let Some(worker) = self.worker.as_ref().filter(|_| self.pending) else {
            return Ok(());
        };
        self.pending = false;
        let row = worker
            .rows
            .recv()
            .map_err(|_| io::Error::other("the thread measuring timeseries.csv rows failed"))?;
        self.csv.write(&row)
    }
}

impl Observer for Timeseries {
    fn observe(&mut self, t: u64, state: &State) -> io::Result<()> {
        self.collect()?;
        let frame = Frame::take(state, t);
        if self.worker.is_none() {
            // None when no thread can be started: then rows are measured
            // here.
            self.worker = Measurer::start().ok();
        }
        let Some(worker) = &self.worker else {
            return self.csv.write(&frame.sample());
        };
        match worker.frames.send(frame) {
            Ok(()) => {
                self.pending = true;
                Ok(())
            }
            Err(mpsc::SendError(frame)) => {
                // The thread is gone (it can only have panicked).
                self.worker = None;
                self.csv.write(&frame.sample())
            }
        }
    }

    fn flush(&mut self) -> io::Result<()> {
        self.collect()
    }
}

impl Drop for Timeseries {
    /// A row still out is written, best effort (a run ended by
    /// [`crate::run::driver::run`] has none: it flushes before returning).
    fn drop(&mut self) {
        let _ = self.collect();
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::{EngineKind, Simulation};
    use crate::model::params::Params;
    use crate::run::driver::{Checkpoints, RunOptions, run};
    use std::cell::RefCell;

    fn params() -> Params {
        Params {
            l: 40,
            n0: 240,
            t_max: 30,
            ..Params::default()
        }
    }

    /// A fresh kmc run of [`params`] through `times`, observed by
    /// `observer`.
    fn run_from_start(times: &[u64], observer: &mut dyn Observer) {
        let mut sim = Simulation::new(&params(), EngineKind::Kmc).unwrap();
        run(
            &mut sim,
            times,
            true,
            &mut [observer],
            &RunOptions::default(),
        )
        .unwrap();
    }

    fn lines(path: &Path) -> usize {
        std::fs::read_to_string(path).unwrap().lines().count()
    }

    #[test]
    fn rows_measured_on_their_thread_are_those_of_sample_of_in_order() {
        let dir = tempfile::tempdir().unwrap();
        let times: Vec<u64> = (0..=30).step_by(3).collect();
        let mut series = Timeseries::open(dir.path(), false).unwrap();
        run_from_start(&times, &mut series);
        // `run` flushed: the last row is on disk before the observer goes.
        let path = dir.path().join("timeseries.csv");
        assert_eq!(lines(&path), times.len() + 1);
        drop(series);

        let mut record = ReplicaRecord::default();
        run_from_start(&times, &mut record);
        let expected = dir.path().join("expected.csv");
        let mut csv = CsvSeries::create(&expected).unwrap();
        for sample in &record.samples {
            csv.write(sample).unwrap();
        }
        drop(csv);
        assert_eq!(
            std::fs::read(&path).unwrap(),
            std::fs::read(&expected).unwrap()
        );
    }

    #[test]
    fn a_checkpoint_is_saved_after_every_row_up_to_its_time() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("timeseries.csv");
        let times: Vec<u64> = (0..=30).collect();
        let mut sim = Simulation::new(&params(), EngineKind::Kmc).unwrap();
        let mut series = Timeseries::open(dir.path(), false).unwrap();
        let seen = RefCell::new(Vec::new());
        let save = |t: u64, _: &Simulation| {
            seen.borrow_mut().push((t, lines(&path)));
            Ok(())
        };
        let opts = RunOptions {
            checkpoints: Some(Checkpoints {
                every: 7,
                save: &save,
            }),
            ..RunOptions::default()
        };
        run(&mut sim, &times, true, &mut [&mut series], &opts).unwrap();
        // Header, then one row per sample time 0..=t.
        let want: Vec<(u64, usize)> = [7, 14, 21, 28]
            .iter()
            .map(|&t| (t, t as usize + 2))
            .collect();
        assert_eq!(seen.into_inner(), want);
    }

    #[test]
    fn a_dropped_timeseries_writes_its_last_row() {
        let dir = tempfile::tempdir().unwrap();
        let sim = Simulation::new(&params(), EngineKind::Kmc).unwrap();
        let mut series = Timeseries::open(dir.path(), false).unwrap();
        series.observe(0, &sim.state).unwrap();
        drop(series);
        assert_eq!(lines(&dir.path().join("timeseries.csv")), 2);
    }
}
