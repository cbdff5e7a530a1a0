//! CSV tables, through the csv crate and serde: one reader of named numeric
//! columns ([`Table`]), its typed form for files the crate wrote itself
//! ([`read_rows`]), and one writer of serde rows ([`write_csv`],
//! [`csv_text`]). Every CSV file the crate reads goes through [`Table`];
//! every one it writes goes through the writer, except `timeseries.csv`,
//! which [`crate::observe::series::CsvSeries`] streams row by row.
//!
//! Reading, the one NaN rule: cells are trimmed; an empty cell is NaN; any
//! other cell must be a number as Rust's `f64` parser reads it, which takes
//! `NaN`, `inf`, `-inf` and `infinity` in any case; other text is an error
//! naming the file, line and column ([`TableError::Parse`]). So `NaN` and an
//! empty cell read the same. What a non-finite value means is the reader's
//! business: the fits skip NaN as missing, the figures break their lines at
//! any non-finite value. Rows must all have as many cells as the header.
//!
//! Writing: a row is any serde value the csv crate writes as one record (a
//! tuple, a struct of scalars, or a sequence of them). A number wrapped in
//! [`Num`] is written as Rust's `Display` writes it (the shortest text that
//! reads back to the same `f64`, never an exponent; `NaN`, `inf`); `None` is
//! an empty cell; integers are plain. Lines end in `\n`.
//!
//! Cost: reading holds the whole table, O(cells); writing streams.

use std::fs::File;
use std::io::{self, BufWriter};
use std::path::{Path, PathBuf};

use serde::{Serialize, Serializer};

/// Why a CSV table could not be read.
#[derive(Debug, thiserror::Error)]
pub enum TableError {
    /// The file could not be read, or is not CSV (e.g. ragged rows). The
    /// message holds the csv crate's (so it is not also a `source`, which a
    /// chain of causes would print a second time).
    #[error("{}: {error}", path.display())]
    Csv {
        /// The file.
        path: PathBuf,
        /// The csv crate's error (I/O errors included).
        error: csv::Error,
    },
    /// A column looked for is absent from the header.
    #[error("{}: missing column `{column}`", path.display())]
    MissingColumn {
        /// The file.
        path: PathBuf,
        /// The column looked for.
        column: String,
    },
    /// A cell that is neither empty nor a number.
    #[error("{}, line {line}, column `{column}`: cannot parse {value:?} as a number", path.display())]
    Parse {
        /// The file.
        path: PathBuf,
        /// Line number in the file (1-based; the header is line 1).
        line: u64,
        /// Column name.
        column: String,
        /// The cell's text.
        value: String,
    },
}

/// A run of rows with equal key values: the values, the row indices.
pub type Group = (Vec<f64>, Vec<usize>);

/// A CSV file read as named numeric columns (the NaN rule in the module
/// docs).
#[derive(Debug, Clone)]
pub struct Table {
    path: PathBuf,
    headers: Vec<String>,
    columns: Vec<Vec<f64>>,
}

impl Table {
    /// Reads the CSV file at `path` (header row first).
    pub fn read(path: &Path) -> Result<Table, TableError> {
        let csv_err = |error| TableError::Csv {
            path: path.to_path_buf(),
            error,
        };
        let mut reader = csv::ReaderBuilder::new()
            .trim(csv::Trim::All)
            .from_path(path)
            .map_err(csv_err)?;
        let headers: Vec<String> = reader
            .headers()
            .map_err(csv_err)?
            .iter()
            .map(str::to_owned)
            .collect();
        let mut columns = vec![Vec::new(); headers.len()];
        for record in reader.records() {
            let record = record.map_err(csv_err)?;
            let cells: Vec<Option<f64>> = record.deserialize(None).map_err(|e| {
                let index = match e.kind() {
                    csv::ErrorKind::Deserialize { err, .. } => err.field(),
                    _ => None,
                };
                match index.map(|j| j as usize) {
                    Some(j) if j < headers.len() => TableError::Parse {
                        path: path.to_path_buf(),
                        line: record.position().map_or(0, |p| p.line()),
                        column: headers[j].clone(),
                        value: record[j].to_owned(),
                    },
                    _ => csv_err(e),
                }
            })?;
            for (column, cell) in columns.iter_mut().zip(cells) {
                column.push(cell.unwrap_or(f64::NAN));
            }
        }
        Ok(Table {
            path: path.to_path_buf(),
            headers,
            columns,
        })
    }

