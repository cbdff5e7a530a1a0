//! Integration tests of the core model (docs/model.md M1-M8), run against every
//! engine configuration: the sweep engine in its three visiting orders and
//! the event-driven engine.
//!
//! - `invariants_*`: property tests on random small systems (both boundaries,
//!   both neighbourhoods, sparse to full lattices, any mu, beta, n_c, eps).
//!   After every action the incremental state must equal a recomputation
//!   from scratch (occupancy, clusters = Moore components, sizes, energy
//!   field and total), no cell is lost, and the action itself must be one
//!   that M6/M7 allow, with exactly the lattice change its outcome reports.
//! - Hand-built cases: no empty neighbour, the veto on an L-shape and a
//!   ring, n_c, a three-way merge, translation directions at walls.
//! - Reproducibility: same seed, same bytes (through the binary); different
//!   seeds, different trajectories.

mod common;
use cellagg::engine::Engine;
use cellagg::engine::Simulation;
use cellagg::engine::kmc::{KmcAttempts, SETTLED_MOBILE};
use cellagg::engine::{AnyEngine, EngineKind, SimRng};
use cellagg::model::clusters::brute_components;
use cellagg::model::energy::brute_total_energy;
use cellagg::model::lattice::{DIRS, Lattice};
use cellagg::model::params::{Boundary, CriticalSize, Deposition, Neighbourhood, Order, Params};
use cellagg::model::rates::Decision;
use cellagg::model::rules::{Action, Model, Outcome, Physics, perform};
use cellagg::model::state::State;
use common::Scratch;
use proptest::prelude::*;
use rand::SeedableRng;
use std::collections::{BTreeMap, BTreeSet, HashSet};
use std::ops::ControlFlow;

/// Who acts when: the engine and, for the sweep engine, the visiting order.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Config {
    Sweep(Order),
    Kmc,
    KmcAttempts,
}

const CONFIGS: [Config; 5] = [
    Config::Sweep(Order::Cells),
    Config::Sweep(Order::Clusters),
    Config::Sweep(Order::Random),
    Config::Kmc,
    Config::KmcAttempts,
];

impl Config {
    /// The engine kind, with `params.order` set for the sweep engine.
    fn apply(self, params: &mut Params) -> EngineKind {
        match self {
            Config::Sweep(order) => {
                params.order = order;
                EngineKind::Sweep
            }
            Config::Kmc => EngineKind::Kmc,
            Config::KmcAttempts => EngineKind::KmcAttempts,
        }
    }
}

// ---------------------------------------------------------------------------
// Checks shared by the property tests and the hand-built cases.

/// The state against recomputations from scratch: `check_invariants`, the
/// total energy against the brute-force pair sum, the cluster partition
/// against brute-force Moore components, and conservation of cells.
fn check_state(state: &State) -> Result<(), String> {
    state.check_invariants().map_err(|e| e.to_string())?;
    let c = &state.clusters;
    let sites = c.cell_sites();
    if sites.len() != state.params.n0 {
        return Err(format!(
            "{} cells, deposited {}",
            sites.len(),
            state.params.n0
        ));
    }
    let distinct: HashSet<u32> = sites.iter().copied().collect();
    if distinct.len() != sites.len() {
        return Err("two cells on one site".into());
    }
    let p = &state.params;
    let brute = brute_total_energy(&state.lattice, p.neighbourhood, p.eps, sites);
    let total = state.energy.total();
    if (total - brute).abs() > 1e-9 * (1.0 + brute.abs()) {
        return Err(format!("energy.total() = {total}, brute force {brute}"));
    }
    // Same partition as the brute-force components: a bijection between
    // component labels and living cluster ids.
    let labels = brute_components(&state.lattice, sites);
    let components = labels.iter().max().map_or(0, |m| m + 1);
    if components != c.count() {
        return Err(format!(
            "{} clusters, {components} Moore components",
            c.count()
        ));
    }
    let mut id_of_label: BTreeMap<usize, u32> = BTreeMap::new();
    let mut label_of_id: BTreeMap<u32, usize> = BTreeMap::new();
    let mut size_of_label: BTreeMap<usize, usize> = BTreeMap::new();
    for (cell, &label) in labels.iter().enumerate() {
        let id = c.cluster_of(cell as u32);
        if *id_of_label.entry(label).or_insert(id) != id {
            return Err(format!(
                "one Moore component split over clusters (cell {cell})"
            ));
        }
        if *label_of_id.entry(id).or_insert(label) != label {
            return Err(format!("cluster {id} is not connected, or touches another"));
        }
        *size_of_label.entry(label).or_default() += 1;
    }
    for (&id, label) in &label_of_id {
        if c.size(id) != size_of_label[label] {
            return Err(format!(
                "cluster {id} has size {}, component {}",
                c.size(id),
                size_of_label[label]
            ));
        }
    }
    Ok(())
}

/// Whether cluster `id` of `state` would be one Moore-connected set with its
/// cell at `from` moved to `to` (brute force).
fn brute_connected_after(state: &State, id: u32, from: u32, to: u32) -> bool {
    let moved: Vec<u32> = state
        .clusters
        .members(id)
        .iter()
        .map(|&cell| state.clusters.site_of(cell))
        .map(|s| if s == from { to } else { s })
        .collect();
    brute_components(&state.lattice, &moved)
        .iter()
        .all(|&l| l == 0)
}

