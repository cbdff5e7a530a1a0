//! The scan spec (INTERFACE.md "Scans"), read once into a typed [`Scan`]:
//! fixed parameters, axes, replicas per point and per task; the grid points
//! with their validated [`Params`], and the tasks.
//!
//! Spec keys (every one but `[axes]` optional): `replicas` (per point,
//! default 8), `replicas_per_task` (default: `replicas`), `seed` (default
//! 1), `samples` (default `log:20`), `engine` (`kmc` or `sweep`, default
//! `kmc`), `[params]` (fixed parameters, any key of `run` but `seed`) and
//! `[axes]`: for each parameter, a list of values, or a range
//! `{ lin = [from, to], points = N }` or `{ log = [from, to], points = N }`
//! (both ends included; values of an integer parameter are rounded to
//! integers, others to 12 significant digits, so that `log` ranges give
//! 0.005 rather than 0.005000000000000001).
//!
//! Order: axes in the order the spec lists them; grid points are their
//! product with the first axis varying slowest (nested loops in spec
//! order), numbered from 0; point p's replicas are `p*R .. p*R + R` (R =
//! `replicas`); task `p*B + b` (B = ceil(R / replicas_per_task) blocks per
//! point) runs block b of point p, replicas `p*R + b*rpt ..` up to
//! `replicas_per_task` of them. Replica k's random stream is the seed's
//! after k `jump()`s ([`crate::engine::replica_stream`]), so each replica
//! of the scan has its own stream and a task's results depend only on the
//! spec and the task's index.
//!
//! Cost: expanding and validating the grid is O(points x parameters).

use super::ScanError;
use crate::engine::EngineKind;
use crate::model::params::Params;
use crate::observe::schedule::SampleSpec;
use crate::run::replicas::Block;
use std::ops::Range;

/// Most grid points a scan may have.
pub const MAX_POINTS: usize = 100_000;
/// Most tasks a scan may have.
pub const MAX_TASKS: usize = 1_000_000;

/// One axis of the grid: a parameter and its values.
#[derive(Clone, Debug, PartialEq)]
pub struct Axis {
    /// The parameter's name (as in `run`'s `--set`).
    pub name: String,
    /// Its values, in spec order.
    pub values: Vec<toml::Value>,
}

/// One grid point.
#[derive(Clone, Debug, PartialEq)]
pub struct Point {
    /// Index of the value of each axis, in axis order.
    pub indices: Vec<usize>,
    /// Every parameter of the point (the scan's seed included), validated.
    pub params: Params,
}

/// One task: a block of replicas of one point.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Task {
    /// Index in the task list (`--task`, `SLURM_ARRAY_TASK_ID`).
    pub index: usize,
    /// The grid point.
    pub point: usize,
    /// The replicas (stream indices; see the module docs).
    pub replicas: Range<u64>,
}

/// A parsed and expanded scan spec.
#[derive(Clone, Debug, PartialEq)]
pub struct Scan {
    /// Replicas per grid point.
    pub replicas: u64,
    /// Replicas per task (at most `replicas`).
    pub replicas_per_task: u64,
    /// The base seed of every replica's stream.
    pub seed: u64,
    /// Sample times of every replica.
    pub samples: SampleSpec,
    /// Engine of every replica.
    pub engine: EngineKind,
    /// The fixed parameters (`[params]`), as written.
    pub fixed: toml::Table,
    /// The axes, in spec order.
    pub axes: Vec<Axis>,
    points: Vec<Point>,
}

/// The spec file's top level.
#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct SpecFile {
    #[serde(default = "default_replicas")]
    replicas: u64,
    replicas_per_task: Option<u64>,
    #[serde(default = "default_seed")]
    seed: u64,
    #[serde(default)]
    samples: Option<String>,
    #[serde(default)]
    engine: Option<EngineKind>,
    #[serde(default)]
    params: toml::Table,
    axes: toml::Table,
}

fn default_replicas() -> u64 {
    8
}

fn default_seed() -> u64 {
    Params::default().seed
}

/// A value of an axis or a parameter as a table cell: integers and words
/// as written, numbers as Rust's `Display` writes them (no exponent).
pub fn cell(value: &toml::Value) -> String {
    match value {
        toml::Value::Integer(i) => i.to_string(),
        toml::Value::Float(f) => f.to_string(),
        toml::Value::String(s) => s.clone(),
        toml::Value::Boolean(b) => b.to_string(),
        other => other.to_string(),
    }
}

/// `x` rounded to 12 significant digits.
fn round_12(x: f64) -> f64 {
    format!("{x:.11e}").parse().unwrap_or(x)
}

