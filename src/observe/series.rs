//! One row of `timeseries.csv` per sample time, and the writer of that file.
//!
//! A [`Sample`] is computed from the state alone, only at sample times, so
//! observables cost nothing between samples. Rows are written whole and
//! flushed one at a time: a killed run leaves every row up to its last
//! sample.
//!
//! Columns (INTERFACE.md names first, then additions), docs/model.md M9:
//! - `t, clusters, largest, energy, moves, rolls`: time, N(t), largest
//!   cluster, total pair energy, accepted translations and rolls.
//! - `aggregates`: number of aggregates (n >= n_c, or n >= n_min when n_c is
//!   `inf`; see [`super::census::is_aggregate`]).
//! - `area_perimeter, area_gyration, bonds, bonds_normalized`: means over the
//!   aggregates of A_P = P^2/(4 pi), A_g = 2 pi Rg^2, C_r and C_nr.
//! - `fractal_dimension`: D_ens, 1 / slope of ln Rg against ln n over all
//!   clusters with n >= n_min (not only aggregates; with the defaults
//!   n_min = n_c the sets coincide), with `fractal_dimension_se` and the
//!   number of clusters usable for it, `fractal_dimension_clusters` (the fit
//!   needs 3).
//! - `spanning`: aggregates left out of the geometric means because they wrap
//!   around the torus (M1). (A set of cells that is not Moore-connected,
//!   which only the validation suite's controls produce, is left out too and
//!   counted here.)
//! - `size, perimeter, radius_gyration, d_mr`: means over aggregates of n, P,
//!   Rg and D_mr.
//! - `*_all`: the same means over all clusters; `spanning_all` counts all
//!   flagged clusters.
//!
//! Geometric means (everything but `size`) run over the aggregates that are
//! neither spanning nor disconnected, and skip undefined per-cluster values
//! (C_nr of a single cell, D_mr of a cluster too small for its grid). A mean
//! over an empty set is NaN, written `NaN`; so is D_ens when its fit cannot
//! be made.

use super::census::{Grouped, Measured, for_each_cluster, is_aggregate};
use super::geometry::{ClusterShape, cluster_shape, fractal_dimension_ensemble};
use crate::model::lattice::Lattice;
use crate::model::params::Params;
use crate::model::state::State;
use serde::{Deserialize, Serialize};
use std::fs::{File, OpenOptions};
use std::io::{self, BufWriter, Write};
use std::path::Path;

