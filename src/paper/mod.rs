//! The reproduction of Mukhopadhyay & De (arXiv 1902.02303): `cellagg paper`
//! runs the ensemble behind every figure and statement of the paper
//! ([`plan`]: `validation/paper/plan.toml`), fits the theory of M10 to them
//! ([`fits`]), checks every claim by a stated criterion ([`claims`]), draws
//! the figures ([`figures`]) and writes `report.md` and `summary.json`
//! ([`report`]). The analysis of the fractal dimension by size band is in
//! [`dimension`]; running and reading back the ensembles in [`runs`].
//!
//! Layering: this module sits on top, beside [`crate::validate`] (whose
//! statistics it uses): it orchestrates runs ([`crate::run`]), reads and
//! writes files ([`crate::io`]) and fits ([`crate::analysis`]).
//!
//! The output folder `DIR`: `report.md`, `summary.json`, `figures/` (PNG and
//! SVG) and `runs/<ensemble>/` (see [`runs`]). The folder is locked for the
//! whole run ([`crate::io::lock::FolderLock`]). A finished ensemble is read
//! back instead of being run again, so an interrupted run resumes where it
//! stopped, at the granularity of ensembles.
//!
//! Cost: the full plan is about 4 × 10^8 simulated events (most of them the
//! compaction of beta = 0.05 to 10^6 sweeps); its measured wall time is in
//! the report. The analysis takes seconds.

pub mod claims;
pub mod dimension;
pub mod figures;
pub mod fits;
pub mod plan;
pub mod report;
pub mod runs;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

use crate::io::lock::{FolderLock, LockError};
use crate::io::plot::PlotError;
use crate::io::table::TableError;
use crate::model::state::StateError;

use claims::Claim;
use dimension::BandCurve;
use fits::{BetaFits, EnsembleFit, fit_ensemble};
use plan::{EnsembleSpec, Overrides, Plan, PlanError};
use runs::Ensemble;

