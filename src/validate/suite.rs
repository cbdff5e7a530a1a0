//! The suite's definitions: what agreement each comparison expects, the
//! cases (parameter sets and what is compared on them), and the two
//! matrices, [`quick`] and [`full`].
//!
//! A case's name is built from its parameters (`L50-rho0.05-beta0.05-nc10-
//! rings-periodic`), spelled as the parameters are in TOML. Cost: building a
//! suite is instant; [`Case::max_rate`] is O(n0).

use super::controls::{CONTROLS, Control};
use crate::engine::EngineKind;
use crate::model::params::{Boundary, CriticalSize, Neighbourhood, Order, Params};
use crate::model::rules::{Model, Physics};
use crate::observe::schedule::SampleSpec;
use serde::Serialize;

/// The exact event-driven engines, each compared with every reference of
/// every case. Both run on the same replica streams (`R..2R`): they are
/// compared with the sweep, not with each other.
pub const CANDIDATES: [EngineKind; 2] = [EngineKind::Kmc, EngineKind::KmcAttempts];

/// Largest event rate a(n) for which a case may compare the distributions of
/// event counts (see the module docs).
pub const SLOW_RATE: f64 = 0.1;

/// What agreement a comparison expects (module docs).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum Agreement {
    /// Same law at every time t >= 1 and every event count.
    Strict,
    /// Relative differences of means under [`super::BOUNDS`] from `t_bound` sweeps
    /// on, and the same law (equality tests) from `t_equal` sweeps on.
    Bounded {
        /// First sample time (sweeps) of the bound tests.
        t_bound: u64,
        /// First sample time (sweeps) of the equality tests.
        t_equal: u64,
    },
}

impl Agreement {
    /// First sample time of the equality tests.
    pub fn t_equal(&self) -> u64 {
        match self {
            Agreement::Strict => 1,
            Agreement::Bounded { t_equal, .. } => *t_equal,
        }
    }

    /// First sample time of the bound tests (`None` for strict).
    pub fn t_bound(&self) -> Option<u64> {
        match self {
            Agreement::Strict => None,
            Agreement::Bounded { t_bound, .. } => Some(*t_bound),
        }
    }
}

/// One parameter set and what is compared on it.
#[derive(Clone, Debug, Serialize)]
pub struct Case {
    /// Short unique name.
    pub name: String,
    /// Parameters (`order` is replaced by each of `orders`).
    pub params: Params,
    /// Sweep orders used as references, with the agreement expected.
    pub orders: Vec<(Order, Agreement)>,
    /// Replicas per ensemble.
    pub replicas: u64,
    /// Sample times per decade (log-spaced, [`SampleSpec::Log`]).
    pub per_decade: u32,
    /// Times (sweeps) of the distribution and size-distribution tests.
    pub dist_times: Vec<u64>,
    /// Accepted-action counts of the event-count comparisons, as multiples
    /// of n0.
    pub event_multiples: Vec<f64>,
    /// Whether the event counts' distributions are compared (slow clocks).
    pub clock_test: bool,
    /// Controls run through this case (against its strict references).
    pub controls: Vec<Control>,
}

impl Case {
    /// Sample times: log-spaced, plus the distribution times.
    pub fn times(&self) -> Vec<u64> {
        let mut t = SampleSpec::Log(self.per_decade).times(self.params.t_max);
        t.extend(
            self.dist_times
                .iter()
                .copied()
                .filter(|&d| d <= self.params.t_max),
        );
        t.sort_unstable();
        t.dedup();
        t
    }

    /// Accepted-action thresholds (distinct, >= 1).
    pub fn thresholds(&self) -> Vec<u64> {
        let mut k: Vec<u64> = self
            .event_multiples
            .iter()
            .map(|m| (m * self.params.n0 as f64).round().max(1.0) as u64)
            .collect();
        k.sort_unstable();
        k.dedup();
        k
    }

    /// Largest event rate a(n) over sizes 1..=n0 (M8).
    pub fn max_rate(&self) -> f64 {
        let physics = Model::new(&self.params);
        (1..=self.params.n0)
            .map(|n| physics.rate(n))
            .fold(0.0, f64::max)
    }

    /// A one-line description of the parameters.
    pub fn describe(&self) -> String {
        let p = &self.params;
        format!(
            "L={} n0={} (density {}) mu={} beta={} n_c={} {} {} t_max={}",
            p.l,
            p.n0,
            p.density(),
            p.mu,
            p.beta,
            p.n_c,
            p.neighbourhood,
            p.boundary,
            p.t_max
        )
    }
}

/// A whole suite.
#[derive(Clone, Debug, Serialize)]
pub struct Suite {
    /// `quick` or `full`.
    pub name: String,
    /// Family-wise error rate of the whole suite (faithful comparisons).
    pub alpha: f64,
    /// The cases.
    pub cases: Vec<Case>,
}

