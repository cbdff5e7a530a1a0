//! Files of an output folder besides `run.json` and `timeseries.csv`: the
//! size distribution, per-cluster tables, lattice snapshots, and the
//! statistics of an ensemble. Each comes with the observer that writes it at
//! sample times.
//!
//! Formats (all CSV files have a header row; numbers use Rust's shortest
//! round-trip formatting, undefined values are `NaN`, flags are 0 or 1):
//! - `sizes.csv`: the size distribution, `t,size,count`, one row per cluster
//!   size present at each sample time (sizes increasing).
//! - `clusters-<t>.csv` (t in sweeps): one row per cluster at time t, in
//!   increasing id order: `id,size,aggregate,mobile,perimeter,radius_gyration,
//!   area_perimeter,area_gyration,bonds,bonds_normalized,d_mr,centroid_x,
//!   centroid_y,spanning,disconnected` (centroid unwrapped and wrapped back
//!   into `[0, L)`; NaN for spanning or disconnected clusters).
//! - `snapshot-<t>.png`: the lattice at time t ([`crate::io::snapshot`]),
//!   with a title strip `t = <t> sweeps`.
//! - `ensemble.csv`: `t`, then for every column c of `timeseries.csv` but `t`,
//!   `c_mean,c_se` (mean and standard error over replicas of the per-replica
//!   values, undefined values skipped) and, for the columns that can be
//!   undefined ([`Sample::MAY_BE_UNDEFINED`]), `c_n` (replicas with a value);
//!   last `replicas`.
//! - ensemble `sizes.csv`: `t,size,count_mean,count_se` over all replicas (a
//!   size absent from a replica counts 0 there).
//!
//! Everything here is deterministic: the bytes depend only on the states
//! observed, so ensembles are identical for any number of threads.

use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Write as _;
use std::fs::{File, OpenOptions};
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};

use crate::driver::{Observer, Simulation};
use crate::ensemble::{Moments, ensemble_moments};
use crate::io::snapshot::{DEFAULT_SCALE, SnapshotCell, write_snapshot_png_titled};
use crate::observe::census::{Measured, census, size_histogram};
use crate::observe::series::Sample;
use crate::state::State;

/// One sample time's size distribution: `(size, count)`, sizes increasing.
pub type Histogram = Vec<(usize, usize)>;

fn flag(b: bool) -> u8 {
    u8::from(b)
}

/// Appends the `sizes.csv` rows of one sample time to `out`.
fn push_size_rows(out: &mut String, t: u64, hist: &[(usize, usize)]) {
    for &(size, count) in hist {
        writeln!(out, "{t},{size},{count}").expect("writing to a String");
    }
}

/// Header of `sizes.csv`.
pub const SIZES_HEADER: &str = "t,size,count";

/// Writes `sizes.csv` from in-memory histograms.
pub fn write_sizes_csv(path: &Path, sizes: &[(u64, Histogram)]) -> io::Result<()> {
    let mut out = format!("{SIZES_HEADER}\n");
    for (t, hist) in sizes {
        push_size_rows(&mut out, *t, hist);
    }
    std::fs::write(path, out)
}

/// Writes an ensemble's `sizes.csv`: at every sample time and every size
/// present in some replica, the mean and standard error over all replicas of
/// the number of clusters of that size (0 where absent).
///
/// # Panics
/// If the replicas do not share the same sample times.
pub fn write_ensemble_sizes_csv(path: &Path, replicas: &[&[(u64, Histogram)]]) -> io::Result<()> {
    let mut out = String::from("t,size,count_mean,count_se\n");
    if let Some(first) = replicas.first() {
        for (row, (t, _)) in first.iter().enumerate() {
            let mut counts: BTreeMap<usize, Vec<f64>> = BTreeMap::new();
            for (k, r) in replicas.iter().enumerate() {
                assert_eq!(r[row].0, *t, "replicas with different sample times");
                for &(size, count) in &r[row].1 {
                    counts
                        .entry(size)
                        .or_insert_with(|| vec![0.0; replicas.len()])[k] = count as f64;
                }
            }
            for (size, c) in counts {
                let m = Moments::of(c);
                writeln!(out, "{t},{size},{},{}", m.mean, m.se).expect("writing to a String");
            }
        }
    }
    std::fs::write(path, out)
}