/// The values of an axis as the spec gives them in `spec` (see the module
/// docs); `integer` when its parameter takes integers.
fn axis_values(spec: &toml::Value, integer: bool) -> Result<Vec<toml::Value>, String> {
    let expected = "a list of values, { lin = [from, to], points = N } or { log = [from, to], \
                    points = N }";
    let values = match spec {
        toml::Value::Array(values) => values.clone(),
        toml::Value::Table(range) => {
            let number = |v: &toml::Value| v.as_float().or(v.as_integer().map(|i| i as f64));
            let ends = |v: &toml::Value| match v.as_array().map(Vec::as_slice) {
                Some([a, b]) => number(a).zip(number(b)),
                _ => None,
            };
            let mut keys: Vec<&str> = range.keys().map(String::as_str).collect();
            keys.sort_unstable();
            let (kind, from, to) = match (keys.as_slice(), range.get("lin"), range.get("log")) {
                (["lin", "points"], Some(lin), _) => {
                    let (a, b) = ends(lin).ok_or(format!("lin = {lin}: expected [from, to]"))?;
                    ("lin", a, b)
                }
                (["log", "points"], _, Some(log)) => {
                    let (a, b) = ends(log).ok_or(format!("log = {log}: expected [from, to]"))?;
                    if !(a > 0.0 && b > 0.0) {
                        return Err(format!("log = {log}: both ends must be > 0"));
                    }
                    ("log", a, b)
                }
                _ => return Err(format!("expected {expected}")),
            };
            if !(from.is_finite() && to.is_finite()) {
                return Err(format!("{kind} = [{from}, {to}]: the ends must be finite"));
            }
            let points = range["points"]
                .as_integer()
                .filter(|n| (2..=MAX_POINTS as i64).contains(n))
                .ok_or(format!(
                    "points = {}: expected an integer from 2 to {MAX_POINTS}",
                    range["points"]
                ))? as usize;
            (0..points)
                .map(|i| {
                    let f = i as f64 / (points - 1) as f64;
                    let x = match (i, kind) {
                        (0, _) => from,
                        (i, _) if i == points - 1 => to,
                        (_, "lin") => from + f * (to - from),
                        _ => (from.ln() + f * (to.ln() - from.ln())).exp(),
                    };
                    if integer {
                        toml::Value::Integer(x.round() as i64)
                    } else {
                        toml::Value::Float(round_12(x))
                    }
                })
                .collect()
        }
        other => return Err(format!("{other}: expected {expected}")),
    };
    if values.is_empty() {
        return Err("no values".into());
    }
    for (i, v) in values.iter().enumerate() {
        if matches!(
            v,
            toml::Value::Array(_) | toml::Value::Table(_) | toml::Value::Datetime(_)
        ) {
            return Err(format!("{v}: axis values must be numbers or words"));
        }
        if values[..i].contains(v) {
            return Err(format!("{} appears twice", cell(v)));
        }
    }
    Ok(values)
}