/// One action against the state before it: the action is one that M6/M7
/// allow, the lattice changed exactly as its outcome says, merges and
/// counters add up.
fn check_action(
    prev: &State,
    state: &State,
    action: &Action,
    kind: EngineKind,
) -> Result<(), String> {
    let pc = &prev.clusters;
    let c = &state.clusters;
    let lat = &prev.lattice;
    let id = action.cluster;
    if !pc.is_alive(id) || pc.size(id) != action.size {
        return Err(format!(
            "{action:?}: the acting cluster was not alive with that size"
        ));
    }
    let n = action.size;
    // A cluster that cannot translate rolls rejection-free in `kmc`, once
    // at most SETTLED_MOBILE of the cells are in clusters that can (M6.1
    // written out again; a fresh run settles at the first state that
    // allows it, and the count never grows).
    let can_translate = |m: usize| {
        prev.params.mu > 0.0
            && match prev.params.n_c {
                CriticalSize::Finite(n_c) => (m as u64) < n_c,
                CriticalSize::Infinite => true,
            }
    };
    let mobile: usize = pc
        .alive()
        .iter()
        .map(|&k| pc.size(k))
        .filter(|&m| can_translate(m))
        .sum();
    let (num, den) = SETTLED_MOBILE;
    let immobile = mobile * den <= pc.cells() * num && !can_translate(n);
    let moved: Vec<u32> = (0..pc.cells() as u32)
        .filter(|&cell| pc.site_of(cell) != c.site_of(cell))
        .collect();
    let rolling = |cell: u32| -> Result<u32, String> {
        if n < 2 || prev.params.beta <= 0.0 {
            return Err(format!(
                "{action:?}: a cluster of {n} rolled with beta = {}",
                prev.params.beta
            ));
        }
        if pc.cluster_of(cell) != id {
            return Err(format!(
                "{action:?}: the rolling cell is not in the acting cluster"
            ));
        }
        Ok(pc.site_of(cell))
    };
    let target_ok = |from: u32, target: u32| -> Result<(), String> {
        if !lat.touching(from, target) || pc.cell_at(target).is_some() {
            return Err(format!(
                "{action:?}: target is not an empty Moore neighbour"
            ));
        }
        Ok(())
    };
    match action.outcome {
        Outcome::Stay => {
            if kind != EngineKind::Sweep {
                return Err("the event-driven engine simulated a certain stay-put".into());
            }
        }
        Outcome::Moved { .. } | Outcome::Blocked => {
            // M6.1 written out again here, independently of `CriticalSize::allows`.
            let below_n_c = match prev.params.n_c {
                CriticalSize::Finite(n_c) => (n as u64) < n_c,
                CriticalSize::Infinite => true,
            };
            if !below_n_c || prev.params.mu <= 0.0 {
                return Err(format!(
                    "{action:?}: translation of a cluster of {n} (n_c = {}, mu = {})",
                    prev.params.n_c, prev.params.mu
                ));
            }
        }
        Outcome::NoSite { .. } | Outcome::Rejected { .. }
            if kind == EngineKind::Kmc && immobile =>
        {
            return Err(format!(
                "{action:?}: rejection-free rolling (M8.1) picked a move that changes nothing"
            ));
        }
        Outcome::NoSite { cell } => {
            let from = rolling(cell)?;
            if lat
                .moore_row(from)
                .iter()
                .any(|&s| s != u32::MAX && pc.cell_at(s).is_none())
            {
                return Err(format!("{action:?}: the cell had an empty neighbour"));
            }
        }
        Outcome::Rejected { cell, target } => {
            let from = rolling(cell)?;
            target_ok(from, target)?;
            let de = prev.energy.roll_de(lat, from, target);
            if de <= 0.0 {
                return Err(format!("{action:?}: rejected a move with dE = {de} <= 0"));
            }
        }
        Outcome::Vetoed { cell, target } => {
            let from = rolling(cell)?;
            target_ok(from, target)?;
            if brute_connected_after(prev, id, from, target) {
                return Err(format!(
                    "{action:?}: vetoed a move that keeps the cluster connected"
                ));
            }
        }
        Outcome::Rolled {
            cell,
            from: recorded,
            target,
            dir,
        } => {
            let from = rolling(cell)?;
            target_ok(from, target)?;
            if recorded != from {
                return Err(format!("{action:?}: the cell left {from}, not {recorded}"));
            }
            if lat.neighbour(from, dir as usize) != Some(target) {
                return Err(format!("{action:?}: the target is not in direction {dir}"));
            }
            if !brute_connected_after(prev, id, from, target) {
                return Err(format!("{action:?}: the roll split the cluster"));
            }
            if moved != [cell] || c.site_of(cell) != target {
                return Err(format!("{action:?}: cells {moved:?} moved"));
            }
            // dE of M7 equals the change of the total pair energy.
            let de = prev.energy.roll_de(lat, from, target);
            let change = state.energy.total() - prev.energy.total();
            if (de - change).abs() > 1e-9 * (1.0 + de.abs()) {
                return Err(format!(
                    "{action:?}: dE = {de}, total energy changed by {change}"
                ));
            }
        }
    }
    match action.outcome {
        Outcome::Moved { dir } => {
            let mut members: Vec<u32> = pc.members(id).to_vec();
            members.sort_unstable();
            if moved != members {
                return Err(format!(
                    "{action:?}: moved cells {moved:?}, cluster {members:?}"
                ));
            }
            for &cell in &members {
                if lat.neighbour(pc.site_of(cell), dir as usize) != Some(c.site_of(cell)) {
                    return Err(format!(
                        "{action:?}: cell {cell} did not move by {:?}",
                        DIRS[dir as usize]
                    ));
                }
            }
        }
        Outcome::Blocked => {
            if !moved.is_empty() {
                return Err(format!("{action:?}: cells {moved:?} moved"));
            }
            let free = (0..8).any(|d| {
                pc.members(id)
                    .iter()
                    .all(|&cell| lat.neighbour(pc.site_of(cell), d).is_some())
            });
            if free {
                return Err(format!("{action:?}: blocked although a direction was free"));
            }
        }
        Outcome::Rolled { .. } => {}
        _ => {
            if !moved.is_empty() {
                return Err(format!("{action:?}: cells {moved:?} moved"));
            }
        }
    }
    // Merges (M4): the parts were alive, the largest survives with all cells.
    let m = &action.merge;
    let mut parts: BTreeSet<u32> = m.absorbed.iter().copied().collect();
    if parts.len() != m.absorbed.len() || parts.contains(&m.survivor) {
        return Err(format!("{action:?}: repeated parts"));
    }
    parts.insert(m.survivor);
    if !parts.contains(&id) {
        return Err(format!(
            "{action:?}: the acting cluster is not part of its merge"
        ));
    }
    if !action.changed() && !m.absorbed.is_empty() {
        return Err(format!("{action:?}: merged without moving"));
    }
    if parts.iter().any(|&p| !pc.is_alive(p)) {
        return Err(format!("{action:?}: merged a retired cluster"));
    }
    if m.absorbed
        .iter()
        .any(|&p| c.is_alive(p) || pc.size(p) > pc.size(m.survivor))
    {
        return Err(format!(
            "{action:?}: an absorbed part lives on or was larger than the survivor"
        ));
    }
    let total: usize = parts.iter().map(|&p| pc.size(p)).sum();
    if !c.is_alive(m.survivor) || c.size(m.survivor) != total {
        return Err(format!(
            "{action:?}: survivor holds {} cells, parts {total}",
            c.size(m.survivor)
        ));
    }
    if c.count() + m.absorbed.len() != pc.count() {
        return Err(format!(
            "{action:?}: {} clusters after, {} before",
            c.count(),
            pc.count()
        ));
    }
    // Counters move with the outcome.
    let (a, b) = (prev.counters, state.counters);
    let is = |o: bool| o as u64;
    let deltas = [
        (
            "moves",
            b.moves - a.moves,
            is(matches!(action.outcome, Outcome::Moved { .. })),
        ),
        (
            "moves_blocked",
            b.moves_blocked - a.moves_blocked,
            is(action.outcome == Outcome::Blocked),
        ),
        (
            "roll_no_site",
            b.roll_no_site - a.roll_no_site,
            is(matches!(action.outcome, Outcome::NoSite { .. })),
        ),
        (
            "roll_rejected",
            b.roll_rejected - a.roll_rejected,
            is(matches!(action.outcome, Outcome::Rejected { .. })),
        ),
        (
            "roll_vetoed",
            b.roll_vetoed - a.roll_vetoed,
            is(matches!(action.outcome, Outcome::Vetoed { .. })),
        ),
        (
            "rolls",
            b.rolls - a.rolls,
            is(matches!(action.outcome, Outcome::Rolled { .. })),
        ),
        ("merges", b.merges - a.merges, m.absorbed.len() as u64),
    ];
    for (name, got, want) in deltas {
        if got != want {
            return Err(format!(
                "{action:?}: counter {name} moved by {got}, expected {want}"
            ));
        }
    }
    Ok(())
}

