//! Statistical and bookkeeping tests of the event-driven engine
//! (docs/model.md M8) against the sweep engine (M5), issue 3.
//!
//! Every statistical test uses fixed seeds and states its significance level
//! next to the assertion; each comes with a positive control that feeds the
//! same test a deliberately wrong engine (`cellagg::validate::controls`) and requires a
//! rejection. Run with `cargo test --release --test kmc` (a few seconds).

use cellagg::engine::Simulation;
use cellagg::engine::catalogue::SizeClasses;
use cellagg::engine::clock::{Clock, Poisson};
use cellagg::engine::kmc::{AllRolling, EventEngine, Immobile, Kmc, KmcAttempts, Rolling};
use cellagg::engine::select::Selection;
use cellagg::engine::sweep::Sweep;
use cellagg::engine::{Engine, EngineKind, SimRng, is_absorbing};
use cellagg::model::lattice::Lattice;
use cellagg::model::params::{Boundary, CriticalSize, Neighbourhood, Order, Params};
use cellagg::model::rules::{Action, Outcome};
use cellagg::model::rules::{Model, Physics};
use cellagg::model::state::State;
use cellagg::run::driver::{self, RunEnd, RunOptions};
use cellagg::validate::controls::{
    DropEmptySiteFactor, FixedWaitingTime, IgnoreVeto, SizeBiasedPick,
};
use cellagg::validate::stats::{MIN_EXPECTED, Summary, chi2_homogeneity};
use proptest::prelude::*;
use rand::SeedableRng;
use statrs::distribution::Exp;
use statrs::stats_tests::NaNPolicy;
use statrs::stats_tests::ks_test::{KSOneSampleAlternativeMethod, ks_onesample};
use std::collections::BTreeMap;
use std::ops::ControlFlow;
use std::sync::mpsc;
use std::time::Duration;

/// Significance level of every statistical test in this file (KS and
/// chi-square): a faithful engine fails one of them with probability about
/// 0.1% per fixed seed; a positive control must reach p <= ALPHA.
const ALPHA: f64 = 0.001;

fn rng(seed: u64) -> SimRng {
    SimRng::seed_from_u64(seed)
}

/// A hand-built state: cells at `cells` (x, y) on an L x L lattice.
fn hand_built(params: Params, cells: &[(i32, i32)]) -> State {
    let lattice = Lattice::new(params.l, params.boundary);
    let sites: Vec<u32> = cells.iter().map(|&(x, y)| lattice.site(x, y)).collect();
    State::from_sites(
        Params {
            n0: sites.len(),
            ..params
        },
        lattice,
        &sites,
    )
}

/// The fixed small states of the jump-chain and waiting-time tests. All use
/// `order = random` so that the sweep engine is M8's jump-chain twin; each
/// has clusters of different sizes (so a size-biased pick is wrong) and can
/// merge.
fn fixed_states() -> Vec<(&'static str, State)> {
    let base = Params {
        order: Order::Random,
        ..Params::default()
    };
    // Periodic 9 x 9: an L-shaped 4-cluster (rolls can be vetoed), a single
    // cell two sites from it, and a pair that reaches across the seam.
    let periodic = hand_built(
        Params {
            l: 9,
            mu: 0.7,
            beta: 0.1,
            ..base.clone()
        },
        &[(2, 2), (2, 3), (2, 4), (3, 4), (4, 2), (8, 6), (0, 7)],
    );
    // Walled 8 x 8, shells: a pair in the corner (3 allowed directions), a
    // single on the right edge, a triple that cannot translate (n_c = 3).
    let walls = hand_built(
        Params {
            l: 8,
            boundary: Boundary::Walls,
            neighbourhood: Neighbourhood::Shells,
            n_c: CriticalSize::Finite(3),
            mu: 1.0,
            beta: 0.2,
            ..base.clone()
        },
        &[(0, 0), (1, 0), (7, 3), (4, 4), (5, 4), (5, 5)],
    );
    // Periodic 10 x 10: a 3 x 3 block (its centre has no empty site, its
    // edge cells are often rejected by Metropolis) and a single cell.
    let mut block: Vec<(i32, i32)> = (0..9).map(|i| (2 + i % 3, 2 + i / 3)).collect();
    block.push((6, 3));
    let block = hand_built(
        Params {
            l: 10,
            beta: 0.5,
            ..base.clone()
        },
        &block,
    );
    // A uniform deposition (M2) on a 10 x 10 torus, n_c = inf.
    let deposited = State::new(
        &Params {
            l: 10,
            n0: 18,
            beta: 0.2,
            n_c: CriticalSize::Infinite,
            ..base
        },
        &mut rng(11),
    )
    .expect("valid parameters");
    vec![
        ("periodic", periodic),
        ("walls", walls),
        ("block", block),
        ("deposited", deposited),
    ]
}