/// Writes `ensemble.csv` (format in the module docs) from the per-replica
/// samples, in replica order.
pub fn write_ensemble_csv(path: &Path, replicas: &[Vec<Sample>]) -> io::Result<()> {
    let rows = ensemble_moments(replicas);
    let mut out = String::new();
    if let Some((_, first)) = rows.first() {
        out.push('t');
        for (name, _) in first {
            write!(out, ",{name}_mean,{name}_se").expect("writing to a String");
            if Sample::MAY_BE_UNDEFINED.contains(&name.as_str()) {
                write!(out, ",{name}_n").expect("writing to a String");
            }
        }
        out.push_str(",replicas\n");
    }
    for (t, stats) in &rows {
        write!(out, "{t}").expect("writing to a String");
        for (name, m) in stats {
            write!(out, ",{},{}", m.mean, m.se).expect("writing to a String");
            if Sample::MAY_BE_UNDEFINED.contains(&name.as_str()) {
                write!(out, ",{}", m.n).expect("writing to a String");
            }
        }
        writeln!(out, ",{}", replicas.len()).expect("writing to a String");
    }
    std::fs::write(path, out)
}

/// Header of a `clusters-<t>.csv` table.
pub const CLUSTER_TABLE_HEADER: &str = "id,size,aggregate,mobile,perimeter,radius_gyration,area_perimeter,area_gyration,bonds,bonds_normalized,d_mr,centroid_x,centroid_y,spanning,disconnected";

/// Writes the per-cluster table of a census (format in the module docs).
pub fn write_cluster_table(path: &Path, clusters: &[Measured]) -> io::Result<()> {
    let mut out = format!("{CLUSTER_TABLE_HEADER}\n");
    for m in clusters {
        let s = &m.shape;
        writeln!(
            out,
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            m.id,
            s.n,
            flag(m.aggregate),
            flag(m.mobile),
            s.perimeter,
            s.rg,
            s.area_perimeter(),
            s.area_gyration(),
            s.bonds,
            s.bonds_normalized,
            s.d_mr,
            s.centroid.0,
            s.centroid.1,
            flag(s.spanning),
            flag(s.disconnected),
        )
        .expect("writing to a String");
    }
    std::fs::write(path, out)
}

/// The path of the per-cluster table at time `t` in `dir`.
pub fn cluster_table_path(dir: &Path, t: u64) -> PathBuf {
    dir.join(format!("clusters-{t}.csv"))
}

/// The path of the snapshot at time `t` in `dir`.
pub fn snapshot_path(dir: &Path, t: u64) -> PathBuf {
    dir.join(format!("snapshot-{t}.png"))
}

/// Writes a PNG picture of `state` (each cluster in its colour, mobile
/// clusters light, aggregates saturated and outlined; see
/// [`crate::io::snapshot`]) with a title strip, [`DEFAULT_SCALE`] pixels per
/// site: `4 L` x `4 L + 36` pixels.
pub fn write_state_snapshot(path: &Path, state: &State, title: &str) -> io::Result<()> {
    let c = &state.clusters;
    let cells: Vec<SnapshotCell> = c
        .cell_sites()
        .iter()
        .enumerate()
        .map(|(cell, &s)| {
            let (x, y) = state.lattice.xy(s);
            let id = c.cluster_of(cell as u32);
            SnapshotCell {
                x: x as u32,
                y: y as u32,
                cluster: id,
                mobile: state.params.n_c.allows(c.size(id)),
            }
        })
        .collect();
    write_snapshot_png_titled(path, state.lattice.side(), &cells, DEFAULT_SCALE, title)
        .map_err(io::Error::other)
}

/// Streams `sizes.csv` of a run, one sample time at a time (flushed).
pub struct SizesObserver {
    out: BufWriter<File>,
}

impl SizesObserver {
    /// Creates `dir/sizes.csv`, or appends to it when `append` (a resumed
    /// run; the header is written only into an empty file).
    pub fn open(dir: &Path, append: bool) -> io::Result<SizesObserver> {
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
        Ok(SizesObserver { out })
    }
}