/// Why the reproduction could not be made.
#[derive(Debug, thiserror::Error)]
pub enum PaperError {
    /// The plan could not be resolved.
    #[error(transparent)]
    Plan(#[from] PlanError),
    /// The output folder is in use.
    #[error(transparent)]
    Lock(#[from] LockError),
    /// A simulation could not start.
    #[error(transparent)]
    State(#[from] StateError),
    /// A simulation failed while writing.
    #[error("simulation: {0}")]
    Run(#[from] std::io::Error),
    /// A file of an ensemble could not be read.
    #[error(transparent)]
    Table(#[from] TableError),
    /// A file could not be written.
    #[error("{}: {error}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// Why.
        error: std::io::Error,
    },
    /// A figure could not be drawn.
    #[error(transparent)]
    Plot(#[from] PlotError),
}

/// What [`run_paper`] is asked to do.
#[derive(Debug, Clone, PartialEq)]
pub struct PaperOptions {
    /// The output folder.
    pub out: PathBuf,
    /// Start from the `quick` size of the plan.
    pub quick: bool,
    /// Overrides of the size.
    pub overrides: Overrides,
    /// Worker threads (0: one per core).
    pub threads: usize,
    /// Remove `out/runs/` first: run every ensemble again.
    pub fresh: bool,
}

/// What [`run_paper`] tells its caller as it goes.
pub enum Event<'a> {
    /// An ensemble starts (or is read back when `reused`).
    Start {
        /// Its index, 0-based.
        index: usize,
        /// The number of ensembles.
        total: usize,
        /// It.
        spec: &'a EnsembleSpec,
        /// Whether it is read from its folder.
        reused: bool,
    },
    /// Replica-sweeps advanced in the current ensemble.
    Advance(f64),
    /// The analysis starts.
    Analysis,
}

/// The ensembles with their fits: what the claims, figures and report
/// read.
pub struct Analysis {
    /// The plan run.
    pub plan: Plan,
    /// Every ensemble, in plan order.
    pub ensembles: Vec<Ensemble>,
    /// Each ensemble's own fits, by name.
    pub fits: BTreeMap<String, EnsembleFit>,
    /// The fits of Fig. 5b across beta.
    pub beta: BetaFits,
    /// D by size band, by ensemble name (the last curve: all sizes pooled).
    pub bands: BTreeMap<String, Vec<(String, BandCurve)>>,
}

impl Analysis {
    /// Fits and bands of `ensembles` (in the order of `plan`).
    pub fn new(plan: Plan, ensembles: Vec<Ensemble>) -> Analysis {
        let fits: BTreeMap<String, EnsembleFit> = ensembles
            .iter()
            .map(|e| (e.spec.name.clone(), fit_ensemble(e)))
            .collect();
        let bands = ensembles
            .iter()
            .map(|e| {
                (
                    e.spec.name.clone(),
                    dimension::bands(&e.shapes, e.spec.params.n_min),
                )
            })
            .collect();
        let names = ["beta-0.0005", "beta-0.005", "beta-0.05"];
        let find = |n: &str| {
            ensembles
                .iter()
                .find(|e| e.spec.name == n)
                .unwrap_or_else(|| panic!("the paper plan has no ensemble `{n}`"))
        };
        let betas: Vec<&Ensemble> = names.iter().map(|n| find(n)).collect();
        let own: Vec<&EnsembleFit> = names.iter().map(|n| &fits[*n]).collect();
        let beta = BetaFits::of(&betas, &own);
        Analysis {
            plan,
            ensembles,
            fits,
            beta,
            bands,
        }
    }

    /// The ensemble `name`.
    ///
    /// # Panics
    /// If the plan has none (see [`Plan::get`]).
    pub fn ensemble(&self, name: &str) -> &Ensemble {
        self.ensembles
            .iter()
            .find(|e| e.spec.name == name)
            .unwrap_or_else(|| panic!("the paper plan has no ensemble `{name}`"))
    }

    /// The fits of ensemble `name`.
    pub fn fit(&self, name: &str) -> &EnsembleFit {
        &self.fits[name]
    }
}

/// What a finished reproduction made.
pub struct PaperOutcome {
    /// `DIR/report.md`.
    pub report: PathBuf,
    /// The figures written.
    pub figures: Vec<PathBuf>,
    /// Every claim.
    pub claims: Vec<Claim>,
    /// Ensembles read back rather than run.
    pub reused: usize,
    /// Wall-clock seconds of this run.
    pub wall_seconds: f64,
}

/// Runs (or reads back) every ensemble of the plan into `opts.out/runs/`,
/// then checks the claims, draws the figures and writes the report.
pub fn run_paper(
    opts: &PaperOptions,
    on_event: &(dyn Fn(Event<'_>) + Sync),
) -> Result<PaperOutcome, PaperError> {
    let started = Instant::now();
    let plan = Plan::new(opts.quick, opts.overrides)?;
    std::fs::create_dir_all(&opts.out).map_err(|error| PaperError::Write {
        path: opts.out.clone(),
        error,
    })?;
    let _lock = FolderLock::acquire(&opts.out)?;
    let runs = opts.out.join("runs");
    if opts.fresh && runs.exists() {
        std::fs::remove_dir_all(&runs).map_err(|error| PaperError::Write { path: runs, error })?;
    }
    let total = plan.ensembles.len();
    let mut ensembles = Vec::with_capacity(total);
    let advance = |dt: f64| on_event(Event::Advance(dt));
    for (index, spec) in plan.ensembles.iter().enumerate() {
        let dir = run_dir(&opts.out, &spec.name);
        on_event(Event::Start {
            index,
            total,
            spec,
            reused: runs::is_finished(&dir, spec),
        });
        ensembles.push(Ensemble::obtain(spec, &dir, opts.threads, Some(&advance))?);
    }
    on_event(Event::Analysis);
    let reused = ensembles.iter().filter(|e| e.reused).count();
    let analysis = Analysis::new(plan, ensembles);
    let claims = claims::claims(&analysis);
    let fig_dir = opts.out.join("figures");
    std::fs::create_dir_all(&fig_dir).map_err(|error| PaperError::Write {
        path: fig_dir.clone(),
        error,
    })?;
    let mut written = Vec::new();
    for figure in figures::figures(&analysis) {
        written.extend(crate::io::plot::write_figure(&figure, &fig_dir)?);
    }
    let wall_seconds = started.elapsed().as_secs_f64();
    let report = report::write(&opts.out, &analysis, &claims, &written, wall_seconds)?;
    Ok(PaperOutcome {
        report,
        figures: written,
        claims,
        reused,
        wall_seconds,
    })
}

/// The folder of ensemble `name` in the output folder `out`.
pub fn run_dir(out: &Path, name: &str) -> PathBuf {
    out.join("runs").join(name)
}