// ---------------------------------------------------------------------------
// Waiting times
// ---------------------------------------------------------------------------

/// Time of the first event of a fresh `kmc` engine from `state` at t = 0.
fn first_event_time<C: Clock>(state: &State, clock: &C, rng: &mut SimRng) -> f64 {
    let mut kmc = Kmc::<Model, SizeClasses, C>::with_parts(
        state,
        0.0,
        Model::new(&state.params),
        clock.clone(),
    );
    let mut scratch = state.clone();
    // Advancing to t = 0 draws the pending waiting time and stops before it.
    kmc.advance(&mut scratch, rng, 0.0, &mut |_, _| ControlFlow::Break(()));
    kmc.next_event().expect("the waiting time was drawn")
}

/// KS p-value of `draws` first-event times against Exp(R), R the total rate
/// (`statrs`'s one-sample test, Kolmogorov limit law).
fn waiting_time_p<C: Clock>(state: &State, clock: C, seed: u64, draws: usize) -> f64 {
    let r = Kmc::new(state, 0.0).total_rate();
    assert!(r > 0.0);
    let mut rng = rng(seed);
    let times: Vec<f64> = (0..draws)
        .map(|_| first_event_time(state, &clock, &mut rng))
        .collect();
    let law = Exp::new(r).expect("a positive rate");
    let (_, p) = ks_onesample(
        times,
        &law,
        KSOneSampleAlternativeMethod::TwoSidedAsymptotic,
        NaNPolicy::Error,
    )
    .expect("a non-empty sample without NaN");
    p
}

#[test]
fn waiting_times_are_exponential_with_the_total_rate() {
    for (i, (name, state)) in fixed_states().iter().enumerate() {
        let p = waiting_time_p(state, Poisson, 100 + i as u64, 4000);
        // Level ALPHA = 0.001, one-sample KS against Exp(R).
        assert!(
            p > ALPHA,
            "{name}: waiting times rejected as Exp(R) at alpha = {ALPHA}: p = {p:.3e}"
        );
        // Positive control: dt = 1/R must be rejected by the same test.
        let p_control = waiting_time_p(state, FixedWaitingTime, 100 + i as u64, 4000);
        assert!(
            p_control <= ALPHA,
            "{name}: control dt = 1/R not rejected at alpha = {ALPHA}: p = {p_control:.3e}"
        );
        eprintln!("waiting times {name}: p = {p:.3}, control dt = 1/R: p = {p_control:.1e}");
    }
}

// ---------------------------------------------------------------------------
// Jump chain
// ---------------------------------------------------------------------------

/// An action as a category: (cluster, outcome kind, cell or direction,
/// target site). Which parts merged follows from these and the fixed state.
type Key = (u32, u8, u32, u32);

fn key(a: &Action) -> Key {
    let c = a.cluster;
    match a.outcome {
        Outcome::Stay => (c, 0, 0, 0),
        Outcome::Moved { dir } => (c, 1, dir as u32, 0),
        Outcome::Blocked => (c, 2, 0, 0),
        Outcome::NoSite { cell } => (c, 3, cell, 0),
        Outcome::Rejected { cell, target } => (c, 4, cell, target),
        Outcome::Vetoed { cell, target } => (c, 5, cell, target),
        Outcome::Rolled { cell, target, .. } => (c, 6, cell, target),
    }
}

