//! `figures/*.png`: per comparison, a grid with one panel per observable,
//! both ensembles' means against time with bands of one standard error, on
//! a logarithmic time axis; optionally a second grid against the number of
//! accepted actions.
//!
//! Drawn with plotters into an RGB buffer and written as an 8-bit indexed
//! PNG ([`encode_indexed_png`]) to keep the committed report small. Text
//! uses the crate's embedded font ([`crate::io::style`]); no system font is
//! needed. Cost: a few tens of milliseconds per figure.

use super::super::compare::{Band, Comparison};
use super::ReportError;
use crate::io::png::encode_indexed_png;
use crate::io::style::{FONT, ensure_font, format_tick as tick, series_colour};
use crate::observe::series::Column;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// A file-name-safe version of a comparison name.
fn slug(name: &str) -> String {
    let s: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '.' || c == '-' {
                c
            } else {
                '_'
            }
        })
        .collect();
    s.split('_')
        .filter(|p| !p.is_empty())
        .collect::<Vec<_>>()
        .join("_")
}

/// (x, mean, standard error) of one curve.
type Point = (f64, f64, f64);

/// One panel: a title, the x-axis name and the band data.
struct Panel<'a> {
    title: &'a str,
    x_desc: &'a str,
    band: &'a Band,
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    panel: &Panel<'_>,
    labels: (&str, &str),
    legend: bool,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let pts: Vec<_> = panel.band.iter().filter(|p| p.0 > 0.0).copied().collect();
    if pts.is_empty() {
        return Ok(());
    }
    let (x0, x1) = pts
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
            (a.min(p.0), b.max(p.0))
        });
    let (x0, x1) = if x1 > x0 {
        (x0, x1)
    } else {
        (x0 / 2.0, x1 * 2.0)
    };
    let (mut y0, mut y1) = pts
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
            (
                a.min(p.1 - p.2).min(p.3 - p.4),
                b.max(p.1 + p.2).max(p.3 + p.4),
            )
        });
    if y1 <= y0 {
        y0 -= 1.0;
        y1 += 1.0;
    }
    let pad = 0.05 * (y1 - y0);
    let mut chart = ChartBuilder::on(area)
        .caption(panel.title, (FONT, 20))
        .margin(8)
        .x_label_area_size(36)
        .y_label_area_size(70)
        .build_cartesian_2d((x0..x1).log_scale(), (y0 - pad)..(y1 + pad))?;
    chart
        .configure_mesh()
        .x_desc(panel.x_desc)
        .label_style((FONT, 13))
        .axis_desc_style((FONT, 14))
        .x_label_formatter(&|v| tick(*v))
        .y_label_formatter(&|v| tick(*v))
        .bold_line_style(BLACK.mix(0.1))
        .light_line_style(BLACK.mix(0.03))
        .x_max_light_lines(0)
        .draw()?;
    let series: [(Vec<Point>, &str); 2] = [
        (pts.iter().map(|p| (p.0, p.1, p.2)).collect(), labels.0),
        (pts.iter().map(|p| (p.0, p.3, p.4)).collect(), labels.1),
    ];
    for (i, (s, _)) in series.iter().enumerate() {
        let colour = series_colour(i);
        let outline: Vec<(f64, f64)> = s
            .iter()
            .map(|&(t, m, e)| (t, m + e))
            .chain(s.iter().rev().map(|&(t, m, e)| (t, m - e)))
            .collect();
        chart.draw_series(std::iter::once(Polygon::new(
            outline,
            colour.mix(0.25).filled(),
        )))?;
    }
    for (i, (s, label)) in series.iter().enumerate() {
        let colour = series_colour(i);
        let style = colour.stroke_width(2);
        let anno = chart.draw_series(LineSeries::new(s.iter().map(|&(t, m, _)| (t, m)), style))?;
        if legend {
            anno.label(*label)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
        }
    }
    if legend {
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .label_font((FONT, 14))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK.mix(0.4))
            .draw()?;
    }
    Ok(())
}

/// Draws `panels` in a grid of `cols` columns into the PNG `path`.
fn grid_png(
    path: &Path,
    title: &str,
    labels: (&str, &str),
    panels: &[Panel<'_>],
    cols: usize,
) -> Result<(), ReportError> {
    let rows = panels.len().div_ceil(cols).max(1);
    let (w, h) = (400 * cols as u32, 300 * rows as u32 + 40);
    let mut pixels = vec![255u8; (w * h * 3) as usize];
    let fail = |e: String| ReportError::Figure {
        path: path.to_path_buf(),
        message: e,
    };
    {
        let root = BitMapBackend::with_buffer(&mut pixels, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| fail(e.to_string()))?;
        let root = root
            .titled(title, (FONT, 20))
            .map_err(|e| fail(e.to_string()))?;
        let areas = root.split_evenly((rows, cols));
        for (i, (area, panel)) in areas.iter().zip(panels).enumerate() {
            draw_panel(area, panel, labels, i == 0).map_err(|e| fail(e.to_string()))?;
        }
        root.present().map_err(|e| fail(e.to_string()))?;
    }
    encode_indexed_png(path, w, h, &pixels).map_err(|e| fail(e.to_string()))
}

/// One panel per series.
fn panels<'a>(
    series: impl Iterator<Item = (&'a Column, &'a Band)>,
    x_desc: &'a str,
) -> Vec<Panel<'a>> {
    series
        .map(|(column, band)| Panel {
            title: column.name(),
            x_desc,
            band,
        })
        .collect()
}

/// Writes the figures of comparison `c` into `dir/figures/` (against time,
/// and with `events` against accepted actions) and returns their paths
/// relative to `dir`.
pub(super) fn comparison(
    dir: &Path,
    c: &Comparison,
    events: bool,
) -> Result<Vec<String>, ReportError> {
    ensure_font();
    let labels = (c.reference.as_str(), c.candidate.as_str());
    let stem = slug(&c.name);
    let by_time = panels(c.series.iter(), "t (sweeps)");
    let by_events = panels(
        c.event_series
            .iter()
            .filter(|(_, b)| events && !b.is_empty()),
        "accepted actions",
    );
    let mut files = Vec::new();
    for (suffix, what, panels) in [
        ("", "", by_time),
        ("-events", " by accepted actions", by_events),
    ] {
        if panels.is_empty() {
            continue;
        }
        let rel = format!("figures/{stem}{suffix}.png");
        let title = format!("{}{what} (mean ± 1 se)", c.name);
        grid_png(&dir.join(&rel), &title, labels, &panels, 3)?;
        files.push(rel);
    }
    Ok(files)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slugs_are_file_names() {
        assert_eq!(
            slug("L50-rho0.05-beta0.05: kmc vs sweep-random"),
            "L50-rho0.05-beta0.05_kmc_vs_sweep-random"
        );
    }
}
