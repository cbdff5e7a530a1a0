//! The files cellagg writes into an output folder, so that a folder never
//! mixes two runs: a fresh run refuses a folder that holds anything
//! ([`check_empty`]) unless asked to replace it ([`remove_outputs`], the
//! `--force` of `run` and `resume`, which removes exactly the files of
//! [`is_output`] and nothing else); an in-place resume removes the records
//! of times after its checkpoint ([`remove_records_after`]), which it
//! writes again; and `fit`/`plot` refuse inputs older than the data they
//! describe ([`check_fit_inputs`], [`check_plot_inputs`]).
//!
//! What cellagg writes (names relative to the folder):
//! - `run`/`resume`: `run.json`, `timeseries.csv`, `sizes.csv`,
//!   `checkpoint.ckpt`, `checkpoint-<t>.ckpt`, `snapshot-<t>.png`,
//!   `clusters-<t>.csv` (`t` a whole number of sweeps, or a decimal time for
//!   `cellagg snapshot` of an interrupted run's checkpoint);
//! - `ensemble`: `ensemble.csv`, `ensemble.json`, `sizes.csv` and the
//!   replica folders `replicas/replica-<k>/` holding files of the first list;
//! - `fit`: `fit.json`, `theory.csv`; `plot`: `figures/<name>.png` and
//!   `.svg` for the names of [`FIGURES`];
//! - always: the lock file [`LOCK_FILE`] and the temporary files of atomic
//!   writes (`.tmp` and six characters) that a killed process leaves.
//!
//! Freshness is judged by modification times: a derived file is stale when
//! a file it is made from was modified after it. Every operation costs one
//! directory listing (two levels deep for [`remove_outputs`]) or a few
//! `stat` calls.

use crate::io::lock::LOCK_FILE;
use std::io;
use std::path::{Path, PathBuf};
use std::time::SystemTime;

/// Stems of the figures `cellagg plot` writes (as `.png` and `.svg`).
pub const FIGURES: [&str; 4] = ["clusters", "area", "compactness", "fractal_dimension"];

/// Files of a folder that cellagg may have written at top level, by exact
/// name.
const NAMES: [&str; 9] = [
    "run.json",
    "timeseries.csv",
    "sizes.csv",
    "checkpoint.ckpt",
    "ensemble.csv",
    "ensemble.json",
    "fit.json",
    "theory.csv",
    LOCK_FILE,
];

/// Records named by a time: `(prefix, extension)` of `<prefix>-<t>.<ext>`.
const TIMED: [(&str, &str); 3] = [
    ("checkpoint", "ckpt"),
    ("snapshot", "png"),
    ("clusters", "csv"),
];

/// Why an output folder cannot be used as asked.
#[derive(Debug, thiserror::Error)]
pub enum FolderError {
    /// A fresh run was pointed at a folder that holds files.
    #[error(
        "{} is not empty (it holds {listing}): a run starts in an empty or new folder; \
         choose another --out, or pass --force to remove the files cellagg wrote there",
        dir.display()
    )]
    NotEmpty {
        /// The folder.
        dir: PathBuf,
        /// A few of its entries, comma-separated.
        listing: String,
    },
    /// A file or folder could not be listed, read or removed.
    #[error("{}: {error}", path.display())]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The OS error (its text is part of the message).
        error: io::Error,
    },
}

/// An input of `fit` or `plot` that is older than the data it describes.
#[derive(Debug, thiserror::Error)]
pub enum StaleInput {
    /// A file made from `source` (a fit from its data) predates it.
    #[error(
        "{} is older than {}, the data it was made from: it describes an earlier run; \
         run `cellagg fit` on the folder again (or remove the file)",
        derived.display(),
        data.display()
    )]
    OlderThanData {
        /// The derived file (`fit.json`, `theory.csv`).
        derived: PathBuf,
        /// The newer data file.
        data: PathBuf,
    },
    /// The folder holds the data of two runs, and the one that would be
    /// read is the older.
    #[error(
        "{} is older than {} in the same folder: the folder holds files of two runs, and the \
         one that would be read is stale; move one of them away",
        older.display(),
        newer.display()
    )]
    MixedRuns {
        /// The file that would be read.
        older: PathBuf,
        /// The newer data file beside it.
        newer: PathBuf,
    },
    /// A modification time could not be read.
    #[error("{}: {error}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        error: io::Error,
    },
}

