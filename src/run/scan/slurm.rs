//! `cellagg scan SPEC --out DIR --slurm`: the Slurm array script
//! `DIR/scan.sbatch`, one array task per scan task, submitted from `DIR`
//! (`cd DIR && sbatch scan.sbatch`).
//!
//! The script asks for `--array=0-(N-1)%M` (at most M tasks at once), one
//! log file per task (`logs/task-<i>.log`, appended to when a task runs
//! again), `--cpus-per-task` = the scan's `--threads`, and a time and
//! memory limit per task, given as flags or estimated by [`measure`]: every
//! grid point's first replica runs for a share of a few seconds, its speed
//! is extrapolated to t_max (the early, many-cluster phase is the slowest
//! per sweep, so this errs on the long side), and the slowest task gets
//! twice its estimate plus five minutes; memory is twice the measuring
//! process's peak resident size per thread, at least 256 MiB. The job
//! `exec`s the same binary with no task flag (the task is
//! `SLURM_ARRAY_TASK_ID`), so Slurm's SIGTERM at a time limit or
//! preemption checkpoints the running replicas, and resubmitting the task
//! continues them.
//!
//! Cost: the measurement (about `measure_seconds`); writing is O(tasks).

use super::spec::Scan;
use super::{ScanError, at};
use crate::engine::Simulation;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// What the script asks of Slurm, and how it is run.
#[derive(Clone, Debug)]
pub struct SlurmOptions {
    /// CPUs per task, and the threads each task runs on.
    pub cpus: usize,
    /// At most this many tasks at once (`%` of `--array`).
    pub throttle: usize,
    /// Time limit per task (Slurm's format), or `None` to measure.
    pub time: Option<String>,
    /// Memory per task (Slurm's format, e.g. `2G`), or `None` to measure.
    pub mem: Option<String>,
    /// Seconds the measurement may take in all.
    pub measure_seconds: f64,
    /// Extra `#SBATCH` options, one per line (e.g. `--partition=short`).
    pub extra: Vec<String>,
    /// The `cellagg` binary the tasks run (absolute).
    pub binary: PathBuf,
}

/// The speed of one grid point's replica.
#[derive(Clone, Debug, PartialEq)]
pub struct Measurement {
    /// The grid point.
    pub point: usize,
    /// Sweeps simulated.
    pub sweeps: f64,
    /// Wall-clock seconds they took.
    pub seconds: f64,
    /// The point's t_max.
    pub t_max: u64,
}

impl Measurement {
    /// Estimated wall-clock seconds of one whole replica.
    pub fn replica_seconds(&self) -> f64 {
        if self.sweeps >= self.t_max as f64 {
            self.seconds
        } else {
            self.seconds * self.t_max as f64 / self.sweeps.max(1e-9)
        }
    }
}

/// Runs the first replica of every grid point for about
/// `budget / points` seconds (at least one sweep, at most to t_max) and
/// returns their speeds.
pub fn measure(scan: &Scan, budget: f64) -> Result<Vec<Measurement>, ScanError> {
    let share = (budget / scan.points().len() as f64).max(0.02);
    let mut out = Vec::with_capacity(scan.points().len());
    for (p, point) in scan.points().iter().enumerate() {
        let params = &point.params;
        let first = p as u64 * scan.replicas;
        let started = Instant::now();
        let mut sim = Simulation::replica(params, scan.engine, first)
            .map_err(|e| ScanError::Spec(format!("point {p} ({}): {e}", scan.label(p))))?;
        let t_max = params.t_max as f64;
        let mut step = 1.0;
        while sim.time() < t_max {
            let before = Instant::now();
            sim.advance((sim.time().floor() + step).min(t_max));
            if before.elapsed().as_secs_f64() < 0.01 {
                step *= 2.0;
            }
            if started.elapsed().as_secs_f64() >= share {
                break;
            }
        }
        out.push(Measurement {
            point: p,
            sweeps: sim.time(),
            seconds: started.elapsed().as_secs_f64(),
            t_max: params.t_max,
        });
    }
    Ok(out)
}

/// This process's peak resident memory in bytes (Linux `VmHWM`).
pub fn peak_memory() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// Seconds as Slurm's `D-HH:MM:SS`.
pub fn slurm_time(seconds: u64) -> String {
    let (d, rest) = (seconds / 86_400, seconds % 86_400);
    format!(
        "{d}-{:02}:{:02}:{:02}",
        rest / 3600,
        rest % 3600 / 60,
        rest % 60
    )
}

/// Checks a `--time` value: Slurm's `M`, `M:S`, `H:M:S`, `D-H`, `D-H:M` or
/// `D-H:M:S`.
fn check_time(s: &str) -> Result<(), ScanError> {
    let numbers = |t: &str, most: usize| {
        let parts: Vec<&str> = t.split(':').collect();
        parts.len() <= most
            && parts
                .iter()
                .all(|p| !p.is_empty() && p.bytes().all(|b| b.is_ascii_digit()))
    };
    let ok = match s.split_once('-') {
        Some((days, rest)) => numbers(days, 1) && numbers(rest, 3),
        None => numbers(s, 3),
    };
    if ok {
        Ok(())
    } else {
        Err(ScanError::Request(format!(
            "--time {s:?}: expected Slurm's MM, HH:MM:SS or D-HH:MM:SS"
        )))
    }
}

