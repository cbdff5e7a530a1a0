//! `--check-invariants` (driver option `check_invariants`): property tests
//! on random small systems with a full recomputation after every action,
//! positive controls showing that a damaged state or rate catalogue is
//! reported, and a long run (ignored by default) of 10^7 events.
//!
//! The long run: `cargo test --release --test invariants -- --ignored`,
//! or through the binary:
//! `cellagg run --set L=40 --set n0=320 --t-max 4300000 --samples log:5 --check-invariants 1000`.

use cellagg::engine::Simulation;
use cellagg::engine::kmc::Kmc;
use cellagg::engine::{AnyEngine, EngineKind};
use cellagg::model::params::{Boundary, CriticalSize, Deposition, Neighbourhood, Order, Params};
use cellagg::observe::schedule::SampleSpec;
use cellagg::run::driver::{self, RunError, RunOptions};
use proptest::prelude::*;

fn check_every(k: u64) -> RunOptions<'static> {
    RunOptions {
        check_invariants: Some(k),
        ..RunOptions::default()
    }
}

fn params_strategy() -> impl Strategy<Value = Params> {
    (
        (7usize..13, 0.0f64..0.6, any::<u64>()),
        (
            0.0f64..=1.0,
            0.0f64..0.6,
            prop_oneof![Just(None), (1u64..8).prop_map(Some)],
        ),
        (
            prop::array::uniform3(-3.0f64..4.0),
            any::<bool>(),
            any::<bool>(),
        ),
        (
            prop_oneof![
                Just(Order::Cells),
                Just(Order::Clusters),
                Just(Order::Random)
            ],
            20u64..200,
        ),
    )
        .prop_map(
            |((l, density, seed), (mu, beta, n_c), (eps, shells, walls), (order, t_max))| {
                let n0 = ((density * (l * l) as f64) as usize).max(1);
                Params {
                    l,
                    n0,
                    mu,
                    beta,
                    n_c: n_c.map_or(CriticalSize::Infinite, CriticalSize::Finite),
                    eps,
                    neighbourhood: if shells {
                        Neighbourhood::Shells
                    } else {
                        Neighbourhood::Rings
                    },
                    boundary: if walls {
                        Boundary::Walls
                    } else {
                        Boundary::Periodic
                    },
                    deposition: Deposition::Uniform,
                    order,
                    seed,
                    t_max,
                    n_min: 10,
                }
            },
        )
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    /// After every single action, the incremental state (occupancy, cluster
    /// tables, energy field, pair counts) and the event-driven engine's
    /// rate catalogue equal a recomputation from scratch.
    #[test]
    fn every_action_keeps_every_invariant(params in params_strategy(), kmc in any::<bool>()) {
        let kind = if kmc { EngineKind::Kmc } else { EngineKind::Sweep };
        let mut sim = Simulation::new(&params, kind).unwrap();
        let times = SampleSpec::Lin(10).times(params.t_max);
        let r = driver::run(&mut sim, &times, true, &mut [], &check_every(1));
        prop_assert!(r.is_ok(), "{:?}", r.err());
    }
}

#[test]
fn a_damaged_state_is_reported() {
    let params = Params {
        l: 12,
        n0: 30,
        t_max: 10,
        ..Params::default()
    };
    let mut sim = Simulation::new(&params, EngineKind::Sweep).unwrap();
    // Take a cell off the lattice without telling anybody.
    sim.state.clusters.lift(0);
    let err = driver::run(&mut sim, &[0, 10], true, &mut [], &check_every(1000)).unwrap_err();
    assert!(matches!(err, RunError::Invariant { .. }), "{err}");
    assert!(err.to_string().contains("invariant violated"), "{err}");
}

#[test]
fn a_stale_rate_catalogue_is_reported() {
    let params = Params {
        l: 16,
        n0: 60,
        t_max: 50,
        ..Params::default()
    };
    let mut sim = Simulation::new(&params, EngineKind::Kmc).unwrap();
    let fresh = sim.clone();
    sim.advance(20.0);
    // An engine whose catalogue describes the clusters at t = 0.
    sim.engine = AnyEngine::Kmc(Kmc::new(&fresh.state, 20.0));
    let err = driver::run(&mut sim, &[0, 50], false, &mut [], &check_every(1)).unwrap_err();
    let msg = err.to_string();
    assert!(msg.contains("kmc engine"), "{msg}");
}

/// 10^7 events of each engine with a full recomputation every 1000 events.
#[test]
#[ignore = "long: about a minute in --release"]
fn ten_million_events_without_a_mismatch() {
    for kind in [EngineKind::Kmc, EngineKind::Sweep] {
        let params = Params {
            l: 40,
            n0: 320,
            t_max: 1 << 40,
            ..Params::default()
        };
        let mut sim = Simulation::new(&params, kind).unwrap();
        let mut t = 0;
        while sim.state.counters.actions < 10_000_000 {
            let next = t + 1000;
            driver::run(&mut sim, &[t, next], false, &mut [], &check_every(1000))
                .unwrap_or_else(|e| panic!("{kind}: {e}"));
            t = next;
        }
        eprintln!(
            "{kind}: {} actions ({} moves, {} rolls) to t = {t} sweeps, no mismatch",
            sim.state.counters.actions, sim.state.counters.moves, sim.state.counters.rolls
        );
    }
}
