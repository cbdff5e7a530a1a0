//! Exact resume, at library level: a run continued from a checkpoint writes a
//! `timeseries.csv` byte-identical to the uninterrupted run's, for both
//! engines (and every visiting order of the sweep engine), at cuts between
//! samples, at a sample time, after an arbitrary event, and when a finished
//! run is extended to a larger t_max.

mod common;
use cellagg::engine::{EngineKind, Simulation};
use cellagg::io::checkpoint::{self, Checkpoint};
use cellagg::io::lock::FolderLock;
use cellagg::model::params::{Boundary, Order, Params};
use cellagg::observe::schedule::SampleSpec;
use cellagg::run::driver::{self, RunEnd, RunOptions};
use cellagg::run::observers::Timeseries;
use cellagg::run::session::{
    Records, Resume, RunInfo, Session, SessionError, SessionOptions, write_run_info,
};
use common::Scratch;
use std::ops::ControlFlow;
use std::path::Path;

/// A fresh empty folder for one test, removed when the test passes.
fn scratch(name: &str) -> Scratch {
    Scratch::new("resume", name)
}

/// The cases: (engine, order, boundary), small systems that still merge,
/// roll and translate within a hundred sweeps.
fn cases() -> Vec<(EngineKind, Params)> {
    let base = Params {
        l: 24,
        n0: 110,
        beta: 0.08,
        t_max: 120,
        seed: 7,
        ..Params::default()
    };
    let mut v = Vec::new();
    v.push((EngineKind::Kmc, base.clone()));
    v.push((EngineKind::KmcAttempts, base.clone()));
    for order in [Order::Cells, Order::Clusters, Order::Random] {
        v.push((
            EngineKind::Sweep,
            Params {
                order,
                ..base.clone()
            },
        ));
    }
    v.push((
        EngineKind::Kmc,
        Params {
            boundary: Boundary::Walls,
            seed: 8,
            ..base.clone()
        },
    ));
    v
}

fn label(kind: EngineKind, p: &Params) -> String {
    format!("{kind}-{:?}-{:?}", p.order, p.boundary).to_lowercase()
}

/// A whole run into `dir`, with periodic checkpoints every `every` sweeps.
fn full_run(dir: &Path, kind: EngineKind, params: &Params, spec: SampleSpec, every: Option<u64>) {
    full_run_checked(dir, kind, params, spec, every, None);
}

/// [`full_run`] with `--check-invariants`.
fn full_run_checked(
    dir: &Path,
    kind: EngineKind,
    params: &Params,
    spec: SampleSpec,
    every: Option<u64>,
    check_invariants: Option<u64>,
) {
    let mut sim = Simulation::new(params, kind).unwrap();
    let mut session = Session::start(dir, &sim, spec, every, Records::default()).unwrap();
    let opts = SessionOptions {
        check_invariants,
        ..SessionOptions::default()
    };
    let end = session.run(&mut sim, &opts).unwrap();
    assert_eq!(end, RunEnd::Finished);
    session.finish(&sim, end).unwrap();
}

/// What `cellagg resume CKPT --out out [--t-max t_max]` does, minus the CLI
/// (the same session code); returns the simulation at its end.
fn resume(ckpt: &Path, out: &Path, t_max: Option<u64>) -> Simulation {
    let (mut sim, session) = start_resume(ckpt, out, t_max);
    let mut session = session.unwrap();
    assert!(session.warnings().is_empty(), "{:?}", session.warnings());
    let end = session.run(&mut sim, &SessionOptions::default()).unwrap();
    assert_eq!(end, RunEnd::Finished);
    session.finish(&sim, end).unwrap();
    sim
}

/// The simulation restored from `ckpt` and the session of its resume into
/// `out`, not yet run.
fn start_resume(
    ckpt: &Path,
    out: &Path,
    t_max: Option<u64>,
) -> (Simulation, Result<Session, SessionError>) {
    let ck = Checkpoint::read(ckpt).unwrap();
    let mut sim = ck.restore().unwrap();
    if let Some(t) = t_max {
        sim.state.params = sim.state.params.with_t_max(t).unwrap();
    }
    let how = Resume {
        from: ckpt,
        samples: ck.samples,
        checkpoint_every: ck.checkpoint_every,
        records: Records::default(),
        engine: None,
        replace: false,
        notes: Vec::new(),
    };
    let session = Session::resume(out, &mut sim, how);
    (sim, session)
}

/// The final checkpoint's content, without the run settings.
fn final_state(sim: &Simulation) -> Checkpoint {
    Checkpoint::capture(sim, SampleSpec::Lin(1), None)
}

fn saved_final_state(dir: &Path) -> Checkpoint {
    Checkpoint {
        samples: SampleSpec::Lin(1),
        checkpoint_every: None,
        ..Checkpoint::read(&checkpoint::final_path(dir)).unwrap()
    }
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap()
}