/// One action of the model's physics (M6, M7) on `state`.
fn act(
    state: &mut State,
    id: u32,
    chosen: Option<u32>,
    decision: Decision,
    rng: &mut SimRng,
) -> Action {
    let physics = Model::new(&state.params);
    perform(state, &physics, id, chosen, decision, rng)
}

/// The event-driven engine's rate catalogue against the state: every living
/// cluster with a(n) > 0 is filed under its size, nothing else is filed,
/// and the total rate is the sum of a(n).
fn check_catalogue(kmc: &KmcAttempts, state: &State) -> Result<(), String> {
    let physics = Model::new(&state.params);
    let c = &state.clusters;
    let mut rate = 0.0;
    for id in 0..c.id_bound() as u32 {
        let n = c.size(id);
        let a = if c.is_alive(id) { physics.rate(n) } else { 0.0 };
        rate += a;
        let want = if a > 0.0 { n } else { 0 };
        let filed = kmc.selection().key_of(id).unwrap_or(0);
        if filed != want {
            return Err(format!("cluster {id} (size {n}) filed under {filed}"));
        }
    }
    let total = kmc.total_rate();
    if (total - rate).abs() > 1e-9 * (1.0 + rate) {
        return Err(format!("total rate {total}, recomputed {rate}"));
    }
    Ok(())
}

/// How much of a run [`run_checked`] checks.
#[derive(Clone, Copy)]
struct Limits {
    /// Stop after about this many actions (the sweep engine completes its
    /// sweep, every action of it checked).
    max_actions: usize,
    /// Recompute the whole state after every k-th action (every action is
    /// still checked against the state before it).
    state_every: usize,
}

/// The property tests' limits: every action, at most 300 of them.
const SHORT: Limits = Limits {
    max_actions: 300,
    state_every: 1,
};