fn io_error(path: &Path) -> impl FnOnce(io::Error) -> FolderError + '_ {
    move |error| FolderError::Io {
        path: path.to_path_buf(),
        error,
    }
}

/// The time of a record name `<prefix>-<t>.<ext>` of [`TIMED`]: a whole
/// number, or a decimal one (`cellagg snapshot`).
fn record_time(name: &str) -> Option<f64> {
    TIMED.iter().find_map(|(prefix, ext)| {
        let t = name
            .strip_prefix(prefix)?
            .strip_prefix('-')?
            .strip_suffix(ext)?
            .strip_suffix('.')?;
        let (whole, fraction) = t.split_once('.').unwrap_or((t, "0"));
        let digits = |s: &str| !s.is_empty() && s.bytes().all(|b| b.is_ascii_digit());
        (digits(whole) && digits(fraction))
            .then(|| t.parse().ok())
            .flatten()
    })
}

/// A temporary file of [`crate::io::files::write_atomic`] (tempfile's
/// `.tmp` and six random characters).
fn is_temporary(name: &str) -> bool {
    name.strip_prefix(".tmp")
        .is_some_and(|rest| rest.len() == 6 && rest.bytes().all(|b| b.is_ascii_alphanumeric()))
}

/// A file name cellagg writes in a run's folder (or a replica's).
fn is_run_file(name: &str) -> bool {
    NAMES.contains(&name) || record_time(name).is_some() || is_temporary(name)
}

/// Whether `rel` (a path relative to an output folder) is a file cellagg
/// writes there (the list of the module docs).
pub fn is_output(rel: &Path) -> bool {
    let parts: Vec<&str> = rel.iter().filter_map(|p| p.to_str()).collect();
    if parts.len() != rel.iter().count() {
        return false;
    }
    match parts.as_slice() {
        [name] => is_run_file(name),
        ["figures", name] => name
            .rsplit_once('.')
            .is_some_and(|(stem, ext)| FIGURES.contains(&stem) && (ext == "png" || ext == "svg")),
        ["replicas", replica, name] => is_replica_dir(replica) && is_run_file(name),
        _ => false,
    }
}

/// `replica-<k>`, the folder of one replica of an ensemble.
fn is_replica_dir(name: &str) -> bool {
    name.strip_prefix("replica-")
        .is_some_and(|k| !k.is_empty() && k.bytes().all(|b| b.is_ascii_digit()))
}

/// The entries of `dir` (names), sorted.
fn names(dir: &Path) -> Result<Vec<String>, FolderError> {
    let mut v = Vec::new();
    for entry in std::fs::read_dir(dir).map_err(io_error(dir))? {
        let entry = entry.map_err(io_error(dir))?;
        v.push(entry.file_name().to_string_lossy().into_owned());
    }
    v.sort();
    Ok(v)
}

/// Refuses a folder that holds anything but the lock file: a fresh run
/// starts in an empty folder ([`FolderError::NotEmpty`] lists a few
/// entries).
pub fn check_empty(dir: &Path) -> Result<(), FolderError> {
    let held: Vec<String> = names(dir)?.into_iter().filter(|n| n != LOCK_FILE).collect();
    if held.is_empty() {
        return Ok(());
    }
    const SHOWN: usize = 4;
    let mut listing = held[..held.len().min(SHOWN)].join(", ");
    if held.len() > SHOWN {
        listing.push_str(&format!(" and {} more", held.len() - SHOWN));
    }
    Err(FolderError::NotEmpty {
        dir: dir.to_path_buf(),
        listing,
    })
}