/// Declares [`Sample`] (one row of `timeseries.csv`) and [`Column`] (its
/// columns but `t`) from one list, so that a column's name, type, order and
/// whether it may be undefined are written once.
macro_rules! columns {
    ($( $(#[doc = $doc:literal])* $variant:ident $field:ident: $ty:ty $(, $nan:ident)?; )*) => {
        /// The columns of `timeseries.csv` (INTERFACE.md, and the additions of
        /// the module docs). A flat record: every field is one numeric column.
        #[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
        pub struct Sample {
            /// Time in sweeps.
            pub t: u64,
            $( $(#[doc = $doc])* pub $field: $ty, )*
        }

        /// A column of `timeseries.csv` other than `t`, in file order.
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
        pub enum Column {
            $( $(#[doc = $doc])* $variant, )*
        }

        impl Column {
            /// Every column, in file order.
            pub const ALL: &'static [Column] = &[$(Column::$variant),*];

            /// The name in the file header (the field name of [`Sample`]).
            pub fn name(self) -> &'static str {
                match self {
                    $(Column::$variant => stringify!($field),)*
                }
            }

            /// Whether the column is NaN when its set of clusters is empty or
            /// its fit cannot be made (`ensemble.csv` gives each such column
            /// a count `<column>_n`).
            pub fn may_be_undefined(self) -> bool {
                match self {
                    $(Column::$variant => columns!(@nan $($nan)?),)*
                }
            }
        }

        impl Sample {
            /// The value of one column, as a number (counts converted).
            pub fn value(&self, column: Column) -> f64 {
                match column {
                    $(Column::$variant => self.$field as f64,)*
                }
            }
        }
    };
    (@nan nan) => { true };
    (@nan) => { false };
}

columns! {
    /// Number of clusters N(t).
    Clusters clusters: usize;
    /// Size of the largest cluster.
    Largest largest: usize;
    /// Total pair energy.
    Energy energy: f64;
    /// Accepted translations, cumulative.
    Moves moves: u64;
    /// Accepted rolls, cumulative.
    Rolls rolls: u64;
    /// Number of aggregates.
    Aggregates aggregates: usize;
    /// Mean A_P = P^2 / (4 pi) over aggregates.
    AreaPerimeter area_perimeter: f64, nan;
    /// Mean A_g = 2 pi Rg^2 over aggregates.
    AreaGyration area_gyration: f64, nan;
    /// Mean C_r (Moore contacts) over aggregates.
    Bonds bonds: f64, nan;
    /// Mean C_nr = C_r / (n - 1) over aggregates.
    BondsNormalized bonds_normalized: f64, nan;
    /// D_ens from ln Rg against ln n over the clusters with n >= n_min.
    FractalDimension fractal_dimension: f64, nan;
    /// Aggregates left out of geometric means (spanning or disconnected).
    Spanning spanning: usize;
    /// Standard error of `fractal_dimension`.
    FractalDimensionSe fractal_dimension_se: f64, nan;
    /// Clusters usable for `fractal_dimension` (n >= n_min, finite Rg > 0).
    FractalDimensionClusters fractal_dimension_clusters: usize;
    /// Mean aggregate size (cells), spanning aggregates included.
    Size size: f64, nan;
    /// Mean perimeter P over aggregates.
    Perimeter perimeter: f64, nan;
    /// Mean radius of gyration Rg over aggregates.
    RadiusGyration radius_gyration: f64, nan;
    /// Mean mass-radius dimension D_mr over aggregates.
    DMr d_mr: f64, nan;
    /// Mean A_P over all clusters.
    AreaPerimeterAll area_perimeter_all: f64, nan;
    /// Mean A_g over all clusters.
    AreaGyrationAll area_gyration_all: f64, nan;
    /// Mean C_r over all clusters.
    BondsAll bonds_all: f64, nan;
    /// Mean C_nr over all clusters with n >= 2.
    BondsNormalizedAll bonds_normalized_all: f64, nan;
    /// Clusters left out of geometric means (spanning or disconnected).
    SpanningAll spanning_all: usize;
    /// Mean cluster size, n0 / N.
    SizeAll size_all: f64;
    /// Mean perimeter over all clusters.
    PerimeterAll perimeter_all: f64, nan;
    /// Mean Rg over all clusters.
    RadiusGyrationAll radius_gyration_all: f64, nan;
    /// Mean D_mr over the clusters where it is defined.
    DMrAll d_mr_all: f64, nan;
}

impl std::fmt::Display for Column {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Column {
    type Err = String;
    fn from_str(s: &str) -> Result<Column, String> {
        Column::ALL
            .iter()
            .copied()
            .find(|c| c.name() == s)
            .ok_or_else(|| format!("{s:?} is not a column of timeseries.csv"))
    }
}

impl Sample {
    /// Every column but `t` with its value, in file order.
    pub fn values(&self) -> impl Iterator<Item = (Column, f64)> + '_ {
        Column::ALL.iter().map(|&c| (c, self.value(c)))
    }
}

/// A running mean of finite values (NaN when there are none).
#[derive(Default, Clone, Copy)]
struct Mean {
    sum: f64,
    k: usize,
}

impl Mean {
    #[inline]
    fn add(&mut self, v: f64) {
        if v.is_finite() {
            self.sum += v;
            self.k += 1;
        }
    }

    fn get(self) -> f64 {
        if self.k == 0 {
            f64::NAN
        } else {
            self.sum / self.k as f64
        }
    }
}

/// Sums over one set of clusters, accumulated in one pass; integer
/// quantities are summed exactly.
#[derive(Default)]
struct Means {
    /// Clusters in the set, and those left out of geometric means.
    count: usize,
    flagged: usize,
    /// Sum of n over the whole set.
    size: u64,
    /// Clusters in the geometric means, and their sums of P, P^2, C_r, Rg
    /// and Rg^2.
    embedded: usize,
    perimeter: u64,
    perimeter2: u64,
    bonds: u64,
    rg: f64,
    rg2: f64,
    /// Means of values that may be undefined for some clusters.
    bonds_normalized: Mean,
    d_mr: Mean,
}

impl Means {
    #[inline]
    fn add(&mut self, s: &ClusterShape) {
        self.count += 1;
        self.size += s.n as u64;
        if !s.embedded() {
            self.flagged += 1;
            return;
        }
        let p = s.perimeter as u64;
        self.embedded += 1;
        self.perimeter += p;
        self.perimeter2 += p * p;
        self.bonds += s.bonds as u64;
        self.rg += s.rg;
        self.rg2 += s.rg2;
        self.bonds_normalized.add(s.bonds_normalized);
        self.d_mr.add(s.d_mr);
    }

    /// `sum / k`, NaN for k = 0.
    fn over(sum: f64, k: usize) -> f64 {
        if k == 0 { f64::NAN } else { sum / k as f64 }
    }

    fn size(&self) -> f64 {
        Self::over(self.size as f64, self.count)
    }

    fn perimeter(&self) -> f64 {
        Self::over(self.perimeter as f64, self.embedded)
    }

    /// Mean A_P = P^2 / (4 pi).
    fn area_perimeter(&self) -> f64 {
        Self::over(self.perimeter2 as f64, self.embedded) / (4.0 * std::f64::consts::PI)
    }

    /// Mean A_g = 2 pi Rg^2.
    fn area_gyration(&self) -> f64 {
        2.0 * std::f64::consts::PI * Self::over(self.rg2, self.embedded)
    }

    fn bonds(&self) -> f64 {
        Self::over(self.bonds as f64, self.embedded)
    }

    fn radius_gyration(&self) -> f64 {
        Self::over(self.rg, self.embedded)
    }
}

impl Sample {
    /// The observables of `state` at sample time `t`. O(n0 log n0); see
    /// [`super::census`].
    pub fn of(state: &State, t: u64) -> Sample {
        let mut acc = Accumulator::new(state.params.n_min);
        for_each_cluster(state, |m| acc.add(&m));
        acc.sample(&Scalars::of(state), t)
    }

    /// The observables of `state` at time `t` from its already computed
    /// census (so that observers sharing a sample time measure once).
    pub fn from_census(state: &State, t: u64, all: &[Measured]) -> Sample {
        let mut acc = Accumulator::new(state.params.n_min);
        for m in all {
            acc.add(m);
        }
        acc.sample(&Scalars::of(state), t)
    }
}

/// The columns of a sample that are read off the state, not measured.
#[derive(Clone, Copy, Debug)]
struct Scalars {
    clusters: usize,
    largest: usize,
    energy: f64,
    moves: u64,
    rolls: u64,
}

impl Scalars {
    fn of(state: &State) -> Scalars {
        Scalars {
            clusters: state.clusters.count(),
            largest: state.largest(),
            energy: state.energy.total(),
            moves: state.counters.moves,
            rolls: state.counters.rolls,
        }
    }
}

/// All that the [`Sample`] of a state at time t reads, copied out of the
/// state: the sites of the cells, cluster by cluster in increasing id (as
/// a census groups them), the lattice's geometry, the parameters and a few
/// counts. Taking a frame costs O(cells + ids); [`Frame::sample`] then
/// measures it, later and possibly on another thread, while the simulation
/// goes on, and gives the same row as [`Sample::of`] at the time it was
/// taken (the clusters are added up in the same order).
///
/// A frame is 4 bytes per cell: the first site of each cluster carries
/// `FIRST` (sites are below 2^31, `MAX_L`^2), instead of an array of
/// cluster ends, which would be 4 more bytes per cluster id.
#[derive(Debug)]
pub struct Frame {
    t: u64,
    lattice: Lattice,
    params: Params,
    sites: Vec<u32>,
    scalars: Scalars,
}

/// The mark of a cluster's first site in [`Frame`].
const FIRST: u32 = 1 << 31;

impl Frame {
    /// The frame of `state` at time `t`.
    pub fn take(state: &State, t: u64) -> Frame {
        const _: () =
            assert!(crate::model::params::MAX_L * crate::model::params::MAX_L < FIRST as usize);
        let sites = Grouped::of(state).into_marked(FIRST);
        Frame {
            t,
            lattice: state.lattice.clone(),
            params: state.params.clone(),
            sites,
            scalars: Scalars::of(state),
        }
    }

    /// The sample of the frame's state. O(n0 log n0).
    pub fn sample(mut self) -> Sample {
        let mut acc = Accumulator::new(self.params.n_min);
        let sites = &mut self.sites;
        let mut begin = 0;
        while begin < sites.len() {
            sites[begin] &= !FIRST;
            let n = 1 + sites[begin + 1..]
                .iter()
                .position(|&s| s & FIRST != 0)
                .unwrap_or(sites.len() - begin - 1);
            let shape = cluster_shape(&self.lattice, &sites[begin..begin + n]);
            acc.add_shape(&shape, is_aggregate(&self.params, n));
            begin += n;
        }
        acc.sample(&self.scalars, self.t)
    }
}

/// The running sums of one sample over the clusters of a census.
#[derive(Default)]
struct Accumulator {
    aggregates: Means,
    all: Means,
    /// `(n, Rg)` of the clusters usable for D_ens.
    points: Vec<(usize, f64)>,
    n_min: usize,
}

impl Accumulator {
    fn new(n_min: usize) -> Self {
        Accumulator {
            n_min,
            ..Accumulator::default()
        }
    }

    fn add(&mut self, m: &Measured) {
        self.add_shape(&m.shape, m.aggregate);
    }

    fn add_shape(&mut self, shape: &ClusterShape, aggregate: bool) {
        self.all.add(shape);
        if aggregate {
            self.aggregates.add(shape);
        }
        if shape.n >= self.n_min && shape.rg.is_finite() && shape.rg > 0.0 {
            self.points.push((shape.n, shape.rg));
        }
    }

    fn sample(&self, scalars: &Scalars, t: u64) -> Sample {
        let (a, b, points) = (&self.aggregates, &self.all, &self.points);
        let usable = points.len();
        let dim = fractal_dimension_ensemble(points, self.n_min);
        Sample {
            t,
            clusters: scalars.clusters,
            largest: scalars.largest,
            energy: scalars.energy,
            moves: scalars.moves,
            rolls: scalars.rolls,
            aggregates: a.count,
            area_perimeter: a.area_perimeter(),
            area_gyration: a.area_gyration(),
            bonds: a.bonds(),
            bonds_normalized: a.bonds_normalized.get(),
            fractal_dimension: dim.map_or(f64::NAN, |d| d.d),
            spanning: a.flagged,
            fractal_dimension_se: dim.map_or(f64::NAN, |d| d.d_se),
            fractal_dimension_clusters: usable,
            size: a.size(),
            perimeter: a.perimeter(),
            radius_gyration: a.radius_gyration(),
            d_mr: a.d_mr.get(),
            area_perimeter_all: b.area_perimeter(),
            area_gyration_all: b.area_gyration(),
            bonds_all: b.bonds(),
            bonds_normalized_all: b.bonds_normalized.get(),
            spanning_all: b.flagged,
            size_all: b.size(),
            perimeter_all: b.perimeter(),
            radius_gyration_all: b.radius_gyration(),
            d_mr_all: b.d_mr.get(),
        }
    }
}

/// Appends rows to a CSV file, header first when the file is new.
pub struct CsvSeries {
    out: BufWriter<File>,
    header_written: bool,
}

impl CsvSeries {
    /// Creates (truncates) `path`.
    pub fn create(path: &Path) -> io::Result<CsvSeries> {
        Ok(CsvSeries {
            out: BufWriter::new(File::create(path)?),
            header_written: false,
        })
    }

    /// Opens `path` for appending; the header is written only if the file is
    /// empty.
    pub fn append(path: &Path) -> io::Result<CsvSeries> {
        let file = OpenOptions::new().create(true).append(true).open(path)?;
        let header_written = file.metadata()?.len() > 0;
        Ok(CsvSeries {
            out: BufWriter::new(file),
            header_written,
        })
    }

    /// Writes one row (and the header before the first) and flushes it.
    pub fn write<T: Serialize>(&mut self, row: &T) -> io::Result<()> {
        let mut w = csv::WriterBuilder::new()
            .has_headers(!self.header_written)
            .from_writer(Vec::new());
        w.serialize(row).map_err(io::Error::other)?;
        let bytes = w
            .into_inner()
            .map_err(|e| io::Error::other(e.to_string()))?;
        self.header_written = true;
        self.out.write_all(&bytes)?;
        self.out.flush()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::lattice::Lattice;
    use crate::model::params::{Boundary, CriticalSize, Params};
    use std::f64::consts::PI;

    fn state(l: usize, cells: &[(i32, i32)]) -> State {
        let params = Params {
            l,
            n0: cells.len(),
            n_c: CriticalSize::Finite(10),
            ..Params::default()
        };
        let lattice = Lattice::new(l, Boundary::Periodic);
        let sites: Vec<u32> = cells.iter().map(|&(x, y)| lattice.site(x, y)).collect();
        State::from_sites(params, lattice, &sites)
    }

    #[test]
    fn hand_built_means() {
        // Aggregates: a straight chain of 10 (P = 22, C_r = 9, Rg^2 = 99/12)
        // and a ring of 20 around the torus of side 20 (spanning). Mobile: a
        // single cell and a pair.
        let mut cells: Vec<(i32, i32)> = (0..10).map(|x| (x, 2)).collect();
        cells.extend((0..20).map(|x| (x, 10)));
        cells.extend([(15, 15), (3, 16), (4, 16)]);
        let s = Sample::of(&state(20, &cells), 7);
        assert_eq!((s.t, s.clusters, s.largest, s.aggregates), (7, 4, 20, 2));
        assert_eq!((s.spanning, s.spanning_all), (1, 1));
        assert_eq!(s.size, 15.0);
        assert_eq!(s.perimeter, 22.0);
        assert_eq!(s.bonds, 9.0);
        assert_eq!(s.bonds_normalized, 1.0);
        assert!((s.area_perimeter - 22.0 * 22.0 / (4.0 * PI)).abs() < 1e-12);
        assert!((s.radius_gyration - (99.0f64 / 12.0).sqrt()).abs() < 1e-12);
        assert!((s.area_gyration - 2.0 * PI * 99.0 / 12.0).abs() < 1e-12);
        // All clusters: the chain, the single cell (P = 4, C_r = 0, Rg = 0)
        // and the pair (P = 6, C_r = 1, Rg = 1/2).
        assert_eq!(s.perimeter_all, (22.0 + 4.0 + 6.0) / 3.0);
        assert_eq!(s.bonds_all, (9.0 + 0.0 + 1.0) / 3.0);
        assert_eq!(s.bonds_normalized_all, 1.0);
        assert_eq!(s.size_all, 33.0 / 4.0);
        assert!((s.radius_gyration_all - ((99.0f64 / 12.0).sqrt() + 0.5) / 3.0).abs() < 1e-12);
        // Only the chain has n >= n_min with a finite Rg: no D_ens.
        assert_eq!(s.fractal_dimension_clusters, 1);
        assert!(s.fractal_dimension.is_nan() && s.fractal_dimension_se.is_nan());
    }

    /// The columns are the CSV header, in order, and every column that can
    /// be NaN is flagged `may_be_undefined`.
    #[test]
    fn undefined_columns_are_listed() {
        let empty = Sample::of(&state(20, &[(1, 1)]), 0);
        let mut w = csv::Writer::from_writer(Vec::new());
        w.serialize(&empty).unwrap();
        let text = String::from_utf8(w.into_inner().unwrap()).unwrap();
        let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
        let names: Vec<&str> = Column::ALL.iter().map(|c| c.name()).collect();
        assert_eq!(header[0], "t");
        assert_eq!(header[1..], names[..]);
        assert_eq!("rolls".parse::<Column>(), Ok(Column::Rolls));
        assert!("t".parse::<Column>().is_err());
        // A ring around the torus alone: every geometric mean is empty.
        let ring: Vec<(i32, i32)> = (0..20).map(|x| (x, 3)).collect();
        for s in [empty, Sample::of(&state(20, &ring), 0)] {
            for (column, v) in s.values() {
                assert!(v.is_finite() || column.may_be_undefined(), "{column}");
            }
        }
    }

    #[test]
    fn no_aggregates_gives_nan_means() {
        let s = Sample::of(&state(20, &[(1, 1), (5, 5), (6, 5)]), 0);
        assert_eq!(s.aggregates, 0);
        for v in [
            s.area_perimeter,
            s.area_gyration,
            s.bonds,
            s.bonds_normalized,
            s.size,
            s.d_mr,
        ] {
            assert!(v.is_nan());
        }
        assert!(s.bonds_all.is_finite());
        let mut w = csv::Writer::from_writer(Vec::new());
        w.serialize(&s).unwrap();
        let text = String::from_utf8(w.into_inner().unwrap()).unwrap();
        assert!(text.contains(",NaN,"), "{text}");
    }
}