/// Runs `params` with `config` to `t_max` (or `limits.max_actions`),
/// checking every action against the state before it, the state from
/// scratch every `limits.state_every` actions, the kmc catalogue after every
/// event, and M5's "each cluster acts once per sweep" for the `cells` and
/// `clusters` orders. Returns the number of actions checked.
fn run_checked(params: &Params, config: Config, limits: Limits) -> Result<usize, String> {
    let mut params = params.clone();
    let kind = config.apply(&mut params);
    let mut sim = Simulation::new(&params, kind).map_err(|e| e.to_string())?;
    check_state(&sim.state)?;
    let t_max = params.t_max as f64;
    let once_per_sweep = matches!(config, Config::Sweep(Order::Cells | Order::Clusters));
    let mut prev = sim.state.clone();
    let mut actions = 0;
    while sim.time() < t_max && actions < limits.max_actions {
        let until = if once_per_sweep {
            sim.time() + 1.0
        } else {
            t_max
        };
        let mut acted: HashSet<u32> = HashSet::new();
        let mut failure: Option<String> = None;
        sim.advance_with(until, &mut |state, action| {
            if failure.is_some() {
                return ControlFlow::Break(());
            }
            actions += 1;
            let mut result = check_action(&prev, state, action, kind);
            if actions % limits.state_every == 0 {
                result = result.and_then(|()| check_state(state));
            }
            if once_per_sweep && !acted.insert(action.cluster) {
                result = Err(format!("{action:?}: cluster acted twice in one sweep"));
            }
            acted.insert(action.merge.survivor);
            if let Err(e) = result {
                failure = Some(format!("action {actions}: {e}"));
                return ControlFlow::Break(());
            }
            prev = state.clone();
            // kmc stops after each event, so its bookkeeping is checked too.
            if kind != EngineKind::Sweep || actions >= limits.max_actions {
                ControlFlow::Break(())
            } else {
                ControlFlow::Continue(())
            }
        });
        if let Some(e) = failure {
            return Err(e);
        }
        let done = sim.time() >= t_max || actions >= limits.max_actions;
        if kind == EngineKind::Sweep || done {
            check_state(&sim.state).map_err(|e| format!("after action {actions}: {e}"))?;
        }
        match &sim.engine {
            // Every cell weight, the sum tree and both cluster groups
            // recomputed from scratch, bit for bit.
            AnyEngine::Kmc(kmc) => kmc
                .check_invariants(&sim.state)
                .map_err(|e| format!("after action {actions}: {e}"))?,
            AnyEngine::KmcAttempts(kmc) => check_catalogue(kmc, &sim.state)
                .map_err(|e| format!("after action {actions}: {e}"))?,
            AnyEngine::Sweep(_) => {}
        }
        // Absorbing states skip the sweep; otherwise every living cluster
        // acted (or is the survivor of a merge with one that did).
        let alive = sim.state.clusters.alive();
        if once_per_sweep
            && !acted.is_empty()
            && let Some(id) = alive.iter().find(|id| !acted.contains(id))
        {
            return Err(format!("cluster {id} did not act in a sweep"));
        }
    }
    Ok(actions)
}

/// Random small systems: L 7..=14, both boundaries and neighbourhoods,
/// sparse to completely full, any mu, beta up to 10, n_c from 1 to inf,
/// eps of either sign.
fn small_system() -> impl Strategy<Value = Params> {
    (
        (
            7usize..=14,
            prop_oneof![0.0..0.1f64, 0.1..0.6f64, 0.85..=1.0f64],
            any::<bool>(),
        ),
        (any::<bool>(), any::<bool>()),
        prop_oneof![Just(0.0), Just(1.0), 0.0..=1.0f64],
        prop_oneof![Just(0.0), 0.0..0.3f64, 0.3..10.0f64],
        prop_oneof![
            Just(CriticalSize::Infinite),
            (1u64..=12).prop_map(CriticalSize::Finite)
        ],
        prop_oneof![
            Just([3.0, 2.0, 1.0]),
            Just([2.0, 0.0, -1.0]),
            Just([0.0, 0.0, 0.0]),
            prop::array::uniform3(-4.0..4.0f64)
        ],
        (any::<u64>(), 1u64..=40),
    )
        .prop_map(
            |((l, fill, non_touching), (walls, shells), mu, beta, n_c, eps, (seed, t_max))| {
                let n0 = ((fill * (l * l) as f64).round() as usize).clamp(1, l * l);
                Params {
                    l,
                    n0,
                    mu,
                    beta,
                    n_c,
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
                    // Each placed cell excludes at most 9 sites: 9 n0 < L^2 always fits.
                    deposition: if non_touching && 9 * n0 < l * l {
                        Deposition::NonTouching
                    } else {
                        Deposition::Uniform
                    },
                    seed,
                    t_max,
                    ..Params::default()
                }
            },
        )
}

/// 64 cases per engine configuration, or `PROPTEST_CASES` when set.
fn proptest_config() -> ProptestConfig {
    let cases = if std::env::var_os("PROPTEST_CASES").is_some() {
        ProptestConfig::default().cases
    } else {
        64
    };
    ProptestConfig::with_cases(cases)
}

/// One invariant property test per engine configuration.
macro_rules! invariant_tests {
    ($($name:ident => $config:expr),* $(,)?) => {
        proptest! {
            #![proptest_config(proptest_config())]
            $(
                #[test]
                fn $name(params in small_system()) {
                    if let Err(e) = run_checked(&params, $config, SHORT) {
                        return Err(TestCaseError::fail(e));
                    }
                }
            )*
        }
    };
}

invariant_tests! {
    invariants_after_every_action_sweep_cells => Config::Sweep(Order::Cells),
    invariants_after_every_action_sweep_clusters => Config::Sweep(Order::Clusters),
    invariants_after_every_action_sweep_random => Config::Sweep(Order::Random),
    invariants_after_every_action_kmc => Config::Kmc,
    invariants_after_every_action_kmc_attempts => Config::KmcAttempts,
}

/// Fixed regression points beside the random ones: the full lattice, a
/// single cell, n_c = 1, and the paper's density, each for every engine and
/// both boundaries and neighbourhoods.
#[test]
fn invariants_on_corner_cases() {
    let corner_cases = [
        Params {
            l: 7,
            n0: 49,
            n_c: CriticalSize::Infinite,
            beta: 1.0,
            ..Params::default()
        },
        Params {
            l: 7,
            n0: 48,
            beta: 0.5,
            eps: [-1.0, 2.0, -3.0],
            ..Params::default()
        },
        Params {
            l: 8,
            n0: 1,
            ..Params::default()
        },
        Params {
            l: 10,
            n0: 30,
            n_c: CriticalSize::Finite(1),
            beta: 0.3,
            ..Params::default()
        },
        Params {
            l: 14,
            n0: 10,
            beta: 0.0,
            mu: 0.0,
            ..Params::default()
        },
        Params {
            l: 14,
            n0: 40,
            t_max: 5,
            ..Params::default()
        },
    ];
    for base in corner_cases {
        for boundary in [Boundary::Periodic, Boundary::Walls] {
            for neighbourhood in [Neighbourhood::Rings, Neighbourhood::Shells] {
                for config in CONFIGS {
                    let params = Params {
                        boundary,
                        neighbourhood,
                        t_max: base.t_max.min(5),
                        ..base.clone()
                    };
                    if let Err(e) = run_checked(&params, config, SHORT) {
                        panic!("{config:?} {params:?}: {e}");
                    }
                }
            }
        }
    }
}