/// The first event of a fresh `kmc-attempts` engine (every cluster rolls by
/// attempts: its jump chain is the random-order sweep's) from a copy of
/// `state`.
fn kmc_next<S: Selection>(state: &State, rng: &mut SimRng) -> Action {
    let mut s = state.clone();
    let mut kmc =
        KmcAttempts::<Model, S, Poisson>::with_parts(&s, 0.0, Model::new(&s.params), Poisson);
    kmc.step(&mut s, rng)
        .expect("the fixed states have a positive total rate")
}

/// The first action that is not a stay-put of the `order = random` sweep
/// engine from a copy of `state`.
fn sweep_next(state: &State, rng: &mut SimRng) -> Action {
    assert_eq!(state.params.order, Order::Random);
    let mut s = state.clone();
    let mut sweep = Sweep::new(&s, 0.0);
    let mut first = None;
    sweep.advance(&mut s, rng, 1e9, &mut |_, a| {
        first = Some(a.clone());
        ControlFlow::Break(())
    });
    first.expect("the fixed states have a positive total rate")
}

/// Chi-square homogeneity of the next-action distributions of two samplers.
fn jump_chain_p(rows: [&[Key]; 2]) -> (f64, usize) {
    let mut table: BTreeMap<Key, [u64; 2]> = BTreeMap::new();
    for (r, keys) in rows.iter().enumerate() {
        for &k in *keys {
            table.entry(k).or_default()[r] += 1;
        }
    }
    let columns = table.len();
    let rows: Vec<Vec<u64>> = (0..2)
        .map(|r| table.values().map(|c| c[r]).collect())
        .collect();
    let chi = chi2_homogeneity(&rows, MIN_EXPECTED).expect("enough categories");
    (chi.p_value, columns)
}

/// The attempt-based event engine's jump chain is the random-order sweep's
/// (M5, M8): every next action, null ones included, has the same law.
#[test]
fn jump_chain_equals_the_random_order_sweep() {
    const TRIALS: usize = 20_000;
    let mut seen_kinds = [0u64; 7];
    let mut seen_merges = 0;
    for (i, (name, state)) in fixed_states().iter().enumerate() {
        let seed = 200 + 10 * i as u64;
        let (mut r_sweep, mut r_kmc, mut r_biased) = (rng(seed), rng(seed + 1), rng(seed + 2));
        let sweep: Vec<Action> = (0..TRIALS)
            .map(|_| sweep_next(state, &mut r_sweep))
            .collect();
        let kmc: Vec<Action> = (0..TRIALS)
            .map(|_| kmc_next::<SizeClasses>(state, &mut r_kmc))
            .collect();
        let biased: Vec<Key> = (0..TRIALS)
            .map(|_| key(&kmc_next::<SizeBiasedPick>(state, &mut r_biased)))
            .collect();
        for a in sweep.iter().chain(&kmc) {
            assert_ne!(
                a.outcome,
                Outcome::Stay,
                "{name}: a stay-put was reported as an event"
            );
            seen_kinds[key(a).1 as usize] += 1;
            seen_merges += !a.merge.absorbed.is_empty() as u64;
        }
        let sweep: Vec<Key> = sweep.iter().map(key).collect();
        let kmc: Vec<Key> = kmc.iter().map(key).collect();
        let (p, columns) = jump_chain_p([&sweep, &kmc]);
        // Level ALPHA = 0.001, chi-square homogeneity over the actions.
        assert!(
            p > ALPHA,
            "{name}: kmc's next action differs from the random-order sweep's at alpha = {ALPHA}: p = {p:.3e}"
        );
        // Positive control: picking clusters by n*a(n) must be rejected.
        let (p_control, _) = jump_chain_p([&sweep, &biased]);
        assert!(
            p_control <= ALPHA,
            "{name}: size-biased pick not rejected at alpha = {ALPHA}: p = {p_control:.3e}"
        );
        eprintln!(
            "jump chain {name}: {columns} actions, p = {p:.3}, control size-biased pick: p = {p_control:.1e}"
        );
    }
    // The states exercise every kind of outcome except the rare Blocked.
    for (kind, label) in [
        (1, "moves"),
        (3, "no-site rolls"),
        (4, "rejections"),
        (5, "vetoes"),
        (6, "rolls"),
    ] {
        assert!(seen_kinds[kind] > 0, "no {label} among the sampled actions");
    }
    assert!(seen_merges > 0, "no merge among the sampled actions");
}