impl Suite {
    /// Number of faithful (engine against engine) comparisons.
    pub fn faithful_comparisons(&self) -> usize {
        CANDIDATES.len() * self.cases.iter().map(|c| c.orders.len()).sum::<usize>()
    }

    /// Holm level inside one comparison: alpha / faithful comparisons.
    pub fn alpha_comparison(&self) -> f64 {
        self.alpha / self.faithful_comparisons().max(1) as f64
    }

    /// Every case with `replicas` replicas per ensemble.
    pub fn with_replicas(mut self, replicas: u64) -> Suite {
        for c in &mut self.cases {
            c.replicas = replicas;
        }
        self
    }
}

/// Family-wise error rate of both suites.
pub const ALPHA: f64 = 0.01;

/// First time (sweeps) of any bound test of bounded comparisons.
pub const BOUND_FROM: u64 = 10;

/// First time (sweeps) of the equality tests of bounded comparisons.
pub const EQUAL_FROM: u64 = 100;

fn params(l: usize, density: f64, beta: f64, n_c: CriticalSize, t_max: u64, seed: u64) -> Params {
    let n0 = (density * (l * l) as f64).round() as usize;
    let p = Params {
        l,
        n0,
        beta,
        n_c,
        t_max,
        seed,
        ..Params::default()
    };
    p.validate().expect("suite parameters are valid");
    p
}

fn bounded() -> Agreement {
    Agreement::Bounded {
        t_bound: BOUND_FROM,
        t_equal: EQUAL_FROM,
    }
}

/// `L<L>-rho<density>-beta<beta>-nc<n_c>-<neighbourhood>-<boundary>`.
fn case_name(p: &Params) -> String {
    format!(
        "L{}-rho{}-beta{}-nc{}-{}-{}",
        p.l,
        p.density(),
        p.beta,
        p.n_c,
        p.neighbourhood,
        p.boundary
    )
}

/// The slow-clock case: mu = 0.05, beta = 0 and n_c = inf, so every rate
/// a(n) = mu/n <= [`SLOW_RATE`]; the event counts' distributions are
/// compared (module docs).
fn slow_clock_case(l: usize, replicas: u64, seed: u64) -> Case {
    let mut p = params(l, 0.05, 0.0, CriticalSize::Infinite, 100, seed);
    p.mu = 0.05;
    let case = Case {
        name: format!("{}-mu0.05-slow-clock", case_name(&p)),
        params: p,
        orders: vec![(Order::Random, Agreement::Strict)],
        replicas,
        per_decade: 5,
        dist_times: vec![3, 10, 30, 100],
        event_multiples: vec![0.25, 0.5, 1.0, 2.0],
        clock_test: true,
        controls: CONTROLS.to_vec(),
    };
    assert!(
        case.max_rate() <= SLOW_RATE,
        "the slow-clock case has slow clocks"
    );
    case
}

/// The quick subset: L = 50 at the paper's three densities, six cases, every
/// control through every strict comparison. A few minutes on 2 cores.
pub fn quick() -> Suite {
    let l = 50;
    let r = 400;
    let strict = || vec![(Order::Random, Agreement::Strict)];
    let mut cases = Vec::new();
    let mut add = |mut p: Params, orders: Vec<(Order, Agreement)>, dist: Vec<u64>, seed: u64| {
        p.seed = seed;
        cases.push(Case {
            name: case_name(&p),
            params: p,
            orders,
            replicas: r,
            per_decade: 5,
            dist_times: dist,
            event_multiples: vec![0.5, 1.0, 2.0, 4.0, 8.0],
            clock_test: false,
            controls: CONTROLS.to_vec(),
        });
    };
    let inf = CriticalSize::Infinite;
    let ten = CriticalSize::Finite(10);
    let mut both = strict();
    both.push((Order::Cells, bounded()));
    add(
        params(l, 0.05, 0.05, ten, 1000, 0),
        both,
        vec![10, 100, 1000],
        101,
    );
    let mut p = params(l, 0.025, 0.005, inf, 1000, 0);
    p.neighbourhood = Neighbourhood::Shells;
    p.boundary = Boundary::Walls;
    let mut both = strict();
    both.push((Order::Clusters, bounded()));
    add(p, both, vec![10, 100, 1000], 102);
    let mut p = params(l, 0.0125, 0.0005, ten, 1000, 0);
    p.boundary = Boundary::Walls;
    add(p, strict(), vec![10, 100, 1000], 103);
    let mut p = params(l, 0.05, 0.005, inf, 1000, 0);
    p.neighbourhood = Neighbourhood::Shells;
    add(p, vec![(Order::Cells, bounded())], vec![10, 100, 1000], 104);
    for c in &mut cases {
        if c.orders.iter().all(|(_, a)| *a != Agreement::Strict) {
            c.controls.clear();
        }
    }
    cases.push(slow_clock_case(l, r, 105));
    Suite {
        name: "quick".into(),
        alpha: ALPHA,
        cases,
    }
}