/// Longer runs at the paper's density, into the phase of large clusters and
/// long veto searches: every action checked against the state before it,
/// the whole state every 20 actions, after every sweep and at the end.
#[test]
fn invariants_in_long_runs() {
    for boundary in [Boundary::Periodic, Boundary::Walls] {
        for config in CONFIGS {
            let params = Params {
                l: 30,
                n0: 180,
                beta: 0.1,
                boundary,
                // Rejection-free rolling makes ten times fewer actions per
                // sweep: a longer run reaches as many.
                t_max: if config == Config::Kmc { 3000 } else { 300 },
                seed: 17,
                ..Params::default()
            };
            let limits = Limits {
                max_actions: 20_000,
                state_every: 20,
            };
            match run_checked(&params, config, limits) {
                Ok(actions) => assert!(actions > 1000, "{config:?}: only {actions} actions"),
                Err(e) => panic!("{config:?} {boundary:?}: {e}"),
            }
        }
    }
}

// ---------------------------------------------------------------------------
// Hand-built cases.

/// A state with cells at `cells` (x, y), parameters adjusted by `tweak`.
fn hand_built(
    l: usize,
    boundary: Boundary,
    cells: &[(i32, i32)],
    tweak: impl FnOnce(&mut Params),
) -> State {
    let mut params = Params {
        l,
        n0: cells.len(),
        boundary,
        ..Params::default()
    };
    tweak(&mut params);
    let lattice = Lattice::new(l, boundary);
    let sites: Vec<u32> = cells
        .iter()
        .map(|&(x, y)| lattice.site(x.rem_euclid(l as i32), y.rem_euclid(l as i32)))
        .collect();
    let state = State::from_sites(params, lattice, &sites);
    check_state(&state).expect("hand-built state is consistent");
    state
}

fn site(state: &State, x: i32, y: i32) -> u32 {
    let l = state.lattice.side() as i32;
    state.lattice.site(x.rem_euclid(l), y.rem_euclid(l))
}

fn cell_at(state: &State, x: i32, y: i32) -> u32 {
    state
        .clusters
        .cell_at(site(state, x, y))
        .expect("a cell there")
}

/// Rolling attempts of the cell at (x, y), one per seed on a fresh copy of
/// `state`, all checked; returns the outcome observed for each target site.
fn roll_outcomes(state: &State, x: i32, y: i32) -> BTreeMap<u32, Outcome> {
    let cell = cell_at(state, x, y);
    let id = state.clusters.cluster_of(cell);
    let mut seen = BTreeMap::new();
    for seed in 0..300 {
        let mut s = state.clone();
        let mut rng = SimRng::seed_from_u64(seed);
        let action = act(&mut s, id, Some(cell), Decision::Roll, &mut rng);
        check_action(state, &s, &action, EngineKind::Sweep).unwrap();
        check_state(&s).unwrap();
        let target = match action.outcome {
            Outcome::Rolled { target, .. }
            | Outcome::Vetoed { target, .. }
            | Outcome::Rejected { target, .. } => target,
            other => panic!("unexpected {other:?}"),
        };
        let kind = |o: &Outcome| std::mem::discriminant(o);
        if let Some(before) = seen.insert(target, action.outcome) {
            assert_eq!(
                kind(&before),
                kind(&action.outcome),
                "one target, two outcomes"
            );
        }
    }
    seen
}

fn is_vetoed(o: Option<&Outcome>) -> bool {
    matches!(o, Some(Outcome::Vetoed { .. }))
}

fn is_rolled(o: Option<&Outcome>) -> bool {
    matches!(o, Some(Outcome::Rolled { .. }))
}

#[test]
fn a_cell_with_no_empty_neighbour_does_nothing() {
    // The centre of a 3x3 block, on both boundaries.
    let block: Vec<(i32, i32)> = (3..6).flat_map(|x| (3..6).map(move |y| (x, y))).collect();
    for boundary in [Boundary::Periodic, Boundary::Walls] {
        let state = hand_built(9, boundary, &block, |p| p.beta = 1.0);
        let centre = cell_at(&state, 4, 4);
        for seed in 0..50 {
            let mut s = state.clone();
            let mut rng = SimRng::seed_from_u64(seed);
            let id = s.clusters.cluster_of(centre);
            let action = act(&mut s, id, Some(centre), Decision::Roll, &mut rng);
            assert_eq!(action.outcome, Outcome::NoSite { cell: centre });
            assert_eq!(s.clusters.cell_sites(), state.clusters.cell_sites());
            assert_eq!(s.energy.total(), state.energy.total());
            assert_eq!((s.counters.roll_no_site, s.counters.rolls), (1, 0));
            check_action(&state, &s, &action, EngineKind::Sweep).unwrap();
        }
    }
    // A corner cell of a 2x2 block: sites outside walls are no targets, on
    // the torus the same cell has five empty neighbours.
    let corner = [(0, 0), (1, 0), (0, 1), (1, 1)];
    for boundary in [Boundary::Walls, Boundary::Periodic] {
        let state = hand_built(9, boundary, &corner, |p| p.beta = 1.0);
        let cell = cell_at(&state, 0, 0);
        let mut s = state.clone();
        let action = act(
            &mut s,
            0,
            Some(cell),
            Decision::Roll,
            &mut SimRng::seed_from_u64(1),
        );
        let no_site = matches!(action.outcome, Outcome::NoSite { .. });
        assert_eq!(
            no_site,
            boundary == Boundary::Walls,
            "{boundary:?}: {action:?}"
        );
    }
    // A full lattice: nothing can roll anywhere.
    let all: Vec<(i32, i32)> = (0..7).flat_map(|x| (0..7).map(move |y| (x, y))).collect();
    let state = hand_built(7, Boundary::Periodic, &all, |p| p.beta = 1.0);
    let mut s = state.clone();
    let mut rng = SimRng::seed_from_u64(2);
    for cell in 0..49 {
        let action = act(&mut s, 0, Some(cell), Decision::Roll, &mut rng);
        assert_eq!(action.outcome, Outcome::NoSite { cell });
    }
    assert_eq!(s.clusters.cell_sites(), state.clusters.cell_sites());
}