// ---------------------------------------------------------------------------
// Rejection-free rolling (M8.1)
// ---------------------------------------------------------------------------

/// The fixed states with n_c = 3, so that their clusters of three or more
/// cells cannot translate and roll rejection-free (the L-shape can be
/// vetoed, the block has cells with no empty neighbour and rejected moves).
fn immobile_states() -> Vec<(&'static str, State)> {
    // (Most of their cells are in clusters that translate, so the default
    // engine would still roll every cluster by attempts: the tests of
    // rejection-free rolling use `Free`.)
    fixed_states()
        .into_iter()
        .map(|(name, mut state)| {
            state.params.n_c = CriticalSize::Finite(3);
            (name, state)
        })
        .collect()
}

/// The default engine's rejection-free rolling from the first event on
/// (policy `Immobile`), whatever share of the cells still translates.
type Free<P = Model> = EventEngine<P, SizeClasses, Poisson, Immobile>;

/// The first action that changes the state, of a fresh engine built by
/// `engine` from a copy of `state`, as a category: (cluster, outcome kind,
/// cell or direction, target). Null events before it are skipped.
fn next_change<E: Engine>(state: &State, engine: impl Fn(&State) -> E, rng: &mut SimRng) -> Key {
    let mut s = state.clone();
    let mut e = engine(&s);
    let mut change = None;
    e.advance(&mut s, rng, f64::INFINITY, &mut |_, a| {
        if a.changed() {
            change = Some(key(a));
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    });
    change.expect("the fixed states can change")
}

/// The law of the next state change of the default `kmc` once settled
/// (`Free`: rejection-free rolling for clusters that cannot translate)
/// equals that of
/// `kmc-attempts` conditioned on a change: chi-square homogeneity over the
/// possible next states, at level ALPHA, in fixed states where both
/// translations and rejection-free rolls (vetoable, with cells that have
/// no empty neighbour) compete. Positive controls: the same test must reject
/// weights without the factor 1/k_c, and rolls that ignore the veto.
#[test]
fn next_state_change_of_rejection_free_rolling_equals_attempts() {
    const TRIALS: usize = 20_000;
    for (i, (name, state)) in immobile_states().iter().enumerate() {
        let model = Model::new(&state.params);
        let weighted = state
            .clusters
            .alive()
            .iter()
            .filter(|&&id| model.p_move(state.clusters.size(id)) == 0.0)
            .count();
        assert!(weighted > 0, "{name}: no cluster rolls rejection-free");
        let seed = 700 + 10 * i as u64;
        // Each trial starts a copy of one prototype engine built for the
        // state (building is the slow part; copies share their tables).
        fn sample<E: Engine + Clone>(state: &State, seed: u64, proto: E) -> Vec<Key> {
            let mut r = rng(seed);
            (0..TRIALS)
                .map(|_| next_change(state, |_| proto.clone(), &mut r))
                .collect()
        }
        let m = Model::new(&state.params);
        let attempts = sample(state, seed, KmcAttempts::new(state, 0.0));
        let free = sample(state, seed + 1, Free::new(state, 0.0));
        let no_k = sample(
            state,
            seed + 2,
            Free::with_parts(state, 0.0, DropEmptySiteFactor(m), Poisson),
        );
        let no_veto = sample(
            state,
            seed + 3,
            Free::with_parts(state, 0.0, IgnoreVeto(m), Poisson),
        );
        let (p, columns) = jump_chain_p([&attempts, &free]);
        // Level ALPHA = 0.001, chi-square homogeneity over the next states.
        assert!(
            p > ALPHA,
            "{name}: kmc's next state change differs from kmc-attempts' at alpha = {ALPHA}: p = {p:.3e}"
        );
        let (p_no_k, _) = jump_chain_p([&attempts, &no_k]);
        assert!(
            p_no_k <= ALPHA,
            "{name}: weights without 1/k_c not rejected at alpha = {ALPHA}: p = {p_no_k:.3e}"
        );
        eprintln!(
            "next change {name}: {columns} states, p = {p:.3}, control without 1/k_c: p = {p_no_k:.1e}"
        );
        // The veto matters only where a move can split a cluster (the
        // L-shape of `periodic`).
        if *name == "periodic" {
            let (p_no_veto, _) = jump_chain_p([&attempts, &no_veto]);
            assert!(
                p_no_veto <= ALPHA,
                "{name}: ignoring the veto not rejected at alpha = {ALPHA}: p = {p_no_veto:.3e}"
            );
        }
    }
}

/// Random small systems and a seed: both neighbourhoods and boundaries,
/// sparse to crowded, finite and infinite n_c, mu = 0 (every cluster
/// immobile), eps with zero and negative entries.
fn small_systems() -> impl Strategy<Value = (Params, u64)> {
    (
        (7usize..13, 0.05f64..0.6),
        prop_oneof![Just(0.0), Just(1.0), 0.0f64..1.0],
        prop_oneof![Just(0.0), 0.0f64..0.6, 0.6f64..3.0],
        prop_oneof![
            Just(CriticalSize::Infinite),
            (1u64..8).prop_map(CriticalSize::Finite)
        ],
        prop_oneof![
            Just([3.0, 2.0, 1.0]),
            Just([2.0, 0.0, -1.0]),
            Just([0.0, 0.0, 0.0]),
            prop::array::uniform3(-4.0f64..4.0)
        ],
        (any::<bool>(), any::<bool>()),
        any::<u64>(),
    )
        .prop_map(
            |((l, density), mu, beta, n_c, eps, (walls, shells), seed)| {
                let params = Params {
                    l,
                    n0: ((density * (l * l) as f64) as usize).max(1),
                    mu,
                    beta,
                    n_c,
                    eps,
                    boundary: if walls {
                        Boundary::Walls
                    } else {
                        Boundary::Periodic
                    },
                    neighbourhood: if shells {
                        Neighbourhood::Shells
                    } else {
                        Neighbourhood::Rings
                    },
                    ..Params::default()
                };
                (params, seed)
            },
        )
}

/// The proptest settings of both engines' bookkeeping checks: 96 small
/// systems each, no failure files.
fn bookkeeping_config() -> ProptestConfig {
    ProptestConfig {
        cases: 96,
        failure_persistence: None,
        ..ProptestConfig::default()
    }
}

proptest! {
    #![proptest_config(bookkeeping_config())]
    /// After every event of the default `kmc`, every rejection-free weight,
    /// the sum tree, the bitmap of weighted sites and both cluster groups
    /// equal a recomputation from scratch, bit for bit (the check of
    /// `--check-invariants`), on random small systems: both neighbourhoods
    /// and boundaries, finite and infinite n_c, mu = 0 (every cluster
    /// immobile), eps with zero and negative entries.
    #[test]
    fn rejection_free_weights_are_exact_after_every_event((params, seed) in small_systems()) {
        every_event_checked::<Immobile>(&params, seed)?;
        every_event_checked::<cellagg::engine::kmc::Settling>(&params, seed)?;
    }
}

/// Windows larger than the scratch of rings the window pass reads ahead
/// (the boxes of large clusters that translate and roll rejection-free:
/// two 9 x 9 blocks under `AllRolling`, n_c infinite, mu = 4, whose boxes
/// hold 441 sites or more), off the edges of a lattice wide enough for
/// them: every weight exact after every event.
#[test]
fn large_translated_boxes_keep_the_weights_exact() {
    for (boundary, neighbourhood) in [
        (Boundary::Periodic, Neighbourhood::Rings),
        (Boundary::Walls, Neighbourhood::Shells),
    ] {
        let l = 48;
        let block =
            |x0: usize, y0: usize| (0..81).map(move |i| ((y0 + i / 9) * l + x0 + i % 9) as u32);
        let sites: Vec<u32> = block(8, 8).chain(block(28, 26)).collect();
        let params = Params {
            l,
            n0: sites.len(),
            mu: 4.0,
            n_c: CriticalSize::Infinite,
            boundary,
            neighbourhood,
            ..Params::default()
        };
        let state = State::from_sites(params, Lattice::new(l, boundary), &sites);
        let moves = events_checked::<AllRolling>(state, 7, 600).unwrap();
        assert!(moves > 5, "{moves} translations");
    }
}

/// [`EventEngine::check_invariants`] after each of 300 events of the engine
/// with rolling policy `R` (the default `Settling`, which may settle on the
/// way, and `Immobile`, settled from the start).
fn every_event_checked<R: Rolling>(params: &Params, seed: u64) -> Result<(), TestCaseError> {
    let mut rng = rng(seed);
    let state = State::new(params, &mut rng).expect("valid parameters");
    events_checked::<R>(state, seed, 300).map(|_| ())
}

/// [`EventEngine::check_invariants`] after each of `events` events from
/// `state`; returns the number of translations among them.
fn events_checked<R: Rolling>(
    mut state: State,
    seed: u64,
    events: usize,
) -> Result<usize, TestCaseError> {
    let mut rng = rng(seed);
    let mut kmc = EventEngine::<Model, SizeClasses, Poisson, R>::new(&state, 0.0);
    prop_assert_eq!(kmc.check_invariants(&state), Ok(()));
    let mut moves = 0;
    for _ in 0..events {
        let Some(action) = kmc.step(&mut state, &mut rng) else {
            prop_assert!(is_absorbing(&state, &Model::new(&state.params)));
            break;
        };
        moves += usize::from(matches!(action.outcome, Outcome::Moved { .. }));
        prop_assert_eq!(kmc.check_invariants(&state), Ok(()));
    }
    prop_assert_eq!(state.check_invariants(), Ok(()));
    Ok(moves)
}

// ---------------------------------------------------------------------------
// Rate bookkeeping
// ---------------------------------------------------------------------------

/// The attempt engine's catalogue against a recomputation from scratch.
fn check_catalogue(kmc: &KmcAttempts, state: &State) -> Result<(), TestCaseError> {
    let c = &state.clusters;
    let physics = Model::new(&state.params);
    let fresh: f64 = c.alive().iter().map(|&id| physics.rate(c.size(id))).sum();
    let kept = kmc.total_rate();
    prop_assert!(
        (kept - fresh).abs() <= 1e-12 * fresh,
        "total rate {} kept, {} recomputed",
        kept,
        fresh
    );
    for id in 0..c.id_bound() as u32 {
        let n = kmc.selection().key_of(id).unwrap_or(0);
        let expected = if c.is_alive(id) && physics.rate(c.size(id)) > 0.0 {
            c.size(id)
        } else {
            0
        };
        prop_assert_eq!(n, expected, "cluster {} filed under the wrong size", id);
    }
    prop_assert_eq!(kmc.selection().check(), Ok(()));
    Ok(())
}

proptest! {
    #![proptest_config(bookkeeping_config())]
    /// After every event of `kmc-attempts` the maintained total rate and the
    /// size filing equal a recomputation from scratch, on random small
    /// systems.
    #[test]
    fn rate_bookkeeping_is_exact_after_every_event((params, seed) in small_systems()) {
        let mut rng = rng(seed);
        let mut state = State::new(&params, &mut rng).expect("valid parameters");
        let mut kmc = KmcAttempts::new(&state, 0.0);
        check_catalogue(&kmc, &state)?;
        for _ in 0..400 {
            let Some(_) = kmc.step(&mut state, &mut rng) else {
                prop_assert!(is_absorbing(&state, &Model::new(&state.params)));
                break;
            };
            check_catalogue(&kmc, &state)?;
        }
        prop_assert_eq!(state.check_invariants(), Ok(()));
    }
}

// ---------------------------------------------------------------------------
// Diffusion of a single cell
// ---------------------------------------------------------------------------

/// Every engine: both event-driven engines and the sweep in each visiting
/// order.
fn engines() -> [(&'static str, EngineKind, Order); 5] {
    [
        ("kmc", EngineKind::Kmc, Order::Cells),
        ("kmc-attempts", EngineKind::KmcAttempts, Order::Cells),
        ("sweep/cells", EngineKind::Sweep, Order::Cells),
        ("sweep/clusters", EngineKind::Sweep, Order::Clusters),
        ("sweep/random", EngineKind::Sweep, Order::Random),
    ]
}

#[test]
fn single_cell_msd_is_one_and_a_half_mu_per_sweep() {
    // E|d|^2 per step over the 8 directions: (4*1 + 4*2)/8 = 1.5; a single
    // cell steps with probability mu per sweep (sweep) or at rate a(1) = mu
    // (kmc), so MSD(T) = 1.5 mu T exactly, for every T.
    const REPLICAS: usize = 4000;
    const T: f64 = 40.0;
    let mu = 0.6;
    for (name, kind, order) in engines() {
        let params = Params {
            l: 21,
            mu,
            beta: 0.0,
            order,
            ..Params::default()
        };
        let start = hand_built(params, &[(10, 10)]);
        let mut rng = rng(300 + order as u64 + 10 * (kind == EngineKind::Kmc) as u64);
        let per_sweep: Vec<f64> = (0..REPLICAS)
            .map(|_| {
                let mut state = start.clone();
                let mut engine = cellagg::engine::AnyEngine::new(kind, &state, 0.0);
                // Unwrapped displacement, one minimal-image step at a time.
                let (mut dx, mut dy) = (0i64, 0i64);
                let mut at = state.clusters.site_of(0);
                engine.advance(&mut state, &mut rng, T, &mut |s, _| {
                    let now = s.clusters.site_of(0);
                    let (sx, sy) = s.lattice.delta(at, now);
                    (dx, dy) = (dx + sx as i64, dy + sy as i64);
                    at = now;
                    ControlFlow::Continue(())
                });
                assert_eq!(engine.time(), T);
                (dx * dx + dy * dy) as f64 / T
            })
            .collect();
        let s = Summary::of(&per_sweep).expect("many replicas");
        let expected = 1.5 * mu;
        // Within 3 standard errors (two-sided level about 0.0027).
        assert!(
            (s.mean - expected).abs() <= 3.0 * s.se,
            "{name}: MSD per sweep {:.4} +- {:.4}, expected {expected:.3} within 3 SE",
            s.mean,
            s.se
        );
        eprintln!(
            "MSD {name}: {:.4} +- {:.4} per sweep (expected {expected:.3})",
            s.mean, s.se
        );
    }
}

// ---------------------------------------------------------------------------
// The absorbing case
// ---------------------------------------------------------------------------

/// Runs `f` on another thread and fails if it takes longer than `limit`.
fn within<T: Send + 'static>(
    limit: Duration,
    what: &str,
    f: impl FnOnce() -> T + Send + 'static,
) -> T {
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        let _ = tx.send(f());
    });
    rx.recv_timeout(limit)
        .unwrap_or_else(|e| panic!("{what}: no result within {limit:?} ({e})"))
}

