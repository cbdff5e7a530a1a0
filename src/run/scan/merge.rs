//! `cellagg scan DIR --merge`: one long, tidy table of the whole scan,
//! `scan.csv`, and `scan.json` (the spec, the commit, every task's
//! provenance).
//!
//! `scan.csv` has one row per (grid point, sample time), points in grid
//! order, times increasing. Its columns: one per axis, named as the
//! parameter, in spec order, with the point's value (integers and words as
//! written, other numbers in Rust's shortest round-trip form without an
//! exponent); then `t` (sweeps); then, for every column c of
//! `timeseries.csv` but `t` ([`Column::ALL`], in file order), `c_mean`,
//! `c_se` and `c_n`: mean, standard error and number of the point's
//! replicas with a finite value (undefined values skipped, as in
//! `ensemble.csv`; `NaN` where fewer than one, resp. two, are finite). The
//! statistics are computed from every replica's `timeseries.csv` in
//! replica order, whatever task or process ran it, so the file is
//! byte-identical however the tasks were run.
//!
//! The merge refuses a scan any of whose tasks is missing, unfinished or
//! was run with other settings, and names each of them; tasks run by
//! different builds are merged with a warning in `scan.json`.
//!
//! Cost: reads every replica's `timeseries.csv` once; O(replicas x samples).

use super::spec::{Scan, cell};
use super::tasks::{TaskInfo, open, read_task_info};
use super::{ScanError, at, task_folder};
use crate::io::files::write_atomic;
use crate::io::table::{Num, csv_text};
use crate::observe::series::Column;
use crate::run::ensemble::{Moments, ensemble_moments};
use crate::run::replicas::{BlockState, block_state, read_ensemble_info, read_replica_series};
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::Path;

/// The header of `scan.csv` for axes named `axes`.
pub fn header(axes: &[&str]) -> Vec<String> {
    let mut header: Vec<String> = axes.iter().map(|a| a.to_string()).collect();
    header.push("t".into());
    for column in Column::ALL {
        for stat in ["mean", "se", "n"] {
            header.push(format!("{column}_{stat}"));
        }
    }
    header
}

/// One row of `scan.csv`.
struct Row<'a> {
    values: &'a [String],
    t: u64,
    stats: &'a [(Column, Moments)],
}

impl Serialize for Row<'_> {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeSeq;
        let mut seq = serializer.serialize_seq(None)?;
        for v in self.values {
            seq.serialize_element(v)?;
        }
        seq.serialize_element(&self.t)?;
        for (_, m) in self.stats {
            seq.serialize_element(&Num(m.mean))?;
            seq.serialize_element(&Num(m.se))?;
            seq.serialize_element(&m.n)?;
        }
        seq.end()
    }
}

/// The spec as `scan.json` records it.
#[derive(Serialize)]
struct SpecRecord<'a> {
    engine: crate::engine::EngineKind,
    seed: u64,
    samples: String,
    replicas: u64,
    replicas_per_task: u64,
    params: &'a toml::Table,
    axes: Vec<AxisRecord<'a>>,
}

/// One axis in `scan.json`.
#[derive(Serialize)]
struct AxisRecord<'a> {
    name: &'a str,
    values: &'a [toml::Value],
}

/// One task in `scan.json`: its `task.json` (its runs), where it is and
/// the build that ran it.
#[derive(Serialize)]
struct TaskRecord {
    #[serde(flatten)]
    info: TaskInfo,
    folder: String,
    version: String,
    git_commit: Option<String>,
}

/// Contents of `scan.json`.
#[derive(Serialize)]
struct ScanRecord<'a> {
    version: &'a str,
    git_commit: Option<&'a str>,
    spec: SpecRecord<'a>,
    spec_text: &'a str,
    points: usize,
    rows: usize,
    tasks: Vec<TaskRecord>,
    warnings: Vec<String>,
}

/// What [`merge`] wrote.
#[derive(Debug)]
pub struct Merged {
    /// Grid points.
    pub points: usize,
    /// Rows of `scan.csv`.
    pub rows: usize,
    /// Warnings (also in `scan.json`).
    pub warnings: Vec<String>,
}

