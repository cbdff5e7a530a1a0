//! The ensembles of the plan, run or read back ([`Ensemble::obtain`]): a
//! finished ensemble whose folder matches its spec is read, not run again,
//! so an interrupted `cellagg paper` resumes at the first ensemble it had
//! not finished, and a second run only redraws and rechecks. The match is on
//! what was run (parameters, engine, replicas, samples), not on the code
//! that ran it: after a change of an engine, start afresh (`--fresh`); the
//! report names the commit that made each ensemble.
//!
//! The folder of an ensemble, `DIR/runs/<name>/`:
//! - `ensemble.json`, `ensemble.csv` and `replicas/replica-<k>/timeseries.csv`
//!   as `cellagg ensemble` writes them (so `cellagg fit` and `cellagg plot`
//!   work on it); `ensemble.json` is written last, so its presence with
//!   status `finished` and the spec's parameters, engine, replicas and
//!   samples marks the ensemble as done;
//! - `shapes.csv`: `t,replica,size,radius_gyration` of every cluster with
//!   n >= n_min and a finite Rg at the times of `log:5` (for the fractal
//!   dimension by size band, [`super::dimension`]);
//! - `snapshot-<t>.csv`: `x,y,cluster,mobile` of replica 0's cells at the
//!   snapshot times;
//! - `timing.json`: the wall-clock seconds and threads of the run that made
//!   it (kept out of `ensemble.json`, which is byte-identical for any
//!   number of threads).
//!
//! Cost: running is the simulation's (replicas in parallel); reading is
//! linear in the files.

use std::collections::BTreeMap;
use std::io;
use std::path::{Path, PathBuf};
use std::time::Instant;

use serde::{Deserialize, Serialize};

use super::plan::{EnsembleSpec, SAMPLES};
use crate::engine::Simulation;
use crate::io::snapshot::{SnapshotCell, snapshot_cells};
use crate::io::table::{Num, Table, write_csv};
use crate::model::state::State;
use crate::observe::census::for_each_cluster;
use crate::observe::schedule::SampleSpec;
use crate::observe::series::{Column, CsvSeries, Sample};
use crate::run::driver::{AtTimes, Observer, stop_times};
use crate::run::ensemble::{
    Collect, EnsembleInfo, Moments, par_replicas, run_replica, write_ensemble_csv,
    write_ensemble_info,
};
use crate::run::observers::replica_dir;
use crate::run::session::Status;

/// Times at which cluster shapes are kept: `log:5` (a subset of `log:20`).
pub const SHAPE_SAMPLES: SampleSpec = SampleSpec::Log(5);

/// One replica's time series, by column.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Sample times, sweeps.
    pub t: Vec<f64>,
    /// Every column of `timeseries.csv` but `t`.
    pub columns: BTreeMap<Column, Vec<f64>>,
}

impl Series {
    fn of_samples(samples: &[Sample]) -> Series {
        Series {
            t: samples.iter().map(|s| s.t as f64).collect(),
            columns: Column::ALL
                .iter()
                .map(|&c| (c, samples.iter().map(|s| s.value(c)).collect()))
                .collect(),
        }
    }

    fn read(path: &Path) -> Result<Series, super::PaperError> {
        let table = Table::read(path)?;
        let t = table.column("t")?.to_vec();
        let columns = Column::ALL
            .iter()
            .map(|&c| Ok((c, table.column(c.name())?.to_vec())))
            .collect::<Result<_, crate::io::table::TableError>>()?;
        Ok(Series { t, columns })
    }

    /// The column `c`.
    pub fn get(&self, c: Column) -> &[f64] {
        &self.columns[&c]
    }

    /// The value of `c` at the last sample at or before `t` (NaN before the
    /// first).
    pub fn at(&self, c: Column, t: f64) -> f64 {
        let i = self.t.partition_point(|&x| x <= t);
        if i == 0 { f64::NAN } else { self.get(c)[i - 1] }
    }
}

/// The clusters of one time, pooled over replicas: `(n, Rg)`.
pub type Shapes = Vec<(usize, f64)>;