#[test]
fn absorbing_runs_end_at_t_max_without_hanging() {
    const T_MAX: u64 = 1_000_000_000_000;
    // Absorbing from the start (nothing moves), and absorbing after a while
    // (singles move until every cell is in an immobile, non-rolling pair or
    // larger: n_c = 2, beta = 0).
    let cases = [
        (
            "frozen",
            Params {
                l: 10,
                n0: 20,
                mu: 0.0,
                beta: 0.0,
                ..Params::default()
            },
        ),
        (
            "freezing",
            Params {
                l: 8,
                n0: 12,
                mu: 1.0,
                beta: 0.0,
                n_c: CriticalSize::Finite(2),
                ..Params::default()
            },
        ),
    ];
    for (case, params) in cases {
        for (name, kind, order) in engines() {
            let params = Params {
                order,
                t_max: T_MAX,
                ..params.clone()
            };
            let (end, time, absorbing) = within(Duration::from_secs(30), name, move || {
                let mut sim = Simulation::new(&params, kind).expect("valid parameters");
                let end = driver::run(
                    &mut sim,
                    &[0, params.t_max],
                    true,
                    &mut [],
                    &RunOptions::default(),
                )
                .expect("no observer, no check");
                (
                    end,
                    sim.time(),
                    is_absorbing(&sim.state, &Model::new(&sim.state.params)),
                )
            });
            assert_eq!(end, RunEnd::Finished, "{case}, {name}");
            assert_eq!(time, T_MAX as f64, "{case}, {name}: stopped at t = {time}");
            assert!(absorbing, "{case}, {name}: not absorbing at t_max");
        }
    }
}
