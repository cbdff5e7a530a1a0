//! Figures of the M9 observables against time, written as PNG and SVG.
//!
//! [`plot_dirs`] reads output folders of `cellagg run` (`timeseries.csv`) or
//! `cellagg ensemble` (`ensemble.csv`, preferred when a folder has both) and
//! writes four figures, each as `<name>.png` and `<name>.svg` with the same
//! content, 1000 x 700 pixels:
//! - `clusters`: the number of clusters N(t);
//! - `area`: the mean aggregate area, perimeter estimate A_P (solid line) and
//!   gyration estimate A_g (dashed line) on one set of axes;
//! - `compactness`: two panels, bonds C_r (left) and normalised bonds C_nr
//!   (right);
//! - `fractal_dimension`: D(t).
//!
//! Conventions:
//! - Time t is in sweeps, on a logarithmic axis. Rows with t <= 0 (every run
//!   samples t = 0) cannot be placed on it and are *dropped*, not shifted.
//! - Empty, `NaN` or infinite cells are missing values: the line (and band)
//!   breaks there; an isolated value is drawn as a dot.
//! - An `ensemble.csv` column is drawn as its mean with a translucent band of
//!   mean ± 1 standard error; a `timeseries.csv` column as a plain line.
//! - Several folders overlay on one figure, one colour each; the legend names
//!   them (folder name unless labels are given) and, where a panel mixes line
//!   styles, explains the styles in black.
//! - Theory curves come from an optional `theory.csv` in each folder (see
//!   [`crate::io::fits::load_theory`]) and are drawn dotted in the folder's
//!   colour.
//! - Text uses DejaVu Sans embedded from `assets/` and registered with
//!   plotters once per process ([`crate::io::style`]); no system font
//!   library is used.
//!
//! Parts: `runs` reads the folders, `figures` says what each figure shows,
//! `draw` draws them.
//!
//! Cost: reading is linear in the number of rows; drawing eight files takes
//! tens of milliseconds for a few hundred rows.

use std::fs;
use std::path::{Path, PathBuf};

use thiserror::Error;

use crate::io::png::PictureError;
use crate::io::style::ensure_font;
use crate::io::table::TableError;

mod draw;
mod figures;
mod runs;

/// Width and height, in pixels, of every figure (PNG pixels, SVG user units).
const FIGURE_SIZE: (u32, u32) = (1000, 700);