impl Scan {
    /// Reads the spec `text` (named `name` in messages), expands the grid
    /// and validates every point's parameters with the rules of `run`.
    pub fn parse(name: &str, text: &str) -> Result<Scan, ScanError> {
        let bad = |m: String| ScanError::Spec(format!("{name}: {m}"));
        let file: SpecFile = toml::from_str(text).map_err(|e| {
            let line = e.span().map(|s| text[..s.start].matches('\n').count() + 1);
            match line {
                Some(line) => bad(format!("line {line}: {}", e.message())),
                None => bad(e.message().to_string()),
            }
        })?;
        if file.replicas == 0 {
            return Err(bad("replicas = 0: expected at least 1".into()));
        }
        let replicas_per_task = match file.replicas_per_task {
            Some(0) => return Err(bad("replicas_per_task = 0: expected at least 1".into())),
            Some(n) => n.min(file.replicas),
            None => file.replicas,
        };
        let samples: SampleSpec = match &file.samples {
            Some(s) => s.parse().map_err(|e| bad(format!("samples: {e}")))?,
            None => SampleSpec::default(),
        };
        let defaults = toml::Table::try_from(Params::default()).expect("parameters are a table");
        for key in file.params.keys().chain(file.axes.keys()) {
            if key == "seed" {
                return Err(bad(format!(
                    "{key}: give the scan's `seed` at the top level; every replica's stream \
                     derives from it"
                )));
            }
            if !defaults.contains_key(key) {
                let known: Vec<&str> = defaults.keys().map(String::as_str).collect();
                return Err(bad(format!(
                    "{key}: not a parameter (one of {})",
                    known.join(", ")
                )));
            }
        }
        if let Some(key) = file.axes.keys().find(|k| file.params.contains_key(*k)) {
            return Err(bad(format!("{key} is both in [params] and in [axes]")));
        }
        if file.axes.is_empty() {
            return Err(bad("[axes] names no parameter".into()));
        }
        let axes = file
            .axes
            .iter()
            .map(|(key, spec)| {
                let integer = defaults[key].is_integer();
                axis_values(spec, integer)
                    .map(|values| Axis {
                        name: key.clone(),
                        values,
                    })
                    .map_err(|m| bad(format!("[axes] {key}: {m}")))
            })
            .collect::<Result<Vec<_>, _>>()?;
        let count = axes
            .iter()
            .try_fold(1usize, |n, a| n.checked_mul(a.values.len()))
            .filter(|&n| n <= MAX_POINTS)
            .ok_or_else(|| bad(format!("the grid has more than {MAX_POINTS} points")))?;
        let blocks = file.replicas.div_ceil(replicas_per_task);
        if (count as u64).saturating_mul(blocks) > MAX_TASKS as u64 {
            return Err(bad(format!(
                "{count} points x {blocks} tasks each: more than {MAX_TASKS} tasks"
            )));
        }
        let mut scan = Scan {
            replicas: file.replicas,
            replicas_per_task,
            seed: file.seed,
            samples,
            engine: file.engine.unwrap_or(EngineKind::Kmc),
            fixed: file.params,
            axes,
            points: Vec::with_capacity(count),
        };
        for p in 0..count {
            let mut indices = vec![0; scan.axes.len()];
            let mut rest = p;
            for (a, axis) in scan.axes.iter().enumerate().rev() {
                indices[a] = rest % axis.values.len();
                rest /= axis.values.len();
            }
            let params = scan.point_params(p, &indices).map_err(bad)?;
            crate::run::session::check_limits(samples, params.t_max, None)
                .map_err(|e| bad(format!("point {p} ({}): {e}", scan.label_of(&indices))))?;
            scan.points.push(Point { indices, params });
        }
        Ok(scan)
    }

    /// The validated parameters of the point with axis `indices`.
    fn point_params(&self, p: usize, indices: &[usize]) -> Result<Params, String> {
        let mut table = self.fixed.clone();
        for (axis, &i) in self.axes.iter().zip(indices) {
            table.insert(axis.name.clone(), axis.values[i].clone());
        }
        let seed = i64::try_from(self.seed)
            .map_err(|_| format!("seed = {}: at most 2^63 - 1 in a spec", self.seed))?;
        table.insert("seed".into(), toml::Value::Integer(seed));
        let source = format!("point {p} ({})", self.label_of(indices));
        let text = toml::to_string(&table).map_err(|e| e.to_string())?;
        Params::from_sources(Some((&source, &text)), &[]).map_err(|e| match e {
            crate::model::params::ParamError::Parse { .. } => e.to_string(),
            other => format!("{source}: {other}"),
        })
    }

    /// Reads the spec file at `path`.
    pub fn read(path: &std::path::Path) -> Result<(Scan, String), ScanError> {
        let text = std::fs::read_to_string(path).map_err(|source| ScanError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let scan = Scan::parse(&path.display().to_string(), &text)?;
        Ok((scan, text))
    }

    /// The grid points, in order.
    pub fn points(&self) -> &[Point] {
        &self.points
    }

    /// Tasks per grid point.
    pub fn blocks_per_point(&self) -> u64 {
        self.replicas.div_ceil(self.replicas_per_task)
    }

    /// Number of tasks.
    pub fn task_count(&self) -> usize {
        self.points.len() * self.blocks_per_point() as usize
    }

    /// Task `index` (< [`Scan::task_count`]).
    pub fn task(&self, index: usize) -> Task {
        let blocks = self.blocks_per_point() as usize;
        let (point, block) = (index / blocks, (index % blocks) as u64);
        let first_of_point = point as u64 * self.replicas;
        let start = block * self.replicas_per_task;
        let end = (start + self.replicas_per_task).min(self.replicas);
        Task {
            index,
            point,
            replicas: first_of_point + start..first_of_point + end,
        }
    }

    /// Every task, in order.
    pub fn tasks(&self) -> impl Iterator<Item = Task> + '_ {
        (0..self.task_count()).map(|i| self.task(i))
    }

    /// The replica block a task runs.
    pub fn block(&self, task: &Task) -> Block {
        Block {
            engine: self.engine,
            params: self.points[task.point].params.clone(),
            samples: self.samples,
            replicas: task.replicas.clone(),
        }
    }