/// Checks a `--mem` value: a whole number with an optional K, M, G or T.
fn check_mem(s: &str) -> Result<(), ScanError> {
    let digits = s.trim_end_matches(['K', 'M', 'G', 'T']);
    if !digits.is_empty()
        && s.len() - digits.len() <= 1
        && digits.bytes().all(|b| b.is_ascii_digit())
    {
        Ok(())
    } else {
        Err(ScanError::Request(format!(
            "--mem {s:?}: expected a size such as 512M or 2G"
        )))
    }
}

/// The time and memory per task, and how they were chosen (comment lines
/// of the script).
#[derive(Clone, Debug, PartialEq)]
pub struct Resources {
    /// `--time`.
    pub time: String,
    /// `--mem`.
    pub mem: String,
    /// How they were chosen, in words.
    pub how: Vec<String>,
}

/// The time and memory per task: the flags, or a measurement.
pub fn resources(scan: &Scan, opts: &SlurmOptions) -> Result<Resources, ScanError> {
    let mut how = Vec::new();
    let measured = if opts.time.is_none() || opts.mem.is_none() {
        Some(measure(scan, opts.measure_seconds)?)
    } else {
        None
    };
    let time = match (&opts.time, &measured) {
        (Some(t), _) => {
            check_time(t)?;
            how.push(format!("time {t}: given"));
            t.clone()
        }
        (None, Some(m)) => {
            let per_task = |p: usize, replicas: u64| {
                let rounds = replicas.div_ceil(opts.cpus as u64) as f64;
                rounds * m[p].replica_seconds()
            };
            let (worst, seconds) = scan
                .tasks()
                .map(|t| {
                    (
                        t.point,
                        per_task(t.point, t.replicas.end - t.replicas.start),
                    )
                })
                .fold((0, 0.0), |a, b| if b.1 > a.1 { b } else { a });
            let w = &m[worst];
            let limit = ((2.0 * seconds + 300.0) / 60.0).ceil() as u64 * 60;
            how.push(format!(
                "time {}: measured; the slowest point, {}, ran {} of {} sweeps in {:.2} s, so \
                 about {:.1} s per replica and {:.1} s per task ({} replicas on {} CPU{}); \
                 limit = 2 x that + 5 minutes",
                slurm_time(limit),
                scan.label(worst),
                w.sweeps,
                w.t_max,
                w.seconds,
                w.replica_seconds(),
                seconds,
                scan.replicas_per_task,
                opts.cpus,
                if opts.cpus == 1 { "" } else { "s" }
            ));
            slurm_time(limit)
        }
        (None, None) => unreachable!("measured when --time is missing"),
    };
    let mem = match &opts.mem {
        Some(m) => {
            check_mem(m)?;
            how.push(format!("memory {m}: given"));
            m.clone()
        }
        None => {
            let mib = 1u64 << 20;
            match peak_memory() {
                Some(peak) => {
                    let want = (2 * peak * opts.cpus as u64).max(256 * mib);
                    let mem = format!("{}M", want.div_ceil(64 * mib) * 64);
                    how.push(format!(
                        "memory {mem}: measured, 2 x the measuring process's peak of {} MiB \
                         per CPU, at least 256 MiB",
                        peak.div_ceil(mib)
                    ));
                    mem
                }
                None => {
                    how.push("memory 1G: not measured here (no /proc)".into());
                    "1G".into()
                }
            }
        }
    };
    Ok(Resources { time, mem, how })
}

/// `text` as `# ` comment lines of at most 78 characters (words longer
/// than a line stand alone).
fn comment(text: &str) -> String {
    let mut out = String::new();
    let mut line = String::from("#");
    for word in text.split_whitespace() {
        if line.len() > 1 && line.len() + 1 + word.len() > 78 {
            out.push_str(&line);
            out.push('\n');
            line = String::from("#");
        }
        line.push(' ');
        line.push_str(word);
    }
    out.push_str(&line);
    out.push('\n');
    out
}

/// `s` quoted for bash.
fn shell_quote(s: &str) -> String {
    format!("'{}'", s.replace('\'', r"'\''"))
}

