//! The plan of `cellagg paper`: the ensembles of `validation/paper/plan.toml`
//! (embedded in the binary), resolved for one size ([`Plan::new`]).
//!
//! Conventions: the file gives each ensemble's parameters for the paper's
//! lattice, L = 200. A size ([`Size`]: `full`, `quick`, or either with the
//! command line's overrides) sets the lattice, the replicas and a time scale:
//! n0 is scaled by (L/200)^2 (so densities stay), every time t > 100 sweeps
//! becomes `max(100, round(t * time_scale))` (the early times, and the
//! paper's T = 100 snapshot, stay). Parameters are read through
//! [`Params::read_sources`], so `n_min` follows `n_c` and every value is
//! validated as for `cellagg run`.
//!
//! Cost: parsing a few dozen lines.

use serde::Deserialize;

use crate::engine::EngineKind;
use crate::model::params::{ParamError, Params};
use crate::observe::schedule::SampleSpec;

/// The plan file, as committed.
pub const PLAN_TOML: &str = include_str!("../../validation/paper/plan.toml");

/// Sample times of every ensemble.
pub const SAMPLES: SampleSpec = SampleSpec::Log(20);

/// The lattice side the plan's n0 values are given for.
const PLAN_L: usize = 200;

/// The sizes of a run of the plan.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Size {
    /// Replicas per ensemble.
    pub replicas: u64,
    /// Lattice side.
    #[serde(rename = "L")]
    pub l: usize,
    /// Factor on every time above 100 sweeps.
    pub time_scale: f64,
}

impl Size {
    /// A time of the plan at this size (module docs).
    pub fn time(&self, t: u64) -> u64 {
        if t <= 100 {
            t
        } else {
            ((t as f64 * self.time_scale).round() as u64).max(100)
        }
    }