/// Every empty neighbour is drawn; each one is rolled to exactly when the
/// cluster stays connected (brute force). With eps = 0 Metropolis accepts
/// everything, so the veto alone decides.
fn assert_veto_matches_brute_force(state: &State, x: i32, y: i32) -> BTreeMap<u32, Outcome> {
    let seen = roll_outcomes(state, x, y);
    let from = site(state, x, y);
    let id = state.clusters.cluster_of(cell_at(state, x, y));
    let empty: Vec<u32> = state
        .lattice
        .moore_row(from)
        .iter()
        .copied()
        .filter(|&s| s != u32::MAX && state.clusters.cell_at(s).is_none())
        .collect();
    assert_eq!(seen.keys().copied().collect::<Vec<_>>(), {
        let mut e = empty.clone();
        e.sort_unstable();
        e
    });
    for &t in &empty {
        let connected = brute_connected_after(state, id, from, t);
        assert_eq!(
            is_rolled(seen.get(&t)),
            connected,
            "({x},{y}) -> {:?}",
            state.lattice.xy(t)
        );
        assert_eq!(is_vetoed(seen.get(&t)), !connected);
    }
    seen
}

#[test]
fn moves_that_split_an_l_shape_or_a_ring_are_vetoed() {
    let zero = |p: &mut Params| {
        p.eps = [0.0; 3];
        p.beta = 1.0;
    };
    // Offsets: in the middle of the lattice, and across the periodic seam.
    for (boundary, ox, oy) in [
        (Boundary::Periodic, 0, 0),
        (Boundary::Walls, 0, 0),
        (Boundary::Periodic, -4, -3),
    ] {
        let at = |pts: &[(i32, i32)]| {
            pts.iter()
                .map(|&(x, y)| (x + ox, y + oy))
                .collect::<Vec<_>>()
        };
        // L-shape (2,2),(2,3),(2,4),(3,4),(4,4).
        let l_shape = at(&[(2, 2), (2, 3), (2, 4), (3, 4), (4, 4)]);
        let state = hand_built(12, boundary, &l_shape, zero);
        let seen = assert_veto_matches_brute_force(&state, 2 + ox, 3 + oy);
        // (2,3) -> (3,2) leaves (2,2) alone; (2,3) -> (1,3) keeps both ends.
        assert!(
            is_vetoed(seen.get(&site(&state, 3 + ox, 2 + oy))),
            "{boundary:?} {seen:?}"
        );
        assert!(is_rolled(seen.get(&site(&state, 1 + ox, 3 + oy))));
        let seen = assert_veto_matches_brute_force(&state, 2 + ox, 4 + oy);
        // The corner (2,4) -> (1,5) would touch no cell of the cluster.
        assert!(is_vetoed(seen.get(&site(&state, 1 + ox, 5 + oy))));
        for (x, y) in [(2, 2), (3, 4), (4, 4)] {
            assert_veto_matches_brute_force(&state, x + ox, y + oy);
        }

        // A ring of side 4 around a 2x2 hole, and the same ring with a gap.
        let ring: Vec<(i32, i32)> = (2..6)
            .flat_map(|x| (2..6).map(move |y| (x, y)))
            .filter(|&(x, y)| x == 2 || y == 2 || x == 5 || y == 5)
            .collect();
        let ring = at(&ring);
        let state = hand_built(12, boundary, &ring, zero);
        // (3,2) -> (2,1) keeps touching only (2,2): the ring stays joined the
        // long way round, so the move is allowed although it looks locally
        // like a split.
        let seen = assert_veto_matches_brute_force(&state, 3 + ox, 2 + oy);
        assert!(is_rolled(seen.get(&site(&state, 2 + ox, 1 + oy))));
        // The corner (2,2) -> (1,1) breaks off.
        let seen = assert_veto_matches_brute_force(&state, 2 + ox, 2 + oy);
        assert!(is_vetoed(seen.get(&site(&state, 1 + ox, 1 + oy))));
        let gap: Vec<(i32, i32)> = ring
            .iter()
            .copied()
            .filter(|&p| p != (4 + ox, 5 + oy))
            .collect();
        let state = hand_built(12, boundary, &gap, zero);
        // With the gap, the same move (3,2) -> (2,1) splits the C-shape.
        let seen = assert_veto_matches_brute_force(&state, 3 + ox, 2 + oy);
        assert!(is_vetoed(seen.get(&site(&state, 2 + ox, 1 + oy))));
        for &(x, y) in &gap {
            assert_veto_matches_brute_force(&state, x, y);
        }
    }
}