/// The text of `scan.sbatch` for `scan`, whose folder is `dir`.
pub fn script(scan: &Scan, dir: &Path, opts: &SlurmOptions, res: &Resources) -> String {
    let n = scan.task_count();
    let dir = shell_quote(&dir.display().to_string());
    let mut s = String::from("#!/bin/bash\n");
    s += &comment(&format!(
        "A cellagg scan as a Slurm job array: {n} tasks ({} grid points x {} blocks of up \
         to {} replicas; tasks.csv lists them). Written by cellagg {}{}.",
        scan.points().len(),
        scan.blocks_per_point(),
        scan.replicas_per_task,
        crate::VERSION,
        crate::git_commit().map_or(String::new(), |c| format!(" ({c})"))
    ));
    s += "#\n# Submit it from the scan folder, and merge once every task has finished:\n";
    s += &format!("#   cd {dir} && sbatch scan.sbatch\n#   cellagg scan {dir} --merge\n#\n");
    s += &comment(
        "Array task i runs task i into tasks/task-<i>/. A finished task is skipped; an \
         interrupted one (time limit, preemption, scancel: SIGTERM) keeps its finished \
         replicas and checkpoints the others, and continues when submitted again, e.g. \
         `sbatch --array=3,7 scan.sbatch` for tasks 3 and 7.",
    );
    for h in &res.how {
        s += &comment(&format!("{h}."));
    }
    let mut options = vec![
        "--job-name=cellagg-scan".to_string(),
        format!("--array=0-{}%{}", n - 1, opts.throttle.clamp(1, n)),
        format!("--cpus-per-task={}", opts.cpus),
        format!("--time={}", res.time),
        format!("--mem={}", res.mem),
        "--output=logs/task-%a.log".to_string(),
        "--open-mode=append".to_string(),
    ];
    options.extend(opts.extra.iter().cloned());
    for o in options {
        s += &format!("#SBATCH {o}\n");
    }
    let binary = opts.binary.display().to_string();
    s += "set -euo pipefail\n";
    s += &format!(
        "CELLAGG=\"${{CELLAGG:-{}}}\"\n",
        binary.replace(['"', '$', '`', '\\'], "")
    );
    s += "# No task flag: the task is SLURM_ARRAY_TASK_ID.\n";
    s += "exec \"$CELLAGG\" scan . --threads \"${SLURM_CPUS_PER_TASK:-1}\"\n";
    s
}

/// What [`write_script`] wrote.
#[derive(Clone, Debug)]
pub struct Written {
    /// `DIR/scan.sbatch`.
    pub path: PathBuf,
    /// The time and memory per task.
    pub resources: Resources,
}

/// Writes `dir/scan.sbatch` (executable) and creates `dir/logs/`, for the
/// scan prepared in `dir`.
pub fn write_script(dir: &Path, scan: &Scan, opts: &SlurmOptions) -> Result<Written, ScanError> {
    let resources = resources(scan, opts)?;
    let dir = std::path::absolute(dir).map_err(at(dir))?;
    let text = script(scan, &dir, opts, &resources);
    let logs = dir.join("logs");
    std::fs::create_dir_all(&logs).map_err(at(&logs))?;
    let path = dir.join("scan.sbatch");
    crate::io::files::write_atomic(&path, text.as_bytes()).map_err(at(&path))?;
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let mode = std::fs::Permissions::from_mode(0o755);
        std::fs::set_permissions(&path, mode).map_err(at(&path))?;
    }
    Ok(Written { path, resources })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn times_and_sizes_in_slurm_formats() {
        assert_eq!(slurm_time(0), "0-00:00:00");
        assert_eq!(slurm_time(90_061), "1-01:01:01");
        for ok in ["30", "10:00", "1:00:00", "2-0", "2-12:30", "1-00:00:00"] {
            check_time(ok).unwrap();
        }
        for bad in ["", "1h", "1-", "1:2:3:4", "a-1"] {
            assert!(check_time(bad).is_err(), "{bad}");
        }
        for ok in ["512M", "2G", "1000"] {
            check_mem(ok).unwrap();
        }
        for bad in ["", "G", "2GB", "1.5G"] {
            assert!(check_mem(bad).is_err(), "{bad}");
        }
        assert_eq!(shell_quote("a'b"), r"'a'\''b'");
    }

    #[test]
    fn the_script_is_an_array_with_a_throttle_and_a_log_per_task() {
        let spec = "replicas = 4\nreplicas_per_task = 2\n[params]\nL = 20\nn0 = 30\nt_max = 50\n\
                    [axes]\nbeta = [0.01, 0.1]";
        let scan = Scan::parse("s.toml", spec).unwrap();
        let opts = SlurmOptions {
            cpus: 2,
            throttle: 3,
            time: None,
            mem: None,
            measure_seconds: 0.1,
            extra: vec!["--partition=short".into()],
            binary: "/opt/bin/cellagg".into(),
        };
        let res = resources(&scan, &opts).unwrap();
        let text = script(&scan, Path::new("/scans/a"), &opts, &res);
        for expected in [
            "#SBATCH --array=0-3%3\n",
            "#SBATCH --cpus-per-task=2\n",
            "#SBATCH --output=logs/task-%a.log\n",
            "#SBATCH --partition=short\n",
            "#   cd '/scans/a' && sbatch scan.sbatch\n",
            "CELLAGG=\"${CELLAGG:-/opt/bin/cellagg}\"\n",
            "exec \"$CELLAGG\" scan . --threads",
        ] {
            assert!(text.contains(expected), "{expected} in\n{text}");
        }
        // The tiny points finish inside the measurement: 5 minutes and
        // the smallest memory.
        assert!(res.time.starts_with("0-00:0"), "{}", res.time);
        assert!(text.contains(&format!("#SBATCH --time={}\n", res.time)));
        assert!(res.how[0].contains("measured"), "{:?}", res.how);
    }
}