    /// Whether this is the paper's size (L = 200, times unscaled).
    pub fn is_full_size(&self) -> bool {
        self.l == PLAN_L && self.time_scale == 1.0
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct PlanFile {
    full: Size,
    quick: Size,
    ensemble: Vec<Entry>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Entry {
    name: String,
    #[serde(default = "kmc")]
    engine: EngineKind,
    params: toml::Table,
    t_max: u64,
    #[serde(default)]
    snapshots: Vec<u64>,
    seed: u64,
}

fn kmc() -> EngineKind {
    EngineKind::Kmc
}

/// The name of a deposition as the parameters write it (`non-touching`).
pub fn deposition_name(d: crate::model::params::Deposition) -> String {
    serde_json::to_value(d)
        .ok()
        .and_then(|v| v.as_str().map(str::to_owned))
        .unwrap_or_default()
}

/// One ensemble of the plan, resolved for a size.
#[derive(Debug, Clone, PartialEq)]
pub struct EnsembleSpec {
    /// Its name (its folder under `runs/`).
    pub name: String,
    /// Engine.
    pub engine: EngineKind,
    /// Every parameter, validated (t_max and seed included).
    pub params: Params,
    /// Replicas.
    pub replicas: u64,
    /// Times at which replica 0's lattice is kept (for the snapshot
    /// figures).
    pub snapshots: Vec<u64>,
}

impl EnsembleSpec {
    /// The sample times.
    pub fn times(&self) -> Vec<u64> {
        SAMPLES.times(self.params.t_max)
    }
}

/// Why the plan could not be resolved.
#[derive(Debug, thiserror::Error)]
pub enum PlanError {
    /// The plan file is not valid TOML of the expected shape.
    #[error("validation/paper/plan.toml: {0}")]
    Parse(#[from] toml::de::Error),
    /// An ensemble's parameters are invalid at this size.
    #[error("validation/paper/plan.toml, ensemble `{name}`: {error}")]
    Params {
        /// The ensemble.
        name: String,
        /// Why.
        error: ParamError,
    },
    /// An override out of range.
    #[error("{0}")]
    Size(String),
}

/// Command-line overrides of a size.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Overrides {
    /// Replicas per ensemble.
    pub replicas: Option<u64>,
    /// Lattice side.
    pub l: Option<usize>,
    /// Time scale.
    pub time_scale: Option<f64>,
}

/// The resolved plan.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    /// The size run.
    pub size: Size,
    /// Whether it started from the `quick` size.
    pub quick: bool,
    /// The ensembles, in file order.
    pub ensembles: Vec<EnsembleSpec>,
}

impl Plan {
    /// The plan at the `full` or `quick` size of the file, with `overrides`.
    pub fn new(quick: bool, overrides: Overrides) -> Result<Plan, PlanError> {
        Plan::from_text(PLAN_TOML, quick, overrides)
    }

    /// The plan of the text `text` (the format of `plan.toml`).
    pub fn from_text(text: &str, quick: bool, overrides: Overrides) -> Result<Plan, PlanError> {
        let file: PlanFile = toml::from_str(text)?;
        let base = if quick { file.quick } else { file.full };
        let size = Size {
            replicas: overrides.replicas.unwrap_or(base.replicas),
            l: overrides.l.unwrap_or(base.l),
            time_scale: overrides.time_scale.unwrap_or(base.time_scale),
        };
        if size.replicas < 2 {
            return Err(PlanError::Size(format!(
                "--replicas {}: at least 2 (the claims compare means with their standard errors)",
                size.replicas
            )));
        }
        if !(size.time_scale > 0.0 && size.time_scale <= 1.0) {
            return Err(PlanError::Size(format!(
                "--time-scale {}: must lie in (0, 1]",
                size.time_scale
            )));
        }
        let ensembles = file
            .ensemble
            .into_iter()
            .map(|e| resolve(e, size))
            .collect::<Result<_, _>>()?;
        Ok(Plan {
            size,
            quick,
            ensembles,
        })
    }

    /// The ensemble named `name`.
    ///
    /// # Panics
    /// If the plan has none: the claims and figures name ensembles of the
    /// committed plan (a test checks that every name they use exists).
    pub fn get(&self, name: &str) -> &EnsembleSpec {
        self.ensembles
            .iter()
            .find(|e| e.name == name)
            .unwrap_or_else(|| panic!("the paper plan has no ensemble `{name}`"))
    }
}

/// One entry resolved at `size`.
fn resolve(entry: Entry, size: Size) -> Result<EnsembleSpec, PlanError> {
    let bad = |error| PlanError::Params {
        name: entry.name.clone(),
        error,
    };
    let mut table = entry.params.clone();
    let n0 = table
        .get("n0")
        .and_then(toml::Value::as_integer)
        .unwrap_or(Params::default().n0 as i64);
    let scale = (size.l as f64 / PLAN_L as f64).powi(2);
    let n0 = ((n0 as f64 * scale).round() as i64).max(1);
    let t_max = size.time(entry.t_max);
    table.insert("L".into(), toml::Value::Integer(size.l as i64));
    table.insert("n0".into(), toml::Value::Integer(n0));
    table.insert("t_max".into(), toml::Value::Integer(t_max as i64));
    table.insert("seed".into(), toml::Value::Integer(entry.seed as i64));
    let text = toml::to_string(&table).expect("a TOML table serialises");
    let params = Params::from_sources(Some(("plan.toml", &text)), &[]).map_err(bad)?;
    let mut snapshots: Vec<u64> = entry
        .snapshots
        .iter()
        .map(|&t| size.time(t).min(t_max))
        .collect();
    snapshots.dedup();
    Ok(EnsembleSpec {
        name: entry.name,
        engine: entry.engine,
        params,
        replicas: size.replicas,
        snapshots,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::params::{CriticalSize, Deposition};

    #[test]
    fn the_committed_plan_resolves_at_both_sizes() {
        let full = Plan::new(false, Overrides::default()).unwrap();
        assert!(full.size.is_full_size());
        let b = full.get("beta-0.0005");
        assert_eq!(
            (b.params.l, b.params.n0, b.params.t_max),
            (200, 2000, 10_000_000)
        );
        assert_eq!(b.replicas, 32);
        let nc = full.get("diffusion-nc30");
        assert_eq!(
            (nc.params.n_c, nc.params.n_min),
            (CriticalSize::Finite(30), 30)
        );
        assert_eq!(
            full.get("density-500-nt").params.deposition,
            Deposition::NonTouching
        );
        assert_eq!(full.get("sweep-beta-0.05").engine, EngineKind::Sweep);
        assert_eq!(full.get("beta-0.05").snapshots, [0, 100, 4000]);
        let seeds: std::collections::HashSet<u64> =
            full.ensembles.iter().map(|e| e.params.seed).collect();
        assert_eq!(
            seeds.len(),
            full.ensembles.len(),
            "every ensemble has its own seed"
        );

        let quick = Plan::new(true, Overrides::default()).unwrap();
        assert!(!quick.size.is_full_size());
        let d = quick.get("density-500");
        // L = 100: a quarter of the cells, the same density; t scaled by 0.1.
        assert_eq!((d.params.l, d.params.n0, d.params.t_max), (100, 125, 1000));
        assert_eq!(quick.get("beta-0.05").snapshots, [0, 100, 400]);

        let tiny = Plan::new(
            true,
            Overrides {
                replicas: Some(3),
                l: Some(40),
                time_scale: Some(0.01),
            },
        )
        .unwrap();
        assert_eq!(tiny.get("diffusion-nc10").params.t_max, 100);
        assert_eq!(tiny.get("density-2000").params.n0, 80);
        assert!(
            Plan::new(
                true,
                Overrides {
                    replicas: Some(1),
                    ..Overrides::default()
                }
            )
            .is_err()
        );
        assert!(
            Plan::new(
                true,
                Overrides {
                    time_scale: Some(2.0),
                    ..Overrides::default()
                }
            )
            .is_err()
        );
        let err = Plan::new(
            true,
            Overrides {
                l: Some(5),
                ..Overrides::default()
            },
        )
        .unwrap_err();
        assert!(err.to_string().contains("L = 5"), "{err}");
    }
}