    /// The column names, in file order.
    pub fn headers(&self) -> &[String] {
        &self.headers
    }

    /// The column `name`, or `None` when the header lacks it.
    pub fn optional_column(&self, name: &str) -> Option<&[f64]> {
        let j = self.headers.iter().position(|h| h == name)?;
        Some(&self.columns[j])
    }

    /// The number of data rows.
    pub fn rows(&self) -> usize {
        self.columns.first().map_or(0, Vec::len)
    }

    /// The file read.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The columns before the column `name` (a scan's axes come before `t`);
    /// an error naming the file when the header lacks `name`.
    pub fn columns_before(&self, name: &str) -> Result<&[String], TableError> {
        let j = self.headers.iter().position(|h| h == name).ok_or_else(|| {
            TableError::MissingColumn {
                path: self.path.clone(),
                column: name.to_owned(),
            }
        })?;
        Ok(&self.headers[..j])
    }

    /// The runs of consecutive rows with equal values in the columns `keys`
    /// (a scan's grid points): `(values, rows)` in file order. An error
    /// names a missing column.
    pub fn groups(&self, keys: &[String]) -> Result<Vec<Group>, TableError> {
        let columns: Vec<&[f64]> = keys
            .iter()
            .map(|k| self.column(k))
            .collect::<Result<_, _>>()?;
        let mut groups: Vec<Group> = Vec::new();
        for row in 0..self.rows() {
            let at: Vec<f64> = columns.iter().map(|c| c[row]).collect();
            match groups.last_mut() {
                Some((values, rows)) if *values == at => rows.push(row),
                _ => groups.push((at, vec![row])),
            }
        }
        Ok(groups)
    }

    /// The column `name`; an error naming the file when the header lacks it.
    pub fn column(&self, name: &str) -> Result<&[f64], TableError> {
        self.optional_column(name)
            .ok_or_else(|| TableError::MissingColumn {
                path: self.path.clone(),
                column: name.to_owned(),
            })
    }
}

/// Reads the CSV file at `path` (header row first) as typed rows: a struct
/// takes its fields from the columns of the same names, a tuple the cells
/// in order. For files this crate wrote (a replica's `timeseries.csv` read
/// back into [`crate::observe::series::Sample`]s): numbers are read as
/// [`Table`] reads them, so `NaN` and `inf` come back, and every number the
/// writer wrote reads back to the same value.
pub fn read_rows<T: serde::de::DeserializeOwned>(path: &Path) -> Result<Vec<T>, TableError> {
    let csv_err = |error| TableError::Csv {
        path: path.to_path_buf(),
        error,
    };
    csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_path(path)
        .map_err(csv_err)?
        .deserialize()
        .map(|row| row.map_err(csv_err))
        .collect()
}

/// A number written as Rust's `Display` writes it (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Num(pub f64);

impl Serialize for Num {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.collect_str(&self.0)
    }
}

/// The csv writer of every table: no header of its own (the caller gives
/// it), `\n` line ends.
fn writer<W: io::Write>(out: W) -> csv::Writer<W> {
    csv::WriterBuilder::new()
        .has_headers(false)
        .from_writer(out)
}

/// Writes (creates or truncates) the CSV file `path`: the `header` record,
/// then one record per row.
pub fn write_csv<R: Serialize>(
    path: &Path,
    header: impl IntoIterator<Item = impl AsRef<[u8]>>,
    rows: impl IntoIterator<Item = R>,
) -> io::Result<()> {
    let mut w = writer(BufWriter::new(File::create(path)?));
    w.write_record(header)?;
    for row in rows {
        w.serialize(row)?;
    }
    w.flush()
}