    /// The axis values of point `p`, in axis order.
    pub fn values(&self, p: usize) -> impl Iterator<Item = (&str, &toml::Value)> + '_ {
        self.axes
            .iter()
            .zip(&self.points[p].indices)
            .map(|(a, &i)| (a.name.as_str(), &a.values[i]))
    }

    /// Point `p` in words: `n0 = 500, beta = 0.0005`.
    pub fn label(&self, p: usize) -> String {
        self.label_of(&self.points[p].indices)
    }

    fn label_of(&self, indices: &[usize]) -> String {
        self.axes
            .iter()
            .zip(indices)
            .map(|(a, &i)| format!("{} = {}", a.name, cell(&a.values[i])))
            .collect::<Vec<_>>()
            .join(", ")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const SPEC: &str = r#"
replicas = 5
replicas_per_task = 2
seed = 7
samples = "lin:50"
[params]
L = 40
t_max = 100
[axes]
n0 = [100, 200]
beta = { log = [0.0005, 0.05], points = 3 }
"#;

    #[test]
    fn the_grid_is_the_product_in_spec_order_with_blocks_of_replicas() {
        let scan = Scan::parse("s.toml", SPEC).unwrap();
        assert_eq!(scan.axes[0].name, "n0");
        assert_eq!(scan.axes[1].name, "beta");
        let betas: Vec<String> = scan.axes[1].values.iter().map(cell).collect();
        assert_eq!(betas, ["0.0005", "0.005", "0.05"]);
        assert_eq!(scan.points().len(), 6);
        assert_eq!(scan.label(4), "n0 = 200, beta = 0.005");
        assert_eq!(scan.points()[4].params.n0, 200);
        assert_eq!(scan.points()[4].params.beta, 0.005);
        assert_eq!(scan.points()[4].params.seed, 7);
        assert_eq!(scan.points()[4].params.l, 40);
        // 5 replicas in blocks of 2: 3 tasks per point, the last with one.
        assert_eq!(scan.task_count(), 18);
        let t = scan.task(13);
        assert_eq!((t.point, t.replicas), (4, 22..24));
        assert_eq!(scan.task(14).replicas, 24..25);
        assert_eq!(scan.task(17).replicas, 29..30);
        let all: Vec<u64> = scan.tasks().flat_map(|t| t.replicas).collect();
        assert_eq!(all, (0..30).collect::<Vec<_>>());
    }

    #[test]
    fn lin_ranges_of_integer_parameters_are_integers() {
        let spec =
            "[axes]\nn0 = { lin = [100, 400], points = 4 }\nmu = { lin = [0, 1], points = 3 }";
        let scan = Scan::parse("s.toml", spec).unwrap();
        assert_eq!(
            scan.axes[0].values,
            [100, 200, 300, 400].map(toml::Value::Integer)
        );
        assert_eq!(scan.axes[1].values, [0.0, 0.5, 1.0].map(toml::Value::Float));
        assert_eq!(scan.replicas, 8);
        assert_eq!(scan.replicas_per_task, 8);
        assert_eq!(scan.task_count(), 12);
    }

    #[test]
    fn bad_specs_are_refused_with_the_reason() {
        for (spec, expected) in [
            ("[axes]\nbeta = []", "[axes] beta: no values"),
            ("[axes]\nbeta = [1, 1]", "1 appears twice"),
            (
                "[axes]\nbeta = { log = [0, 1], points = 3 }",
                "both ends must be > 0",
            ),
            (
                "[axes]\nbeta = { lin = [0, 1] }",
                "expected a list of values",
            ),
            ("[axes]\nbeta = { lin = [0, 1], points = 1 }", "points = 1"),
            ("[axes]\nfoo = [1]", "foo: not a parameter"),
            ("[axes]\nseed = [1, 2]", "top level"),
            (
                "[params]\nbeta = 1\n[axes]\nbeta = [1]",
                "both in [params] and in [axes]",
            ),
            (
                "[axes]\nn0 = [100, 50000]",
                "point 1 (n0 = 50000): n0 = 50000 is out of range",
            ),
            ("[axes]\nn0 = [100.5]", "n0 = 100.5"),
            ("reps = 3\n[axes]\nn0 = [1]", "unknown field `reps`"),
            ("replicas = 0\n[axes]\nn0 = [1]", "replicas = 0"),
            ("[axes]", "[axes] names no parameter"),
            ("samples = \"lin:0\"\n[axes]\nn0 = [1]", "samples"),
            ("[axes]\nn0 = [[1, 2]]", "numbers or words"),
        ] {
            let e = Scan::parse("s.toml", spec).unwrap_err().to_string();
            assert!(e.starts_with("s.toml: "), "{spec}: {e}");
            assert!(e.contains(expected), "{spec}: {e}");
        }
    }
}