#[test]
fn periodic_checkpoints_resume_byte_identically() {
    // lin:10 samples, checkpoints every 15: cuts at 15, 45, 75, 105 lie
    // between samples, cuts at 30, 60, 90, 120 (= t_max) at sample times.
    let spec = SampleSpec::Lin(10);
    for (kind, params) in cases() {
        let name = label(kind, &params);
        let dir = scratch(&format!("periodic-{name}"));
        full_run(&dir, kind, &params, spec, Some(15));
        let reference = read(&dir.join("timeseries.csv"));
        assert_eq!(reference.lines().count(), 1 + 13, "{name}");
        for cut in (15..=120).step_by(15) {
            let out = dir.join(format!("from-{cut}"));
            std::fs::create_dir_all(&out).unwrap();
            let sim = resume(&checkpoint::periodic_path(&dir, cut), &out, None);
            assert_eq!(
                read(&out.join("timeseries.csv")),
                reference,
                "{name}, cut at {cut}"
            );
            assert_eq!(
                read(&out.join("sizes.csv")),
                read(&dir.join("sizes.csv")),
                "{name}, cut at {cut}"
            );
            // The final state (RNG, clusters and their orders, catalogue,
            // pending event, counters) is the same too.
            assert_eq!(
                final_state(&sim),
                saved_final_state(&dir),
                "{name}, cut at {cut}"
            );
        }
    }
}

#[test]
fn a_cut_after_an_arbitrary_event_resumes_byte_identically() {
    // Stop the engine at its next safe point after the 37th action past
    // t = 20 (what a signal does): for kmc a fractional time, for the sweep
    // engine the end of the sweep (or, in `random` order, the attempt).
    let spec = SampleSpec::Lin(10);
    for (kind, params) in cases() {
        let name = label(kind, &params);
        let dir = scratch(&format!("event-{name}"));
        let ref_dir = dir.join("reference");
        std::fs::create_dir_all(&ref_dir).unwrap();
        full_run(&ref_dir, kind, &params, spec, None);

        let cut_dir = dir.join("cut");
        std::fs::create_dir_all(&cut_dir).unwrap();
        let mut sim = Simulation::new(&params, kind).unwrap();
        write_run_info(&cut_dir, &RunInfo::new(&sim, spec)).unwrap();
        let times = spec.times(params.t_max);
        let mut series = Timeseries::open(&cut_dir, false).unwrap();
        let early: Vec<u64> = times.iter().copied().filter(|&t| t <= 20).collect();
        driver::run(
            &mut sim,
            &early,
            true,
            &mut [&mut series],
            &RunOptions::default(),
        )
        .unwrap();
        drop(series);
        // Rejection-free kmc makes few events per sweep at this size.
        let cut = if kind == EngineKind::Kmc { 5 } else { 37 };
        let mut n = 0;
        sim.advance_with(29.0, &mut |_, _| {
            n += 1;
            if n == cut {
                ControlFlow::Break(())
            } else {
                ControlFlow::Continue(())
            }
        });
        assert!(
            n >= cut && sim.time() < 29.0,
            "{name}: the cut did not happen before t = 29 ({n} actions)"
        );
        if kind != EngineKind::Sweep {
            assert!(
                sim.time().fract() != 0.0,
                "{name}: a kmc cut lies between sweeps"
            );
        }
        Checkpoint::capture(&sim, spec, None)
            .write(&checkpoint::final_path(&cut_dir))
            .unwrap();
        let out = dir.join("resumed");
        std::fs::create_dir_all(&out).unwrap();
        let sim = resume(&checkpoint::final_path(&cut_dir), &out, None);
        assert_eq!(
            read(&out.join("timeseries.csv")),
            read(&ref_dir.join("timeseries.csv")),
            "{name}"
        );
        assert_eq!(final_state(&sim), saved_final_state(&ref_dir), "{name}");
    }
}

#[test]
fn extending_a_finished_run_matches_a_longer_run() {
    // t_max = 60 with lin:25 samples at 0, 25, 50, 60; extended to 120 the
    // schedule is 0, 25, 50, 75, 100, 120, so the old t_max row goes.
    let spec = SampleSpec::Lin(25);
    for (kind, params) in cases() {
        let name = label(kind, &params);
        let dir = scratch(&format!("extend-{name}"));
        let long = dir.join("long");
        let short = dir.join("short");
        for d in [&long, &short] {
            std::fs::create_dir_all(d).unwrap();
        }
        full_run(&long, kind, &params, spec, None);
        let short_params = Params {
            t_max: 60,
            ..params.clone()
        };
        full_run(&short, kind, &short_params, spec, None);
        assert!(read(&short.join("timeseries.csv")).contains("\n60,"));
        // Resume into the same folder, as `cellagg resume DIR/checkpoint.ckpt`.
        let sim = resume(&checkpoint::final_path(&short), &short, Some(120));
        assert_eq!(
            read(&short.join("timeseries.csv")),
            read(&long.join("timeseries.csv")),
            "{name}"
        );
        assert_eq!(final_state(&sim), saved_final_state(&long), "{name}");
    }
}