/// Removes from `dir` every file cellagg writes ([`is_output`]; the lock
/// file stays), and the `figures/`, `replicas/replica-<k>/` and `replicas/`
/// folders that this leaves empty. Other files stay where they are.
/// Returns the paths removed.
pub fn remove_outputs(dir: &Path) -> Result<Vec<PathBuf>, FolderError> {
    let mut removed = Vec::new();
    let mut remove = |path: PathBuf| -> Result<(), FolderError> {
        std::fs::remove_file(&path).map_err(io_error(&path))?;
        removed.push(path);
        Ok(())
    };
    for name in names(dir)? {
        let path = dir.join(&name);
        if name == LOCK_FILE {
            continue;
        }
        if is_output(Path::new(&name)) {
            remove(path)?;
        } else if name == "figures" && path.is_dir() {
            for fig in names(&path)? {
                if is_output(&Path::new("figures").join(&fig)) {
                    remove(path.join(fig))?;
                }
            }
            remove_if_empty(&path)?;
        } else if name == "replicas" && path.is_dir() {
            for replica in names(&path)?
                .into_iter()
                .filter(|r| is_replica_dir(r) && path.join(r).is_dir())
            {
                let folder = path.join(&replica);
                for file in names(&folder)? {
                    if is_output(&Path::new("replicas").join(&replica).join(&file)) {
                        remove(folder.join(file))?;
                    }
                }
                remove_if_empty(&folder)?;
            }
            remove_if_empty(&path)?;
        }
    }
    Ok(removed)
}

fn remove_if_empty(dir: &Path) -> Result<(), FolderError> {
    if names(dir)?.is_empty() {
        std::fs::remove_dir(dir).map_err(io_error(dir))?;
    }
    Ok(())
}

/// Removes the records of `dir` (`checkpoint-<t>.ckpt`, `snapshot-<t>.png`,
/// `clusters-<t>.csv`) whose time t lies after `time`: a resume at `time`
/// in place writes its own. Returns the paths removed.
pub fn remove_records_after(dir: &Path, time: f64) -> Result<Vec<PathBuf>, FolderError> {
    let mut removed = Vec::new();
    for name in names(dir)? {
        if record_time(&name).is_some_and(|t| t > time) {
            let path = dir.join(name);
            std::fs::remove_file(&path).map_err(io_error(&path))?;
            removed.push(path);
        }
    }
    Ok(removed)
}

/// The modification time of `path`, `None` when it does not exist.
fn modified(path: &Path) -> Result<Option<SystemTime>, StaleInput> {
    match std::fs::metadata(path) {
        Ok(m) => m.modified().map(Some),
        Err(e) if e.kind() == io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(e),
    }
    .map_err(|error| StaleInput::Io {
        path: path.to_path_buf(),
        error,
    })
}

/// The data file `fit` reads in `dir` (`ensemble.csv` when present, else
/// `timeseries.csv`) and its modification time, after checking that the
/// folder does not hold the newer data of another run beside it.
fn data(dir: &Path) -> Result<Option<(PathBuf, SystemTime)>, StaleInput> {
    let ensemble = dir.join("ensemble.csv");
    let series = dir.join("timeseries.csv");
    match (modified(&ensemble)?, modified(&series)?) {
        (Some(e), Some(s)) if s > e => Err(StaleInput::MixedRuns {
            older: ensemble,
            newer: series,
        }),
        (Some(e), _) => Ok(Some((ensemble, e))),
        (None, Some(s)) => Ok(Some((series, s))),
        (None, None) => Ok(None),
    }
}

/// The check `cellagg fit DIR` makes before reading: the data file it reads
/// (`ensemble.csv`, preferred, or `timeseries.csv`) must not be older than
/// the other one beside it (a run written later into an ensemble's
/// folder). A folder without data passes (the fit itself reports that).
pub fn check_fit_inputs(dir: &Path) -> Result<(), StaleInput> {
    data(dir).map(|_| ())
}