/// Why a figure could not be made.
#[derive(Debug, Error)]
pub enum PlotError {
    /// `plot_dirs` was called without any folder.
    #[error("no output folder given to plot")]
    NoDirs,
    /// The number of labels differs from the number of folders.
    #[error("{labels} labels given for {dirs} folders")]
    LabelCount {
        /// Number of labels given.
        labels: usize,
        /// Number of folders given.
        dirs: usize,
    },
    /// A folder holds neither `ensemble.csv` nor `timeseries.csv`.
    #[error("{}: neither ensemble.csv nor timeseries.csv found", dir.display())]
    NoData {
        /// The folder.
        dir: PathBuf,
    },
    /// A CSV file could not be read, lacks a column or holds a bad cell.
    #[error(transparent)]
    Table(#[from] TableError),
    /// A file or folder could not be written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// Drawing a figure or writing its PNG failed.
    #[error(transparent)]
    Picture(#[from] PictureError),
}

/// Writes the figures of the folders `dirs` (overlaid, in that order) into
/// `out` (created if needed) and returns the paths written: `clusters`,
/// `area`, `compactness` and `fractal_dimension`, each `.png` then `.svg`.
///
/// `labels`, if given, name the folders in the legends (one per folder);
/// otherwise each folder's last path component is used.
pub fn plot_dirs(
    dirs: &[PathBuf],
    out: &Path,
    labels: Option<&[String]>,
) -> Result<Vec<PathBuf>, PlotError> {
    if dirs.is_empty() {
        return Err(PlotError::NoDirs);
    }
    if let Some(labels) = labels
        && labels.len() != dirs.len()
    {
        return Err(PlotError::LabelCount {
            labels: labels.len(),
            dirs: dirs.len(),
        });
    }
    let runs = dirs
        .iter()
        .enumerate()
        .map(|(i, dir)| {
            let label = match labels {
                Some(labels) => labels[i].clone(),
                None => dir
                    .file_name()
                    .map(|n| n.to_string_lossy().into_owned())
                    .unwrap_or_else(|| dir.display().to_string()),
            };
            runs::Run::load(dir, label)
        })
        .collect::<Result<Vec<_>, _>>()?;
    fs::create_dir_all(out).map_err(|source| PlotError::Io {
        path: out.to_path_buf(),
        source,
    })?;
    ensure_font();
    let mut written = Vec::new();
    for figure in figures::figures() {
        written.extend(draw::write_figure(&figure, &runs, out)?);
    }
    Ok(written)
}

#[cfg(test)]
mod tests {
    use super::runs::OBSERVABLES;
    use super::*;
    use crate::io::png::decode_rgb_png;
    use crate::io::style::series_colour;
    use plotters::style::RGBColor;
    use std::fmt::Write as _;

    /// Sample times 0 and 10 per decade from 1 to 10^4, like `log:10`.
    fn times() -> Vec<f64> {
        std::iter::once(0.0)
            .chain((0..=40).map(|k| 10f64.powf(k as f64 / 10.0).round()))
            .collect()
    }

    /// Plausible observables at time t; `rate` speeds up aggregation.
    /// `fractal_dimension` is missing (empty) before aggregates exist.
    fn observables(t: f64, rate: f64) -> [Option<f64>; 6] {
        let n0 = 500.0;
        let n = 1.0 / (1.0 / n0 + rate * 1e-3 * t) + 20.0;
        let grow = 1.0 - (-rate * t / 50.0).exp();
        let relax = (-t / 3000.0).exp();
        let area_p = 5.0 + 120.0 * grow * (0.5 + 0.5 * relax);
        let area_g = 4.0 + 90.0 * grow * (0.6 + 0.4 * relax);
        let bonds = 1.0 + 80.0 * grow * (1.5 - 0.5 * relax);
        let bonds_n = 1.0 + 1.5 * grow * (1.0 - 0.6 * relax);
        let d = (t >= 20.0).then(|| 2.0 - 0.4 * (-rate * t / 3000.0).exp());
        [
            Some(n),
            Some(area_p),
            Some(area_g),
            Some(bonds),
            Some(bonds_n),
            d,
        ]
    }

    fn cell(v: Option<f64>) -> String {
        v.map(|v| v.to_string()).unwrap_or_default()
    }

    fn write_timeseries(dir: &Path, rate: f64) {
        let mut s = String::from("t,clusters,largest,");
        let names: Vec<&str> = OBSERVABLES[1..].iter().map(|c| c.name()).collect();
        s.push_str(&names.join(","));
        s.push('\n');
        for (i, t) in times().into_iter().enumerate() {
            let obs = observables(t, rate);
            let mut row = vec![t.to_string(), cell(obs[0]), "3".to_owned()];
            row.extend(obs[1..].iter().map(|v| cell(*v)));
            if i == 25 {
                row[3] = "NaN".to_owned(); // a missing area_perimeter
            }
            writeln!(s, "{}", row.join(",")).unwrap();
        }
        fs::write(dir.join("timeseries.csv"), s).unwrap();
    }

    /// `ensemble.csv`, leaving out the column `skip` if given.
    fn write_ensemble(dir: &Path, rate: f64, skip: Option<&str>) {
        let mut header = vec!["t".to_owned()];
        for name in OBSERVABLES.map(|c| c.name()) {
            header.push(format!("{name}_mean"));
            header.push(format!("{name}_se"));
        }
        header.push("replicas".to_owned());
        let keep: Vec<bool> = header.iter().map(|h| Some(h.as_str()) != skip).collect();
        let pick = |row: Vec<String>| -> String {
            row.into_iter()
                .zip(&keep)
                .filter(|(_, k)| **k)
                .map(|(c, _)| c)
                .collect::<Vec<_>>()
                .join(",")
        };
        let mut s = pick(header.clone()) + "\n";
        for t in times() {
            let mut row = vec![t.to_string()];
            for v in observables(t, rate) {
                row.push(cell(v));
                row.push(cell(v.map(|v| 0.04 * v.abs())));
            }
            row.push("16".to_owned());
            s += &(pick(row) + "\n");
        }
        fs::write(dir.join("ensemble.csv"), s).unwrap();
    }

    fn write_theory(dir: &Path, rate: f64) {
        let mut s = String::from("t,clusters,area_perimeter,area_gyration\n");
        for t in times() {
            let obs = observables(t, rate);
            let [n, ap, ag] = [obs[0], obs[1], obs[2]].map(|v| v.unwrap() * 1.05);
            writeln!(s, "{t},{n},{ap},{ag}").unwrap();
        }
        fs::write(dir.join("theory.csv"), s).unwrap();
    }

    fn count_colour(rgb: &[u8], colour: [u8; 3], tolerance: u8) -> usize {
        rgb.chunks(3)
            .filter(|p| {
                p.iter()
                    .zip(colour)
                    .all(|(&a, b)| a.abs_diff(b) <= tolerance)
            })
            .count()
    }

    fn rgb(c: RGBColor) -> [u8; 3] {
        [c.0, c.1, c.2]
    }

    /// The colour of a band: `colour` at 22% over white.
    fn band_rgb(c: RGBColor) -> [u8; 3] {
        rgb(c).map(|u| (0.22 * f64::from(u) + 0.78 * 255.0).round() as u8)
    }

    const Y_LABELS: [(&str, &str); 4] = [
        ("clusters", "N (clusters)"),
        ("area", "A (lattice sites)"),
        ("compactness", "C_nr = C_r / (n − 1)"),
        ("fractal_dimension", "D (from Rg ~ n^(1/D))"),
    ];

    /// Checks the eight files: names, PNG size, SVG text.
    fn check_outputs(out: &Path, written: &[PathBuf], legend: &[&str]) {
        let expected: Vec<PathBuf> = Y_LABELS
            .iter()
            .flat_map(|(stem, _)| ["png", "svg"].map(|ext| out.join(format!("{stem}.{ext}"))))
            .collect();
        assert_eq!(written, expected);
        for (stem, y_label) in Y_LABELS {
            let (w, h, _) = decode_rgb_png(&out.join(format!("{stem}.png")));
            assert_eq!((w, h), FIGURE_SIZE, "{stem}.png");
            let svg = fs::read_to_string(out.join(format!("{stem}.svg"))).unwrap();
            assert!(
                svg.starts_with("<svg"),
                "{stem}.svg starts {:?}",
                &svg[..20]
            );
            assert!(
                svg.contains("t (sweeps)"),
                "{stem}.svg lacks the time label"
            );
            assert!(svg.contains(y_label), "{stem}.svg lacks {y_label:?}");
            for label in legend {
                assert!(svg.contains(label), "{stem}.svg lacks legend {label:?}");
            }
        }
    }

    #[test]
    fn ensemble_dir_gives_lines_bands_and_theory() {
        let tmp = tempfile::tempdir().unwrap();
        let root = tmp.path().to_path_buf();
        let dir = root.join("rho0.05");
        fs::create_dir_all(&dir).unwrap();
        write_ensemble(&dir, 1.0, None);
        write_theory(&dir, 1.0);
        let out = root.join("figures");
        let written = plot_dirs(std::slice::from_ref(&dir), &out, None).unwrap();
        check_outputs(&out, &written, &["rho0.05"]);
        let svg = fs::read_to_string(out.join("clusters.svg")).unwrap();
        assert!(svg.contains("theory (M10 fit)"));
        let (_, _, pixels) = decode_rgb_png(&out.join("clusters.png"));
        let line = count_colour(&pixels, rgb(series_colour(0)), 0);
        let band = count_colour(&pixels, band_rgb(series_colour(0)), 3);
        assert!(line > 500, "{line} line pixels");
        assert!(band > 2000, "{band} band pixels");
    }

    #[test]
    fn timeseries_dir_gives_lines_without_bands() {
        let tmp = tempfile::tempdir().unwrap();
        let root = tmp.path().to_path_buf();
        let dir = root.join("single");
        fs::create_dir_all(&dir).unwrap();
        write_timeseries(&dir, 1.0);
        let out = root.join("figures");
        let written = plot_dirs(std::slice::from_ref(&dir), &out, None).unwrap();
        check_outputs(&out, &written, &["single"]);
        let svg = fs::read_to_string(out.join("clusters.svg")).unwrap();
        assert!(!svg.contains("theory"));
        let (_, _, pixels) = decode_rgb_png(&out.join("area.png"));
        assert!(count_colour(&pixels, rgb(series_colour(0)), 0) > 500);
        let band = count_colour(&pixels, band_rgb(series_colour(0)), 3);
        assert!(band < 200, "{band} band-coloured pixels");
    }

    #[test]
    fn two_dirs_overlay_with_colours_and_labels() {
        let tmp = tempfile::tempdir().unwrap();
        let root = tmp.path().to_path_buf();
        let (a, b) = (root.join("a"), root.join("b"));
        fs::create_dir_all(&a).unwrap();
        fs::create_dir_all(&b).unwrap();
        write_ensemble(&a, 0.5, None);
        write_timeseries(&b, 2.0);
        let out = root.join("figures");
        let labels = ["rho = 0.0125".to_owned(), "rho = 0.05".to_owned()];
        let written = plot_dirs(&[a, b], &out, Some(&labels)).unwrap();
        check_outputs(&out, &written, &["rho = 0.0125", "rho = 0.05"]);
        let (_, _, pixels) = decode_rgb_png(&out.join("fractal_dimension.png"));
        for i in 0..2 {
            let n = count_colour(&pixels, rgb(series_colour(i)), 0);
            assert!(n > 300, "series {i}: {n} pixels");
        }
    }

    #[test]
    fn missing_column_names_file_and_column() {
        let tmp = tempfile::tempdir().unwrap();
        let root = tmp.path().to_path_buf();
        write_ensemble(&root, 1.0, Some("bonds_se"));
        let err = plot_dirs(std::slice::from_ref(&root), &root.join("out"), None).unwrap_err();
        match &err {
            PlotError::Table(TableError::MissingColumn { path, column }) => {
                assert_eq!(path, &root.join("ensemble.csv"));
                assert_eq!(column, "bonds_se");
            }
            other => panic!("unexpected error {other}"),
        }
        let text = err.to_string();
        assert!(
            text.contains("ensemble.csv") && text.contains("`bonds_se`"),
            "{text}"
        );
        assert!(!root.join("out").exists(), "nothing is written on error");
    }

    #[test]
    fn bad_inputs_are_errors() {
        let tmp = tempfile::tempdir().unwrap();
        let root = tmp.path().to_path_buf();
        let one = std::slice::from_ref(&root);
        assert!(matches!(
            plot_dirs(&[], &root, None),
            Err(PlotError::NoDirs)
        ));
        assert!(matches!(
            plot_dirs(one, &root, None),
            Err(PlotError::NoData { .. })
        ));
        assert!(matches!(
            plot_dirs(one, &root, Some(&[])),
            Err(PlotError::LabelCount { labels: 0, dirs: 1 })
        ));
        fs::write(root.join("timeseries.csv"), "clusters\n3\n").unwrap();
        let err = plot_dirs(one, &root, None).unwrap_err();
        assert!(
            matches!(&err, PlotError::Table(TableError::MissingColumn { column, .. }) if column == "t")
        );
        write_timeseries(&root, 1.0);
        let text = fs::read_to_string(root.join("timeseries.csv")).unwrap();
        fs::write(
            root.join("timeseries.csv"),
            text.replacen("\n1,", "\nabc,", 1),
        )
        .unwrap();
        match plot_dirs(one, &root, None).unwrap_err() {
            PlotError::Table(TableError::Parse {
                line,
                column,
                value,
                ..
            }) => assert_eq!((line, column.as_str(), value.as_str()), (3, "t", "abc")),
            other => panic!("unexpected error {other}"),
        }
    }
}