/// The CSV text of `rows`, one record each, without a header (for files
/// written a sample time at a time).
pub fn csv_text<R: Serialize>(rows: impl IntoIterator<Item = R>) -> String {
    let mut w = writer(Vec::new());
    for row in rows {
        w.serialize(row).expect("a row of scalars serialises");
    }
    let bytes = w.into_inner().expect("writing to memory cannot fail");
    String::from_utf8(bytes).expect("numbers are UTF-8")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn read_text(text: &str) -> Result<Table, TableError> {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.csv");
        std::fs::write(&path, text).unwrap();
        Table::read(&path)
    }

    #[test]
    fn empty_and_nan_cells_read_as_nan() {
        let table = read_text("t, a ,b\n0,NaN,2.5\n1, ,inf\n2,nan,-1e3\n").unwrap();
        assert_eq!(table.headers(), ["t", "a", "b"]);
        assert_eq!(table.column("t").unwrap(), [0.0, 1.0, 2.0]);
        assert!(table.column("a").unwrap().iter().all(|v| v.is_nan()));
        assert_eq!(table.column("b").unwrap(), [2.5, f64::INFINITY, -1000.0]);
        assert_eq!(table.optional_column("c"), None);
        let err = table.column("c").unwrap_err();
        assert!(
            matches!(&err, TableError::MissingColumn { column, .. } if column == "c"),
            "{err}"
        );
        assert!(
            err.to_string().contains("t.csv: missing column `c`"),
            "{err}"
        );
    }

    #[test]
    fn groups_of_rows_are_a_scans_grid_points() {
        let table = read_text("beta,n0,t,x\n0.05,500,0,1\n0.05,500,10,2\n0.005,500,0,3\n").unwrap();
        assert_eq!(table.rows(), 3);
        assert_eq!(table.columns_before("t").unwrap(), ["beta", "n0"]);
        let keys = table.columns_before("t").unwrap().to_vec();
        let groups = table.groups(&keys).unwrap();
        assert_eq!(
            groups,
            vec![
                (vec![0.05, 500.0], vec![0, 1]),
                (vec![0.005, 500.0], vec![2])
            ]
        );
        assert!(table.columns_before("y").is_err());
    }

    #[test]
    fn a_csv_error_is_told_once() {
        let err = read_text("t,a\n0,1\n1\n").unwrap_err();
        assert!(std::error::Error::source(&err).is_none());
        let text = err.to_string();
        let cause = match &err {
            TableError::Csv { error, .. } => error.to_string(),
            other => panic!("{other}"),
        };
        assert_eq!(text.matches(&cause).count(), 1, "{text}");
    }

    #[test]
    fn bad_cells_and_ragged_rows_are_errors() {
        match read_text("t,a\n0,1\n1,two\n").unwrap_err() {
            TableError::Parse {
                line,
                column,
                value,
                ..
            } => assert_eq!((line, column.as_str(), value.as_str()), (3, "a", "two")),
            other => panic!("unexpected error {other}"),
        }
        assert!(matches!(
            read_text("t,a\n0,1\n1\n"),
            Err(TableError::Csv { .. })
        ));
        let missing = std::env::temp_dir().join("cellagg-no-such-dir/none.csv");
        let err = Table::read(&missing).unwrap_err();
        assert!(err.to_string().contains("none.csv"), "{err}");
    }

    #[test]
    fn rows_are_written_as_display_and_read_back() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("w.csv");
        let rows = [
            (1u64, Num(1.0), Some(Num(0.1 + 0.2))),
            (2, Num(f64::NAN), None),
            (3, Num(1e-7), Some(Num(1e21))),
        ];
        write_csv(&path, ["t", "x", "y"], rows).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert_eq!(
            text,
            "t,x,y\n1,1,0.30000000000000004\n2,NaN,\n3,0.0000001,1000000000000000000000\n"
        );
        let table = Table::read(&path).unwrap();
        assert_eq!(table.column("y").unwrap()[0], 0.1 + 0.2);
        assert!(table.column("y").unwrap()[1].is_nan());
        assert_eq!(table.column("x").unwrap()[2], 1e-7);
        assert_eq!(csv_text([(7u64, 3usize, 2usize)]), "7,3,2\n");
        assert_eq!(csv_text(Vec::<(u64, u64)>::new()), "");
        let typed: Vec<(u64, f64, Option<f64>)> = read_rows(&path).unwrap();
        assert_eq!(typed[0], (1, 1.0, Some(0.1 + 0.2)));
        assert!(typed[1].1.is_nan() && typed[1].2.is_none());
        let bad = dir.path().join("bad.csv");
        std::fs::write(&bad, "t,x\n1,one\n").unwrap();
        let err = read_rows::<(u64, f64)>(&bad).unwrap_err();
        assert!(err.to_string().contains("bad.csv"), "{err}");
    }
}