/// The full suite: the paper's lattice L = 200 and t_max = 4000, the whole
/// density x beta x n_c grid against the `random` and `cells` orders, the
/// `clusters` order, `shells` and `walls` at every density, and the controls.
pub fn full() -> Suite {
    let l = 200;
    let r = 100;
    let mut cases = Vec::new();
    let mut seed = 1000;
    let mut next_seed = || {
        seed += 1;
        seed
    };
    let ten = CriticalSize::Finite(10);
    let inf = CriticalSize::Infinite;
    for density in [0.0125, 0.025, 0.05] {
        for beta in [0.0005, 0.005, 0.05] {
            for n_c in [ten, inf] {
                let p = Params {
                    seed: next_seed(),
                    ..params(l, density, beta, n_c, 4000, 0)
                };
                // Controls where every wrong variant has an effect: rolls
                // matter (beta not tiny) and are not saturated (beta n < 1
                // for the small clusters), clusters of every size move.
                let controls = if beta == 0.005 && n_c == ten {
                    CONTROLS.to_vec()
                } else {
                    Vec::new()
                };
                cases.push(Case {
                    name: case_name(&p),
                    params: p,
                    orders: vec![
                        (Order::Random, Agreement::Strict),
                        (Order::Cells, bounded()),
                    ],
                    replicas: r,
                    per_decade: 5,
                    dist_times: vec![10, 100, 1000, 4000],
                    event_multiples: vec![0.5, 1.0, 2.0, 4.0, 8.0, 16.0],
                    clock_test: false,
                    controls,
                });
            }
        }
        // The other options at this density: shells, walls and the clusters
        // order, each against the random order and one bounded order.
        for (neighbourhood, boundary, order) in [
            (Neighbourhood::Shells, Boundary::Periodic, Order::Clusters),
            (Neighbourhood::Rings, Boundary::Walls, Order::Cells),
            (Neighbourhood::Shells, Boundary::Walls, Order::Clusters),
        ] {
            let p = Params {
                seed: next_seed(),
                neighbourhood,
                boundary,
                ..params(l, density, 0.05, ten, 4000, 0)
            };
            cases.push(Case {
                name: case_name(&p),
                params: p,
                orders: vec![(Order::Random, Agreement::Strict), (order, bounded())],
                replicas: r,
                per_decade: 5,
                dist_times: vec![10, 100, 1000, 4000],
                event_multiples: vec![0.5, 1.0, 2.0, 4.0, 8.0, 16.0],
                clock_test: false,
                controls: Vec::new(),
            });
        }
    }
    cases.push(slow_clock_case(l, 2 * r, next_seed()));
    Suite {
        name: "full".into(),
        alpha: ALPHA,
        cases,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn suites_are_well_formed() {
        for suite in [quick(), full()] {
            let mut names: Vec<&str> = suite.cases.iter().map(|c| c.name.as_str()).collect();
            names.sort_unstable();
            let n = names.len();
            names.dedup();
            assert_eq!(names.len(), n, "case names are unique");
            for c in &suite.cases {
                c.params.validate().unwrap();
                let t = c.times();
                assert_eq!(t[0], 0);
                assert!(c.dist_times.iter().all(|d| t.contains(d)));
                assert!(!c.orders.is_empty());
                if !c.controls.is_empty() {
                    assert!(c.orders.iter().any(|(_, a)| *a == Agreement::Strict));
                }
                if c.clock_test {
                    assert!(c.max_rate() <= SLOW_RATE);
                }
            }
            // Every control runs somewhere.
            for control in CONTROLS {
                assert!(suite.cases.iter().any(|c| c.controls.contains(&control)));
            }
        }
    }

    /// Case names and descriptions spell the parameters as TOML does (the
    /// enums' `Display` is their serde name).
    #[test]
    fn names_spell_parameters_as_toml_does() {
        let q = quick();
        assert_eq!(q.cases[0].name, "L50-rho0.05-beta0.05-nc10-rings-periodic");
        assert_eq!(
            q.cases[1].name,
            "L50-rho0.0252-beta0.005-ncinf-shells-walls"
        );
        assert_eq!(
            q.cases[0].describe(),
            "L=50 n0=125 (density 0.05) mu=1 beta=0.05 n_c=10 rings periodic t_max=1000"
        );
        let serde_name = |v: serde_json::Value| v.as_str().unwrap().to_string();
        for o in [Order::Cells, Order::Clusters, Order::Random] {
            assert_eq!(o.to_string(), serde_name(serde_json::to_value(o).unwrap()));
        }
        for n in [Neighbourhood::Rings, Neighbourhood::Shells] {
            assert_eq!(n.to_string(), serde_name(serde_json::to_value(n).unwrap()));
        }
        for b in [Boundary::Periodic, Boundary::Walls] {
            assert_eq!(b.to_string(), serde_name(serde_json::to_value(b).unwrap()));
        }
    }
}