/// What `timing.json` holds.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Timing {
    /// Wall-clock seconds of the run that made the ensemble.
    pub wall_seconds: f64,
    /// Worker threads it used.
    pub threads: usize,
}

/// An ensemble of the plan, in memory.
#[derive(Debug, Clone)]
pub struct Ensemble {
    /// What it is.
    pub spec: EnsembleSpec,
    /// Its folder.
    pub dir: PathBuf,
    /// Every replica's series, in replica order.
    pub replicas: Vec<Series>,
    /// Pooled cluster shapes at the times of [`SHAPE_SAMPLES`].
    pub shapes: Vec<(u64, Shapes)>,
    /// Replica 0's cells at the snapshot times.
    pub snapshots: Vec<(u64, Vec<SnapshotCell>)>,
    /// How long it took.
    pub timing: Timing,
    /// The git commit of the binary that made it, when known.
    pub made_by: Option<String>,
    /// Whether it was read from its folder rather than run now.
    pub reused: bool,
}

/// Keeps `(n, Rg)` of the clusters with n >= n_min and a finite Rg.
#[derive(Default)]
struct ShapeRecord(Vec<(u64, Shapes)>);

impl Observer for ShapeRecord {
    fn observe(&mut self, t: u64, state: &State) -> io::Result<()> {
        let n_min = state.params.n_min;
        let mut shapes = Vec::new();
        for_each_cluster(state, |m| {
            if m.shape.n >= n_min && m.shape.rg.is_finite() && m.shape.rg > 0.0 {
                shapes.push((m.shape.n, m.shape.rg));
            }
        });
        self.0.push((t, shapes));
        Ok(())
    }
}

/// Keeps the cells of the lattice.
#[derive(Default)]
struct SnapshotRecord(Vec<(u64, Vec<SnapshotCell>)>);

impl Observer for SnapshotRecord {
    fn observe(&mut self, t: u64, state: &State) -> io::Result<()> {
        self.0.push((t, snapshot_cells(state)));
        Ok(())
    }
}

/// What one replica gives.
struct ReplicaOut {
    samples: Vec<Sample>,
    shapes: Vec<(u64, Shapes)>,
    snapshots: Vec<(u64, Vec<SnapshotCell>)>,
}

fn info_of(spec: &EnsembleSpec) -> EnsembleInfo {
    EnsembleInfo {
        version: crate::VERSION.to_string(),
        git_commit: crate::git_commit().map(str::to_string),
        engine: spec.engine,
        params: spec.params.clone(),
        seed: spec.params.seed,
        first_replica: 0,
        replicas: spec.replicas,
        samples: SAMPLES.to_string(),
        status: Status::Finished,
    }
}

/// Whether `dir/ensemble.json` says the ensemble of `spec` is finished.
pub fn is_finished(dir: &Path, spec: &EnsembleSpec) -> bool {
    let Ok(text) = std::fs::read_to_string(dir.join("ensemble.json")) else {
        return false;
    };
    let Ok(info) = serde_json::from_str::<EnsembleInfo>(&text) else {
        return false;
    };
    info.status == Status::Finished
        && info.engine == spec.engine
        && info.params == spec.params
        && info.replicas == spec.replicas
        && info.samples == SAMPLES.to_string()
}

fn snapshot_csv(dir: &Path, t: u64) -> PathBuf {
    dir.join(format!("snapshot-{t}.csv"))
}

impl Ensemble {
    /// The ensemble of `spec` in `dir`: read when finished there, else run
    /// (replicas in parallel on `threads` threads, 0 = one per core,
    /// `progress` called with the sweeps advanced) and written.
    pub fn obtain(
        spec: &EnsembleSpec,
        dir: &Path,
        threads: usize,
        progress: Option<&(dyn Fn(f64) + Sync)>,
    ) -> Result<Ensemble, super::PaperError> {
        if is_finished(dir, spec) {
            return Ensemble::read(spec, dir);
        }
        let started = Instant::now();
        let out = Ensemble::run(spec, threads, progress)?;
        let timing = Timing {
            wall_seconds: started.elapsed().as_secs_f64(),
            threads: if threads == 0 {
                rayon::current_num_threads()
            } else {
                threads
            },
        };
        Ensemble::write(spec, dir, &out, timing)?;
        let replicas = out.iter().map(|r| Series::of_samples(&r.samples)).collect();
        Ok(Ensemble {
            spec: spec.clone(),
            dir: dir.to_path_buf(),
            replicas,
            shapes: pool(out.iter().map(|r| r.shapes.as_slice())),
            snapshots: out
                .into_iter()
                .next()
                .map(|r| r.snapshots)
                .unwrap_or_default(),
            timing,
            made_by: crate::git_commit().map(str::to_owned),
            reused: false,
        })
    }

