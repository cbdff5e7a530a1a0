//! Files of an output folder besides `run.json` and `timeseries.csv`: the
//! size distribution, per-cluster tables and lattice snapshots (the
//! observers that write them at sample times are in
//! [`crate::run::observers`]; the statistics of an ensemble in
//! [`crate::run::ensemble`]).
//!
//! Formats (all CSV files have a header row and are written through
//! [`crate::io::table`]; numbers use Rust's shortest round-trip formatting,
//! undefined values are `NaN`, flags are 0 or 1):
//! - `sizes.csv`: the size distribution, `t,size,count`, one row per cluster
//!   size present at each sample time (sizes increasing).
//! - `clusters-<t>.csv` (t in sweeps): one row per cluster at time t, in
//!   increasing id order: `id,size,aggregate,mobile,perimeter,radius_gyration,
//!   area_perimeter,area_gyration,bonds,bonds_normalized,d_mr,centroid_x,
//!   centroid_y,spanning` (centroid unwrapped and wrapped back into
//!   `[0, L)`; NaN for spanning clusters, and for the sets that are not
//!   Moore-connected, which only the validation suite's controls produce).
//! - `snapshot-<t>.png`: the lattice at time t ([`crate::io::snapshot`]),
//!   with a title strip `t = <t> sweeps`.
//! - `ensemble.csv`: `t`, then for every column c of `timeseries.csv` but `t`,
//!   `c_mean,c_se` (mean and standard error over replicas of the per-replica
//!   values, undefined values skipped) and, for the columns that can be
//!   undefined ([`crate::observe::series::Column::may_be_undefined`]), `c_n` (replicas with a value);
//!   last `replicas`.
//! - ensemble `sizes.csv`: `t,size,count_mean,count_se` over all replicas (a
//!   size absent from a replica counts 0 there).
//!
//! Everything here is deterministic: the bytes depend only on the states
//! observed, so ensembles are identical for any number of threads.

use std::io;
use std::path::{Path, PathBuf};

use crate::io::snapshot::{Scale, snapshot_cells, write_snapshot_png_titled};
use crate::io::table::{Num, csv_text, write_csv};
use crate::model::state::State;
use crate::observe::census::Measured;

/// One sample time's size distribution: `(size, count)`, sizes increasing.
pub type Histogram = Vec<(usize, usize)>;

fn flag(b: bool) -> u8 {
    u8::from(b)
}

/// The `sizes.csv` rows `(t, size, count)` of one sample time.
fn size_rows(t: u64, hist: &[(usize, usize)]) -> impl Iterator<Item = (u64, usize, usize)> + '_ {
    hist.iter().map(move |&(size, count)| (t, size, count))
}

/// Appends the `sizes.csv` rows of one sample time to `out`.
pub fn push_size_rows(out: &mut String, t: u64, hist: &[(usize, usize)]) {
    out.push_str(&csv_text(size_rows(t, hist)));
}

/// Header of `sizes.csv`.
pub const SIZES_HEADER: &str = "t,size,count";

/// Header of a `clusters-<t>.csv` table, in the order of the rows'
/// fields.
const CLUSTER_TABLE_HEADER: [&str; 14] = [
    "id",
    "size",
    "aggregate",
    "mobile",
    "perimeter",
    "radius_gyration",
    "area_perimeter",
    "area_gyration",
    "bonds",
    "bonds_normalized",
    "d_mr",
    "centroid_x",
    "centroid_y",
    "spanning",
];

/// Writes the per-cluster table of a census (format in the module docs).
pub fn write_cluster_table(path: &Path, clusters: &[Measured]) -> io::Result<()> {
    let rows = clusters.iter().map(|m| {
        let s = &m.shape;
        (
            m.id,
            s.n,
            flag(m.aggregate),
            flag(m.mobile),
            s.perimeter,
            Num(s.rg),
            Num(s.area_perimeter()),
            Num(s.area_gyration()),
            s.bonds,
            Num(s.bonds_normalized),
            Num(s.d_mr),
            Num(s.centroid.0),
            Num(s.centroid.1),
            flag(s.spanning || s.disconnected),
        )
    });
    write_csv(path, CLUSTER_TABLE_HEADER, rows)
}

/// The path of the per-cluster table at time `t` in `dir`.
pub fn cluster_table_path(dir: &Path, t: u64) -> PathBuf {
    dir.join(format!("clusters-{t}.csv"))
}

/// The path of the snapshot at time `t` in `dir`.
pub fn snapshot_path(dir: &Path, t: u64) -> PathBuf {
    dir.join(format!("snapshot-{t}.png"))
}

/// Writes a PNG picture of `state` (each cluster in its colour, mobile
/// clusters light, aggregates saturated and outlined; see
/// [`crate::io::snapshot`]) at `scale` with a title strip: at
/// [`Scale::fit`], `4 L` x `4 L + 36` pixels for L up to 1024, at most
/// 4096 pixels wide for any L.
pub fn write_state_snapshot(
    path: &Path,
    state: &State,
    scale: Scale,
    title: &str,
) -> io::Result<()> {
    let cells = snapshot_cells(state);
    write_snapshot_png_titled(path, state.lattice.side(), &cells, scale, title)
        .map_err(io::Error::other)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tables_have_their_header_even_when_empty() {
        let dir = tempfile::tempdir().unwrap();
        let mut rows = format!("{SIZES_HEADER}\n");
        push_size_rows(&mut rows, 0, &[(1, 4)]);
        push_size_rows(&mut rows, 10, &[(1, 2), (2, 1)]);
        assert_eq!(rows, "t,size,count\n0,1,4\n10,1,2\n10,2,1\n");
        push_size_rows(&mut rows, 7, &[]);
        assert!(rows.ends_with("10,2,1\n"));
        let table = dir.path().join("clusters-0.csv");
        write_cluster_table(&table, &[]).unwrap();
        assert_eq!(
            std::fs::read_to_string(&table).unwrap(),
            CLUSTER_TABLE_HEADER.join(",") + "\n"
        );
    }
}