impl Observer for SizesObserver {
    fn observe(&mut self, t: u64, sim: &Simulation) -> io::Result<()> {
        let mut rows = String::new();
        push_size_rows(&mut rows, t, &size_histogram(&sim.state));
        self.out.write_all(rows.as_bytes())?;
        self.out.flush()
    }
}

/// Writes `clusters-<t>.csv` into a folder at its chosen times.
pub struct ClusterTableObserver {
    dir: PathBuf,
    times: BTreeSet<u64>,
}

impl ClusterTableObserver {
    /// Tables at `times` into `dir`.
    pub fn new(dir: &Path, times: impl IntoIterator<Item = u64>) -> Self {
        ClusterTableObserver {
            dir: dir.to_path_buf(),
            times: times.into_iter().collect(),
        }
    }
}

impl Observer for ClusterTableObserver {
    fn observe(&mut self, t: u64, sim: &Simulation) -> io::Result<()> {
        if self.times.contains(&t) {
            write_cluster_table(&cluster_table_path(&self.dir, t), &census(&sim.state))?;
        }
        Ok(())
    }
}

/// Writes `snapshot-<t>.png` into a folder at its chosen times.
pub struct SnapshotObserver {
    dir: PathBuf,
    times: BTreeSet<u64>,
}

impl SnapshotObserver {
    /// Snapshots at `times` into `dir`.
    pub fn new(dir: &Path, times: impl IntoIterator<Item = u64>) -> Self {
        SnapshotObserver {
            dir: dir.to_path_buf(),
            times: times.into_iter().collect(),
        }
    }
}

impl Observer for SnapshotObserver {
    fn observe(&mut self, t: u64, sim: &Simulation) -> io::Result<()> {
        if self.times.contains(&t) {
            let title = format!("t = {t} sweeps");
            write_state_snapshot(&snapshot_path(&self.dir, t), &sim.state, &title)?;
        }
        Ok(())
    }
}

/// What an ensemble keeps of one replica: its time series and its size
/// distribution at every sample time.
#[derive(Debug, Default)]
pub struct ReplicaRecord {
    /// The `timeseries.csv` rows.
    pub samples: Vec<Sample>,
    /// The `sizes.csv` histograms.
    pub sizes: Vec<(u64, Histogram)>,
}

impl Observer for ReplicaRecord {
    fn observe(&mut self, t: u64, sim: &Simulation) -> io::Result<()> {
        self.samples.push(Sample::of(&sim.state, t));
        self.sizes.push((t, size_histogram(&sim.state)));
        Ok(())
    }
}

impl ReplicaRecord {
    /// Writes `timeseries.csv` and `sizes.csv` into `dir` (created if
    /// needed).
    pub fn write(&self, dir: &Path) -> io::Result<()> {
        std::fs::create_dir_all(dir)?;
        let mut series = crate::observe::series::CsvSeries::create(&dir.join("timeseries.csv"))?;
        for s in &self.samples {
            series.write(s)?;
        }
        write_sizes_csv(&dir.join("sizes.csv"), &self.sizes)
    }
}

/// The folder of replica `k` inside an ensemble folder:
/// `replicas/replica-0007` (four digits at least).
pub fn replica_dir(dir: &Path, k: u64) -> PathBuf {
    dir.join("replicas").join(format!("replica-{k:04}"))
}

/// Contents of an ensemble's `ensemble.json`: what was run. It holds no
/// wall-clock time or thread count (the command prints those), so that the
/// whole folder is byte-identical for any number of threads.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct EnsembleInfo {
    /// Crate version.
    pub version: String,
    /// Git commit, when known.
    pub git_commit: Option<String>,
    /// Engine of every replica.
    pub engine: crate::engine::EngineKind,
    /// Every resolved parameter.
    pub params: crate::params::Params,
    /// RNG seed; replica k uses its stream after k `jump()`s.
    pub seed: u64,
    /// Number of replicas.
    pub replicas: u64,
    /// The `--samples` specification.
    pub samples: String,
    /// `finished`.
    pub status: String,
}

/// Writes `ensemble.json` atomically.
pub fn write_ensemble_info(dir: &Path, info: &EnsembleInfo) -> io::Result<()> {
    let json = serde_json::to_vec_pretty(info).map_err(io::Error::other)?;
    crate::output::write_atomic(&dir.join("ensemble.json"), &json)
}