#[test]
fn rows_written_after_the_checkpoint_are_dropped() {
    // A run killed after its checkpoint at 40 had written rows up to 120:
    // resuming in place rewrites those rows, identically.
    let spec = SampleSpec::Lin(10);
    let (kind, params) = cases().remove(0);
    let dir = scratch("killed");
    full_run(&dir, kind, &params, spec, Some(40));
    let reference = read(&dir.join("timeseries.csv"));
    // A half-written last line must not survive either.
    std::fs::write(dir.join("timeseries.csv"), format!("{reference}130,5")).unwrap();
    resume(&checkpoint::periodic_path(&dir, 40), &dir, None);
    assert_eq!(read(&dir.join("timeseries.csv")), reference);
}

#[test]
fn switching_engine_on_resume_continues_the_state() {
    let spec = SampleSpec::Lin(10);
    let (_, params) = cases().remove(0);
    let dir = scratch("switch");
    full_run(&dir, EngineKind::Kmc, &params, spec, Some(30));
    let ck = Checkpoint::read(&checkpoint::periodic_path(&dir, 30)).unwrap();
    let mut sim = ck.restore().unwrap();
    let before = sim.state.clusters.count();
    sim.switch_engine(EngineKind::Sweep);
    assert_eq!(sim.engine.kind(), EngineKind::Sweep);
    assert_eq!(sim.time(), 30.0);
    sim.advance(60.0);
    assert!(sim.state.clusters.count() <= before);
    sim.state.check_invariants().unwrap();
}

#[test]
fn invariant_checks_change_neither_rows_nor_checkpoints() {
    // A check stops the engine at its next safe point (for the sweep engine
    // the end of the sweep, which may be a checkpoint time): rows and
    // periodic checkpoints must not notice.
    let spec = SampleSpec::Lin(10);
    for (kind, params) in cases() {
        let name = label(kind, &params);
        let dir = scratch(&format!("checked-{name}"));
        let (plain, checked) = (dir.join("plain"), dir.join("checked"));
        for d in [&plain, &checked] {
            std::fs::create_dir_all(d).unwrap();
        }
        full_run(&plain, kind, &params, spec, Some(15));
        full_run_checked(&checked, kind, &params, spec, Some(15), Some(7));
        assert_eq!(
            read(&plain.join("timeseries.csv")),
            read(&checked.join("timeseries.csv")),
            "{name}"
        );
        for t in (15..=120).step_by(15) {
            let a = std::fs::read(checkpoint::periodic_path(&plain, t)).unwrap();
            let b = std::fs::read(checkpoint::periodic_path(&checked, t))
                .unwrap_or_else(|e| panic!("{name}: checkpoint {t}: {e}"));
            assert!(a == b, "{name}: checkpoint {t} differs");
        }
    }
}

/// A run written by 2122cf3 (format-version-1 checkpoint, a `timeseries.csv`
/// with the controls' `disconnected` column last) continues in a copy of its
/// folder: the carried rows lose that column, and the whole series equals a
/// fresh run of today's build (the sweep engine's trajectories did not
/// change).
#[test]
fn a_run_of_an_earlier_build_resumes_in_its_folder() {
    let fixture = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/v1-run");
    let dir = scratch("v1-run");
    for name in ["checkpoint.ckpt", "run.json", "timeseries.csv", "sizes.csv"] {
        std::fs::copy(fixture.join(name), dir.join(name)).unwrap();
    }
    assert!(
        read(&dir.join("timeseries.csv"))
            .lines()
            .next()
            .unwrap()
            .ends_with(",disconnected")
    );
    let sim = resume(&checkpoint::final_path(&dir), &dir, Some(40));
    assert_eq!(sim.time(), 40.0);
    let params = Params {
        l: 20,
        n0: 30,
        t_max: 40,
        ..Params::default()
    };
    let fresh = scratch("v1-run-fresh");
    full_run(&fresh, EngineKind::Sweep, &params, SampleSpec::Lin(5), None);
    assert_eq!(
        read(&dir.join("timeseries.csv")),
        read(&fresh.join("timeseries.csv"))
    );
    assert_eq!(read(&dir.join("sizes.csv")), read(&fresh.join("sizes.csv")));
}

#[test]
fn resumes_read_one_checkpoint_together_but_not_while_it_is_written() {
    let dir = scratch("shared-reading");
    let (kind, params) = cases().remove(0);
    let from = dir.join("from");
    full_run(&from, kind, &params, SampleSpec::Lin(10), None);
    let ckpt = checkpoint::final_path(&from);
    // Another resume reading the folder (its shared lock, held here) does
    // not stop this one, which reads it too.
    let reader = FolderLock::acquire_shared(&from).unwrap();
    let (_, both) = start_resume(&ckpt, &dir.join("a"), Some(150));
    both.unwrap();
    drop(reader);
    // A process writing the folder does.
    let writer = FolderLock::acquire(&from).unwrap();
    let (_, refused) = start_resume(&ckpt, &dir.join("b"), Some(150));
    let e = refused.expect_err("refused while the folder is written");
    assert!(
        e.to_string()
            .contains("is being written by another cellagg process"),
        "{e}"
    );
    drop(writer);
    let (_, after) = start_resume(&ckpt, &dir.join("c"), Some(150));
    after.unwrap();
}