#[test]
fn a_cluster_of_size_n_c_never_translates() {
    let params = Params {
        n_c: CriticalSize::Finite(5),
        mu: 1.0,
        beta: 0.05,
        ..Params::default()
    };
    let physics = Model::new(&params);
    let mut rng = SimRng::seed_from_u64(11);
    let translations = |n: usize, rng: &mut SimRng| {
        let sweep = (0..20_000)
            .filter(|_| physics.decide_sweep(n, rng) == Decision::Translate)
            .count();
        let event = (0..20_000)
            .filter(|_| physics.decide_event(n, rng) == Decision::Translate)
            .count();
        (sweep, event)
    };
    for n in [5, 6, 50, 2000] {
        assert_eq!(translations(n, &mut rng), (0, 0), "n = {n} >= n_c");
    }
    // Just below n_c they do translate (P_m = 1/4): the draws can tell.
    let (sweep, event) = translations(4, &mut rng);
    assert!(sweep > 4000 && event > 10_000, "{sweep} {event}");
    // n_c = 1: not even single cells move.
    let still = Model::new(&Params {
        n_c: CriticalSize::Finite(1),
        ..params.clone()
    });
    assert!((0..20_000).all(|_| still.decide_sweep(1, &mut rng) == Decision::Stay));

    // Through every engine: a plus-shaped cluster of 5 (and a 4-cell one,
    // which does translate) never translates in 400 sweeps.
    let cells = [
        (3, 3),
        (2, 3),
        (4, 3),
        (3, 2),
        (3, 4),
        (20, 20),
        (21, 20),
        (20, 21),
        (21, 21),
    ];
    for config in CONFIGS {
        let mut state = hand_built(40, Boundary::Periodic, &cells, |p| {
            p.n_c = CriticalSize::Finite(5);
            p.beta = 0.05;
            p.eps = [0.0; 3];
        });
        let kind = config.apply(&mut state.params);
        let engine = AnyEngine::new(kind, &state, 0.0);
        let mut sim = Simulation {
            state,
            rng: SimRng::seed_from_u64(3),
            engine,
        };
        let (mut big, mut small_moves) = (0, 0);
        sim.advance_with(400.0, &mut |_, action| {
            let translated = matches!(action.outcome, Outcome::Moved { .. } | Outcome::Blocked);
            if action.size >= 5 {
                assert!(!translated, "{config:?}: {action:?}");
                big += 1;
            } else if translated {
                small_moves += 1;
            }
            ControlFlow::Continue(())
        });
        assert!(
            big > 50 && small_moves > 10,
            "{config:?}: {big} actions of the big one, {small_moves} moves"
        );
        check_state(&sim.state).unwrap();
    }
}

#[test]
fn a_translation_touching_two_clusters_merges_all_three() {
    // Mover M = (4,5),(5,5); B = (7,3),(7,4),(8,4); C = (7,6),(8,6).
    // M moving by (1,0) touches B at (7,4) and C at (7,6).
    let cells = [(4, 5), (5, 5), (7, 3), (7, 4), (8, 4), (7, 6), (8, 6)];
    for boundary in [Boundary::Periodic, Boundary::Walls] {
        let state = hand_built(12, boundary, &cells, |p| p.n_c = CriticalSize::Infinite);
        let (m, b, c) = (
            state.clusters.cluster_of(0),
            state.clusters.cluster_of(2),
            state.clusters.cluster_of(5),
        );
        assert_eq!(state.clusters.count(), 3);
        let mut directions = BTreeSet::new();
        for seed in 0..200 {
            let mut s = state.clone();
            let action = act(
                &mut s,
                m,
                None,
                Decision::Translate,
                &mut SimRng::seed_from_u64(seed),
            );
            check_action(&state, &s, &action, EngineKind::Sweep).unwrap();
            check_state(&s).unwrap();
            let Outcome::Moved { dir } = action.outcome else {
                panic!("{action:?}")
            };
            directions.insert(dir);
            if DIRS[dir as usize] == (1, 0) {
                assert_eq!(s.clusters.count(), 1);
                assert_eq!(action.merge.survivor, b, "the largest part survives");
                let absorbed: BTreeSet<u32> = action.merge.absorbed.iter().copied().collect();
                assert_eq!(absorbed, BTreeSet::from([m, c]));
                assert_eq!(s.clusters.size(b), 7);
                assert_eq!(s.counters.merges, 2);
            }
        }
        assert_eq!(directions.len(), 8, "all directions drawn");
    }
    // The same with a roll: (5,5) of M = (5,4),(5,5) rolling to (6,5) joins
    // B = (7,3),(7,4) and C = (7,6).
    let cells = [(5, 4), (5, 5), (7, 3), (7, 4), (7, 6)];
    let state = hand_built(12, Boundary::Periodic, &cells, |p| {
        p.eps = [0.0; 3];
        p.beta = 1.0;
    });
    let seen = roll_outcomes(&state, 5, 5);
    assert!(is_rolled(seen.get(&site(&state, 6, 5))));
    for seed in 0..300 {
        let mut s = state.clone();
        let action = act(
            &mut s,
            0,
            Some(1),
            Decision::Roll,
            &mut SimRng::seed_from_u64(seed),
        );
        let (from, target) = (state.clusters.site_of(1), site(&state, 6, 5));
        let dir = DIRS
            .iter()
            .position(|&d| d == state.lattice.delta(from, target))
            .unwrap() as u8;
        if action.outcome
            == (Outcome::Rolled {
                cell: 1,
                from,
                target,
                dir,
            })
        {
            assert_eq!((s.clusters.count(), action.merge.absorbed.len()), (1, 2));
            assert_eq!(s.clusters.size(action.merge.survivor), 5);
            return;
        }
    }
    unreachable!("the roll to (6,5) was drawn above");
}