/// Merges the scan in folder `dir` into `dir/scan.csv` and `dir/scan.json`
/// (see the module docs).
pub fn merge(dir: &Path) -> Result<Merged, ScanError> {
    let (scan, text) = open(dir)?;
    let mut problems = Vec::new();
    let mut records = Vec::with_capacity(scan.task_count());
    for task in scan.tasks() {
        let folder = dir.join(task_folder(task.index));
        let name = format!(
            "  {} ({}; replicas {}..{})",
            task_folder(task.index).display(),
            scan.label(task.point),
            task.replicas.start,
            task.replicas.end
        );
        let block = scan.block(&task);
        let state = if folder.is_dir() {
            block_state(&block, &folder)?
        } else {
            BlockState::Missing
        };
        match state {
            BlockState::Missing => problems.push(format!("{name}: not run")),
            BlockState::Other(differences) => problems.push(format!(
                "{name}: run with other settings: {}",
                differences.join(", ")
            )),
            BlockState::Unfinished(n) => problems.push(format!(
                "{name}: unfinished, {n} of {} replicas finished",
                block.replicas.end - block.replicas.start
            )),
            BlockState::Complete => {
                let info = read_ensemble_info(&folder)?.expect("a complete block has its info");
                let runs = read_task_info(&folder)?.map_or_else(Vec::new, |t| t.runs);
                records.push(TaskRecord {
                    info: TaskInfo {
                        runs,
                        ..TaskInfo::new(&scan, &task)
                    },
                    folder: task_folder(task.index).display().to_string(),
                    version: info.version,
                    git_commit: info.git_commit,
                });
            }
        }
    }
    if !problems.is_empty() {
        return Err(ScanError::Incomplete {
            dir: dir.to_path_buf(),
            tasks: scan.task_count(),
            problems,
        });
    }
    let warnings = build_warnings(&records);
    let axes: Vec<&str> = scan.axes.iter().map(|a| a.name.as_str()).collect();
    let mut csv = csv_text([header(&axes)]);
    let mut rows = 0;
    for p in 0..scan.points().len() {
        let times = scan.points()[p].params.t_max;
        let times = scan.samples.times(times);
        let mut samples = Vec::with_capacity(scan.replicas as usize);
        let blocks = scan.blocks_per_point() as usize;
        for task in (p * blocks..(p + 1) * blocks).map(|i| scan.task(i)) {
            let folder = dir.join(task_folder(task.index));
            for k in task.replicas.clone() {
                samples.push(read_replica_series(&folder, k, &times)?);
            }
        }
        let values: Vec<String> = scan.values(p).map(|(_, v)| cell(v)).collect();
        let stats = ensemble_moments(&samples);
        rows += stats.len();
        csv.push_str(&csv_text(stats.iter().map(|(t, stats)| Row {
            values: &values,
            t: *t,
            stats,
        })));
    }
    let path = dir.join("scan.csv");
    write_atomic(&path, csv.as_bytes()).map_err(at(&path))?;
    let record = ScanRecord {
        version: crate::VERSION,
        git_commit: crate::git_commit(),
        spec: spec_record(&scan),
        spec_text: &text,
        points: scan.points().len(),
        rows,
        tasks: records,
        warnings: warnings.clone(),
    };
    let path = dir.join("scan.json");
    let json = serde_json::to_vec_pretty(&record).expect("scan.json is plain JSON");
    write_atomic(&path, &json).map_err(at(&path))?;
    Ok(Merged {
        points: scan.points().len(),
        rows,
        warnings,
    })
}

fn spec_record(scan: &Scan) -> SpecRecord<'_> {
    SpecRecord {
        engine: scan.engine,
        seed: scan.seed,
        samples: scan.samples.to_string(),
        replicas: scan.replicas,
        replicas_per_task: scan.replicas_per_task,
        params: &scan.fixed,
        axes: scan
            .axes
            .iter()
            .map(|a| AxisRecord {
                name: &a.name,
                values: &a.values,
            })
            .collect(),
    }
}

/// A warning when the tasks were run by different builds.
fn build_warnings(records: &[TaskRecord]) -> Vec<String> {
    let mut builds: BTreeMap<(String, String), Vec<usize>> = BTreeMap::new();
    for r in records {
        let commit = r.git_commit.clone().unwrap_or_else(|| "unknown".into());
        builds
            .entry((r.version.clone(), commit))
            .or_default()
            .push(r.info.task);
    }
    if builds.len() < 2 {
        return Vec::new();
    }
    let list: Vec<String> = builds
        .iter()
        .map(|((version, commit), tasks)| format!("{version} ({commit}): tasks {}", ranges(tasks)))
        .collect();
    vec![format!(
        "the tasks were run by different builds of cellagg, whose trajectories may differ: {}",
        list.join("; ")
    )]
}

/// Sorted indices as `0-3, 7, 9-10`.
fn ranges(sorted: &[usize]) -> String {
    let mut out: Vec<String> = Vec::new();
    let mut i = 0;
    while i < sorted.len() {
        let mut j = i;
        while j + 1 < sorted.len() && sorted[j + 1] == sorted[j] + 1 {
            j += 1;
        }
        out.push(if i == j {
            sorted[i].to_string()
        } else {
            format!("{}-{}", sorted[i], sorted[j])
        });
        i = j + 1;
    }
    out.join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_header_is_axes_t_then_a_triple_per_column() {
        let h = header(&["n0", "beta"]);
        assert_eq!(&h[..5], ["n0", "beta", "t", "clusters_mean", "clusters_se"]);
        assert_eq!(h[5], "clusters_n");
        assert_eq!(h.len(), 3 + 3 * Column::ALL.len());
        assert_eq!(
            h.last().unwrap(),
            &format!("{}_n", Column::ALL.last().unwrap())
        );
        assert_eq!(ranges(&[0, 1, 2, 3, 7, 9, 10]), "0-3, 7, 9-10");
    }
}
