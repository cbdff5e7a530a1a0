//! Draws the large-lattice benchmark of `benches/large.sh`: time per sweep
//! and peak resident memory against L, one line per binary, with the
//! memory budget of issue 11 (12 bytes per site + 64 bytes per cell).
//!
//!     benches/large.sh /tmp/large.csv NEW_BINARY OLD_BINARY
//!     cargo run --release --example large_lattices -- /tmp/large.csv docs/large-lattices
//!
//! Reads the rows with t_max = 10 (the first 10 sweeps at density 0.05) and
//! writes `<stem>.png` and `<stem>.svg`.

use cellagg::io::plot::{AxisSpec, Body, Chart, Figure, Line, Panel, Scale, Stroke, write_figure};
use cellagg::io::style::series_colour;
use std::collections::BTreeMap;
use std::path::Path;

#[derive(serde::Deserialize)]
struct Row {
    binary: String,
    #[serde(rename = "L")]
    l: u64,
    n0: u64,
    t_max: u64,
    wall_s: f64,
    max_rss_kb: f64,
}

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [csv_path, stem] = args.as_slice() else {
        anyhow::bail!("usage: large_lattices BENCH.csv OUT_STEM");
    };
    let mut by_binary: BTreeMap<String, Vec<Row>> = BTreeMap::new();
    for row in csv::Reader::from_path(csv_path)?.deserialize() {
        let row: Row = row?;
        if row.t_max == 10 {
            by_binary.entry(row.binary.clone()).or_default().push(row);
        }
    }
    anyhow::ensure!(!by_binary.is_empty(), "{csv_path}: no rows with t_max = 10");
    let mut time = Vec::new();
    let mut memory = Vec::new();
    let mut budget = Line::new(
        Some("budget: 12 B/site + 64 B/cell".into()),
        plotters::style::RGBColor(0, 0, 0),
        Stroke::Dashed,
    );
    for (i, (binary, rows)) in by_binary.iter().enumerate() {
        let colour = series_colour(i);
        let mut t = Line::new(Some(binary.clone()), colour, Stroke::Solid);
        let mut m = Line::new(Some(binary.clone()), colour, Stroke::Solid);
        t.markers = true;
        m.markers = true;
        for r in rows {
            t.points.push((r.l as f64, r.wall_s / r.t_max as f64));
            m.points.push((r.l as f64, r.max_rss_kb / 1024.0));
            if i == 0 {
                let bytes = 12.0 * (r.l * r.l) as f64 + 64.0 * r.n0 as f64;
                budget.points.push((r.l as f64, bytes / (1024.0 * 1024.0)));
            }
        }
        time.push(t);
        memory.push(m);
    }
    memory.push(budget);
    let chart = |y: &str, lines: Vec<Line>| {
        Body::Chart(Chart {
            x: AxisSpec::new("L (sites per side)", Scale::Log),
            y: AxisSpec::new(y, Scale::Log),
            lines,
            key: Vec::new(),
            legend: true,
        })
    };
    let panel = |letter, title: &str, body| Panel {
        letter: Some(letter),
        title: title.into(),
        subtitle: vec!["density 0.05, first 10 sweeps, kmc, one process".into()],
        body,
        insets: Vec::new(),
    };
    let figure = Figure {
        stem: Path::new(stem)
            .file_name()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| stem.clone()),
        title: Some("Large lattices: time and memory against L".into()),
        notes: vec![format!("from {csv_path} (benches/large.sh)")],
        panels: vec![
            panel('a', "wall time per sweep", chart("seconds per sweep", time)),
            panel('b', "peak resident memory", chart("MiB", memory)),
        ],
        columns: 2,
        panel_size: (640, 480),
    };
    let dir = Path::new(stem).parent().unwrap_or(Path::new("."));
    let written = write_figure(&figure, dir)?;
    for p in written {
        println!("{}", p.display());
    }
    Ok(())
}