/// The check `cellagg plot DIR` makes before reading: that of
/// [`check_fit_inputs`], and `fit.json` and `theory.csv`, when present, must
/// not be older than the data file they were fitted on (a run or resume
/// that rewrote the series after `cellagg fit`).
pub fn check_plot_inputs(dir: &Path) -> Result<(), StaleInput> {
    let Some((data, data_time)) = data(dir)? else {
        return Ok(());
    };
    for name in ["fit.json", "theory.csv"] {
        let derived = dir.join(name);
        if modified(&derived)?.is_some_and(|t| t < data_time) {
            return Err(StaleInput::OlderThanData { derived, data });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::fs::{File, FileTimes};
    use std::time::Duration;

    fn touch(path: &Path, seconds: u64) {
        if let Some(p) = path.parent() {
            std::fs::create_dir_all(p).unwrap();
        }
        let f = File::create(path).unwrap();
        let t = SystemTime::UNIX_EPOCH + Duration::from_secs(1_000_000 + seconds);
        f.set_times(FileTimes::new().set_modified(t)).unwrap();
    }

    #[test]
    fn outputs_are_recognised_by_name_and_place() {
        for name in [
            "run.json",
            "checkpoint-40.ckpt",
            "snapshot-12.5.png",
            "clusters-0.csv",
            ".tmpAb12Cd",
            ".cellagg.lock",
            "figures/area.svg",
            "replicas/replica-0003/timeseries.csv",
        ] {
            assert!(is_output(Path::new(name)), "{name}");
        }
        for name in [
            "notes.txt",
            "checkpoint-.ckpt",
            "checkpoint-1e3.ckpt",
            "snapshot-4.png.bak",
            "figures/mine.png",
            "replicas/replica-x/timeseries.csv",
            "sub/run.json",
            "timeseries.csv.orig",
        ] {
            assert!(!is_output(Path::new(name)), "{name}");
        }
    }

    #[test]
    fn a_used_folder_is_refused_and_force_removes_only_cellagg_files() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        check_empty(d).unwrap();
        touch(&d.join(LOCK_FILE), 0);
        check_empty(d).unwrap();
        for name in [
            "run.json",
            "timeseries.csv",
            "checkpoint-10.ckpt",
            "fit.json",
            "theory.csv",
            "figures/area.png",
            "replicas/replica-0007/sizes.csv",
            "mine.txt",
            "figures/mine.png",
        ] {
            touch(&d.join(name), 0);
        }
        let e = check_empty(d).unwrap_err().to_string();
        assert!(e.contains("is not empty") && e.contains("--force"), "{e}");
        assert!(
            e.contains("checkpoint-10.ckpt") && e.contains("more"),
            "{e}"
        );
        let removed = remove_outputs(d).unwrap();
        assert_eq!(removed.len(), 7, "{removed:?}");
        let mut left = names(d).unwrap();
        left.sort();
        assert_eq!(left, [LOCK_FILE, "figures", "mine.txt"]);
        assert_eq!(names(&d.join("figures")).unwrap(), ["mine.png"]);
        assert!(!d.join("replicas").exists());
    }

    #[test]
    fn records_after_a_time_are_removed() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        for name in [
            "checkpoint-10.ckpt",
            "checkpoint-30.ckpt",
            "snapshot-20.png",
            "clusters-20.5.csv",
            "checkpoint.ckpt",
        ] {
            touch(&d.join(name), 0);
        }
        let removed = remove_records_after(d, 20.0).unwrap();
        assert_eq!(removed.len(), 2, "{removed:?}");
        assert_eq!(
            names(d).unwrap(),
            ["checkpoint-10.ckpt", "checkpoint.ckpt", "snapshot-20.png"]
        );
    }

    #[test]
    fn stale_fits_and_mixed_runs_are_refused() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        check_plot_inputs(d).unwrap();
        touch(&d.join("timeseries.csv"), 10);
        touch(&d.join("theory.csv"), 20);
        touch(&d.join("fit.json"), 20);
        check_fit_inputs(d).unwrap();
        check_plot_inputs(d).unwrap();
        // The series rewritten after the fit.
        touch(&d.join("timeseries.csv"), 30);
        check_fit_inputs(d).unwrap();
        let e = check_plot_inputs(d).unwrap_err();
        assert!(matches!(e, StaleInput::OlderThanData { .. }), "{e}");
        assert!(e.to_string().contains("fit.json is older than"), "{e}");
        // An ensemble's table beside a newer run's series.
        touch(&d.join("ensemble.csv"), 25);
        let e = check_fit_inputs(d).unwrap_err();
        assert!(matches!(e, StaleInput::MixedRuns { .. }), "{e}");
        assert!(check_plot_inputs(d).is_err());
        // The ensemble newer than the series: the fit reads it.
        touch(&d.join("ensemble.csv"), 40);
        check_fit_inputs(d).unwrap();
        touch(&d.join("theory.csv"), 50);
        touch(&d.join("fit.json"), 50);
        check_plot_inputs(d).unwrap();
    }
}