/// Directions drawn by `draws` translations of the cluster of cell 0, each
/// on a fresh copy, with their counts.
fn translation_directions(state: &State, draws: usize) -> BTreeMap<(i32, i32), usize> {
    let mut rng = SimRng::seed_from_u64(2024);
    let id = state.clusters.cluster_of(0);
    let mut counts = BTreeMap::new();
    for _ in 0..draws {
        let mut s = state.clone();
        let action = act(&mut s, id, None, Decision::Translate, &mut rng);
        check_action(state, &s, &action, EngineKind::Sweep).unwrap();
        check_state(&s).unwrap();
        let key = match action.outcome {
            Outcome::Moved { dir } => DIRS[dir as usize],
            Outcome::Blocked => (0, 0),
            other => panic!("{other:?}"),
        };
        *counts.entry(key).or_insert(0) += 1;
    }
    counts
}

#[test]
fn at_walls_a_cluster_picks_only_the_allowed_directions() {
    let l = 8;
    let shapes: [Vec<(i32, i32)>; 6] = [
        vec![(0, 0), (1, 0), (0, 1)],
        vec![(7, 7), (6, 7), (7, 6)],
        vec![(0, 7), (0, 6)],
        vec![(7, 0)],
        vec![(3, 0), (4, 0)],
        (0..8).map(|x| (x, 3)).collect(),
    ];
    for cells in shapes {
        let state = hand_built(l, Boundary::Walls, &cells, |p| {
            p.n_c = CriticalSize::Infinite
        });
        // Allowed: every cell stays inside.
        let inside = |(dx, dy): (i32, i32)| {
            cells
                .iter()
                .all(|&(x, y)| (0..8).contains(&(x + dx)) && (0..8).contains(&(y + dy)))
        };
        let allowed: BTreeSet<(i32, i32)> = DIRS.iter().copied().filter(|&d| inside(d)).collect();
        let draws = 200 * allowed.len();
        let counts = translation_directions(&state, draws);
        assert_eq!(
            counts.keys().copied().collect::<BTreeSet<_>>(),
            allowed,
            "{cells:?}"
        );
        // Uniform among the allowed ones: each about 200 (sd about 13).
        for (d, &k) in &counts {
            assert!(
                (140..=260).contains(&k),
                "{cells:?}: {d:?} drawn {k} times of {draws}"
            );
        }
        // On the torus the same cluster uses all eight.
        let torus = hand_built(l, Boundary::Periodic, &cells, |p| {
            p.n_c = CriticalSize::Infinite
        });
        assert_eq!(translation_directions(&torus, 400).len(), 8);
    }
    // A cluster reaching all four walls cannot translate at all.
    let cross: Vec<(i32, i32)> = (0..8)
        .map(|x| (x, 3))
        .chain((0..8).filter(|&y| y != 3).map(|y| (3, y)))
        .collect();
    let state = hand_built(l, Boundary::Walls, &cross, |p| {
        p.n_c = CriticalSize::Infinite
    });
    let counts = translation_directions(&state, 50);
    assert_eq!(counts, BTreeMap::from([((0, 0), 50)]), "blocked every time");
}

// ---------------------------------------------------------------------------
// Reproducibility.

fn small_run(seed: u64) -> Params {
    Params {
        l: 20,
        n0: 60,
        beta: 0.2,
        n_c: CriticalSize::Finite(6),
        t_max: 100,
        seed,
        ..Params::default()
    }
}

/// Cell positions and counters after `small_run(seed)`.
fn trajectory_end(config: Config, seed: u64) -> (Vec<u32>, cellagg::model::state::Counters) {
    let mut params = small_run(seed);
    let kind = config.apply(&mut params);
    let mut sim = Simulation::new(&params, kind).unwrap();
    sim.advance(params.t_max as f64);
    (sim.state.clusters.cell_sites().to_vec(), sim.state.counters)
}

#[test]
fn same_seed_same_trajectory_different_seed_different() {
    for config in CONFIGS {
        let a = trajectory_end(config, 7);
        assert!(a.1.moves > 0 && a.1.rolls > 0, "{config:?}: {:?}", a.1);
        assert_eq!(a, trajectory_end(config, 7), "{config:?}");
        assert_ne!(a.0, trajectory_end(config, 8).0, "{config:?}");
    }
}

/// A fresh folder for one test, removed when the test passes.
fn temp_dir(name: &str) -> Scratch {
    Scratch::new("core", name)
}

/// `cellagg run` with a small system; returns the bytes of timeseries.csv.
fn run_binary(engine: &str, seed: u64, dir: &std::path::Path) -> Vec<u8> {
    let out = dir.join(format!(
        "{engine}-{seed}-{}",
        std::fs::read_dir(dir).unwrap().count()
    ));
    let status = std::process::Command::new(env!("CARGO_BIN_EXE_cellagg"))
        .args([
            "run",
            "--engine",
            engine,
            "--seed",
            &seed.to_string(),
            "--t-max",
            "300",
        ])
        .args([
            "--set",
            "L=30",
            "--set",
            "n0=90",
            "--samples",
            "lin:10",
            "--quiet",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        status.status.success(),
        "{}",
        String::from_utf8_lossy(&status.stderr)
    );
    std::fs::read(out.join("timeseries.csv")).unwrap()
}

#[test]
fn binary_same_seed_same_bytes_different_seed_different() {
    let dir = temp_dir("repro");
    for engine in ["kmc", "sweep"] {
        let a = run_binary(engine, 5, &dir);
        assert!(
            a.len() > 500 && a.starts_with(b"t,clusters"),
            "{engine}: {}",
            String::from_utf8_lossy(&a)
        );
        assert_eq!(
            a,
            run_binary(engine, 5, &dir),
            "{engine}: same seed, different bytes"
        );
        assert_ne!(
            a,
            run_binary(engine, 6, &dir),
            "{engine}: different seeds, same bytes"
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