    fn run(
        spec: &EnsembleSpec,
        threads: usize,
        progress: Option<&(dyn Fn(f64) + Sync)>,
    ) -> Result<Vec<ReplicaOut>, super::PaperError> {
        let samples = spec.times();
        let shape_times = SHAPE_SAMPLES.times(spec.params.t_max);
        let times = stop_times(&samples, &spec.snapshots);
        let report = |dt: f64| {
            if let Some(p) = progress {
                p(dt);
            }
        };
        par_replicas(0..spec.replicas, threads, |k| {
            let mut sim = Simulation::replica(&spec.params, spec.engine, k)?;
            let mut collect = AtTimes::new(samples.clone(), Collect::default());
            let mut shapes = AtTimes::new(shape_times.clone(), ShapeRecord::default());
            let snapshot_times = if k == 0 {
                spec.snapshots.clone()
            } else {
                Vec::new()
            };
            let mut snapshots = AtTimes::new(snapshot_times, SnapshotRecord::default());
            run_replica(
                &mut sim,
                &times,
                &mut [&mut collect, &mut shapes, &mut snapshots],
                Some(&report),
            )?;
            Ok(ReplicaOut {
                samples: collect.into_inner().0,
                shapes: shapes.into_inner().0,
                snapshots: snapshots.into_inner().0,
            })
        })
        .into_iter()
        .collect()
    }

    fn write(
        spec: &EnsembleSpec,
        dir: &Path,
        out: &[ReplicaOut],
        timing: Timing,
    ) -> Result<(), super::PaperError> {
        let io_err = |path: &Path| {
            let path = path.to_path_buf();
            move |error| super::PaperError::Write { path, error }
        };
        std::fs::create_dir_all(dir).map_err(io_err(dir))?;
        // A half-written folder of an earlier try is not finished.
        let json = dir.join("ensemble.json");
        if json.exists() {
            std::fs::remove_file(&json).map_err(io_err(&json))?;
        }
        for (k, r) in out.iter().enumerate() {
            let rdir = replica_dir(dir, k as u64);
            std::fs::create_dir_all(&rdir).map_err(io_err(&rdir))?;
            let path = rdir.join("timeseries.csv");
            let mut series = CsvSeries::create(&path).map_err(io_err(&path))?;
            for s in &r.samples {
                series.write(s).map_err(io_err(&path))?;
            }
        }
        let samples: Vec<Vec<Sample>> = out.iter().map(|r| r.samples.clone()).collect();
        let path = dir.join("ensemble.csv");
        write_ensemble_csv(&path, &samples).map_err(io_err(&path))?;
        let path = dir.join("shapes.csv");
        let rows = out.iter().enumerate().flat_map(|(k, r)| {
            r.shapes
                .iter()
                .flat_map(move |(t, shapes)| shapes.iter().map(move |&(n, rg)| (*t, k, n, Num(rg))))
        });
        write_csv(&path, ["t", "replica", "size", "radius_gyration"], rows)
            .map_err(io_err(&path))?;
        if let Some(first) = out.first() {
            for (t, cells) in &first.snapshots {
                let path = snapshot_csv(dir, *t);
                let rows = cells
                    .iter()
                    .map(|c| (c.x, c.y, c.cluster, u8::from(c.mobile)));
                write_csv(&path, ["x", "y", "cluster", "mobile"], rows).map_err(io_err(&path))?;
            }
        }
        let path = dir.join("timing.json");
        let text = serde_json::to_vec_pretty(&timing).expect("timing serialises");
        crate::io::files::write_atomic(&path, &text).map_err(io_err(&path))?;
        write_ensemble_info(dir, &info_of(spec)).map_err(io_err(&json))?;
        Ok(())
    }

