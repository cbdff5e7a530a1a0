//! What the suite compares: the columns of
//! [`Sample`](crate::observe::series::Sample) tested at each sample
//! time, at the distribution times and at fixed numbers of accepted actions,
//! and the bounds of the bounded comparisons.
//!
//! Columns are typed ([`Column`]); their names appear only in reports.
//! Cost: constants, and O(1) per [`event_values`] call.

use crate::model::state::State;
use crate::observe::series::Column;
use serde::Serialize;

/// Observables whose per-replica distributions are compared at the
/// distribution times (Anderson-Darling, with Kolmogorov-Smirnov beside it).
pub const DIST_OBSERVABLES: [Column; 7] = [
    Column::Clusters,
    Column::Largest,
    Column::Energy,
    Column::AreaPerimeter,
    Column::AreaGyration,
    Column::Bonds,
    Column::BondsNormalized,
];

/// Event counts, whose distributions are compared only in slow-clock cases.
pub const CLOCK_OBSERVABLES: [Column; 2] = [Column::Moves, Column::Rolls];

/// Observables whose means are compared at every sample time: those of the
/// distribution tests, then the event counts.
pub const MEAN_OBSERVABLES: [Column; 9] = concat(DIST_OBSERVABLES, CLOCK_OBSERVABLES);

/// `a` followed by `b` (`N` = `A + B`, checked at compile time).
const fn concat<const A: usize, const B: usize, const N: usize>(
    a: [Column; A],
    b: [Column; B],
) -> [Column; N] {
    assert!(A + B == N, "the lengths add up");
    let mut out = [Column::Clusters; N];
    let mut i = 0;
    while i < N {
        out[i] = if i < A { a[i] } else { b[i - A] };
        i += 1;
    }
    out
}

/// Observables recorded at fixed numbers of accepted actions: those the
/// state holds without a census, so that the per-action callback that
/// records them ([`event_values`]) stays O(1).
pub const EVENT_OBSERVABLES: [Column; 3] = [Column::Clusters, Column::Largest, Column::Energy];

/// The values of [`EVENT_OBSERVABLES`] in `state`, in that order (equal to
/// those of [`Sample::of`](crate::observe::series::Sample::of), without its
/// census).
pub fn event_values(state: &State) -> [f64; 3] {
    [
        state.clusters.count() as f64,
        state.largest() as f64,
        state.energy.total(),
    ]
}

/// Cumulative counts: they keep the by-construction difference of the first
/// sweeps forever, so bounded comparisons hold them to their bound only,
/// without an equality test.
pub const CUMULATIVE: [Column; 2] = [Column::Moves, Column::Rolls];

/// The bound on one observable's relative difference of means in a bounded
/// comparison, applied at every sample time t >= `from`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Bound {
    /// The column (serialized as its name).
    #[serde(serialize_with = "column_name")]
    pub observable: Column,
    /// Largest allowed |relative difference of means|.
    pub bound: f64,
    /// First sample time (sweeps) it applies to.
    pub from: u64,
}

/// Serializes a column as its name in `timeseries.csv`.
pub fn column_name<S: serde::Serializer>(column: &Column, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_str(column.name())
}

const fn bound(observable: Column, bound: f64, from: u64) -> Bound {
    Bound {
        observable,
        bound,
        from,
    }
}

/// Bounds of the bounded comparisons (kmc against the `cells` or `clusters`
/// order). Measured by the full suite at L = 200, 100 + 100 replicas
/// (validation/README.md), as largest |difference| (its standard error):
/// N(t) 1.03% (0.25%) at t = 10, energy 2.4% (1.0%) but at most 0.35% beyond
/// two standard errors, moves 1.02% (0.26%), all under 1% beyond their
/// noise; the largest cluster, an extreme value, 7.8% (2.4%); the rolls, a
/// cumulative count of a rare early event, 12% (4%) at t = 10 and under 1%
/// beyond their noise from t = 100. The area and bond observables (M9) are
/// not measured yet: their bounds are provisional.
pub const BOUNDS: [Bound; 9] = [
    bound(Column::Clusters, 0.02, 10),
    bound(Column::Largest, 0.10, 10),
    bound(Column::Energy, 0.02, 10),
    bound(Column::AreaPerimeter, 0.05, 100),
    bound(Column::AreaGyration, 0.05, 100),
    bound(Column::Bonds, 0.05, 100),
    bound(Column::BondsNormalized, 0.02, 100),
    bound(Column::Moves, 0.02, 10),
    bound(Column::Rolls, 0.05, 100),
];

/// The bound of `column`, if it has one.
pub fn bound_of(column: Column) -> Option<&'static Bound> {
    BOUNDS.iter().find(|b| b.observable == column)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::Simulation;
    use crate::engine::kmc::Kmc;
    use crate::model::params::Params;
    use crate::observe::series::Sample;
    use std::ops::ControlFlow;

    /// The per-action values are those of the full sample, along a run.
    #[test]
    fn event_values_are_the_sample_columns() {
        let params = Params {
            l: 30,
            n0: 90,
            t_max: 20,
            ..Params::default()
        };
        let mut sim = Simulation::replica_with(&params, 0, |s| Kmc::new(s, 0.0)).unwrap();
        let mut checked = 0;
        sim.advance_with(20.0, &mut |state, _| {
            let sample = Sample::of(state, 0);
            let values = event_values(state);
            for (column, v) in EVENT_OBSERVABLES.iter().zip(values) {
                assert_eq!(sample.value(*column), v, "{column}");
            }
            checked += 1;
            ControlFlow::Continue(())
        });
        assert!(checked > 10, "{checked} actions");
    }

    #[test]
    fn every_bound_is_a_compared_mean() {
        for b in BOUNDS {
            assert!(MEAN_OBSERVABLES.contains(&b.observable), "{}", b.observable);
            assert_eq!(bound_of(b.observable), Some(&b));
        }
        for c in CUMULATIVE {
            assert!(bound_of(c).is_some(), "{c} is held to a bound");
        }
        let json = serde_json::to_value(BOUNDS[0]).unwrap();
        assert_eq!(json["observable"], "clusters");
    }
}