    fn read(spec: &EnsembleSpec, dir: &Path) -> Result<Ensemble, super::PaperError> {
        let replicas = (0..spec.replicas)
            .map(|k| Series::read(&replica_dir(dir, k).join("timeseries.csv")))
            .collect::<Result<Vec<_>, _>>()?;
        let table = Table::read(&dir.join("shapes.csv"))?;
        let (t, n, rg) = (
            table.column("t")?,
            table.column("size")?,
            table.column("radius_gyration")?,
        );
        let mut shapes: Vec<(u64, Shapes)> = SHAPE_SAMPLES
            .times(spec.params.t_max)
            .into_iter()
            .map(|t| (t, Vec::new()))
            .collect();
        for i in 0..table.rows() {
            let at = shapes.partition_point(|(s, _)| (*s as f64) < t[i]);
            if let Some((s, v)) = shapes.get_mut(at)
                && *s as f64 == t[i]
            {
                v.push((n[i] as usize, rg[i]));
            }
        }
        let snapshots = spec
            .snapshots
            .iter()
            .map(|&t| {
                let table = Table::read(&snapshot_csv(dir, t))?;
                let col = |name| table.column(name);
                let (x, y, c, m) = (col("x")?, col("y")?, col("cluster")?, col("mobile")?);
                let cells = (0..table.rows())
                    .map(|i| SnapshotCell {
                        x: x[i] as u32,
                        y: y[i] as u32,
                        cluster: c[i] as u32,
                        mobile: m[i] != 0.0,
                    })
                    .collect();
                Ok((t, cells))
            })
            .collect::<Result<_, super::PaperError>>()?;
        let timing = std::fs::read_to_string(dir.join("timing.json"))
            .ok()
            .and_then(|t| serde_json::from_str(&t).ok())
            .unwrap_or(Timing {
                wall_seconds: f64::NAN,
                threads: 0,
            });
        let made_by = std::fs::read_to_string(dir.join("ensemble.json"))
            .ok()
            .and_then(|t| serde_json::from_str::<EnsembleInfo>(&t).ok())
            .and_then(|i| i.git_commit);
        Ok(Ensemble {
            spec: spec.clone(),
            dir: dir.to_path_buf(),
            replicas,
            shapes,
            snapshots,
            timing,
            made_by,
            reused: true,
        })
    }

    /// The sample times (those of replica 0; every replica shares them).
    pub fn t(&self) -> &[f64] {
        &self.replicas[0].t
    }

    /// `c` of every replica at the last sample at or before `t`.
    pub fn at(&self, c: Column, t: f64) -> Vec<f64> {
        self.replicas.iter().map(|r| r.at(c, t)).collect()
    }

    /// `c` of every replica at the last sample.
    pub fn last(&self, c: Column) -> Vec<f64> {
        self.at(c, f64::INFINITY)
    }

    /// The moments over replicas of `c` at every sample time.
    pub fn moments(&self, c: Column) -> Vec<Moments> {
        (0..self.t().len())
            .map(|i| Moments::of(self.replicas.iter().map(|r| r.get(c)[i])))
            .collect()
    }

    /// The cells of replica 0 at snapshot time `t`.
    pub fn snapshot(&self, t: u64) -> Option<&[SnapshotCell]> {
        self.snapshots
            .iter()
            .find(|(s, _)| *s == t)
            .map(|(_, c)| c.as_slice())
    }
}

/// The shapes of every replica pooled by time.
fn pool<'a>(replicas: impl Iterator<Item = &'a [(u64, Shapes)]>) -> Vec<(u64, Shapes)> {
    let mut pooled: Vec<(u64, Shapes)> = Vec::new();
    for r in replicas {
        for (t, shapes) in r {
            match pooled.iter_mut().find(|(s, _)| s == t) {
                Some((_, v)) => v.extend_from_slice(shapes),
                None => pooled.push((*t, shapes.clone())),
            }
        }
    }
    pooled
}
