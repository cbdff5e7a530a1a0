//! Drawing the figures with plotters: the same drawing into a bitmap (then
//! PNG, [`crate::io::png`]) and into SVG ([`write_figure`]).
//!
//! Conventions: time on a logarithmic axis shared by every panel of a
//! figure (the positive sample times of all folders); rows with t <= 0 are
//! dropped; a missing value breaks a line (and band), an isolated value is a
//! dot; ensembles get a band of mean ± 1 standard error at 22 % opacity;
//! theory curves are dotted, in their folder's colour, and only inside the
//! sampled times. Fonts, palette and tick labels come from
//! [`crate::io::style`].
//!
//! Cost: O(points) per panel; a figure takes milliseconds.

use std::fs;
use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

use super::figures::{Curve, Dash, Figure, Panel};
use super::runs::Run;
use super::{FIGURE_SIZE, PlotError};
use crate::io::png::{PictureError, write_rgb_png};
use crate::io::style::{FONT, format_tick, series_colour};

/// Splits rows into contiguous runs of drawable points: a row with t <= 0 is
/// dropped (it cannot go on the log axis), a missing t or value ends the
/// current run.
fn split_runs<P>(rows: impl Iterator<Item = (Option<f64>, Option<P>)>) -> Vec<Vec<(f64, P)>> {
    let mut out = Vec::new();
    let mut current = Vec::new();
    for (t, value) in rows {
        match (t, value) {
            (Some(t), _) if t <= 0.0 => {}
            (Some(t), Some(value)) => current.push((t, value)),
            _ => {
                if !current.is_empty() {
                    out.push(std::mem::take(&mut current));
                }
            }
        }
    }
    if !current.is_empty() {
        out.push(current);
    }
    out
}

/// Contiguous runs of (t, y) points.
fn segments(t: &[Option<f64>], y: &[Option<f64>]) -> Vec<Vec<(f64, f64)>> {
    split_runs(t.iter().copied().zip(y.iter().copied()))
}

/// Contiguous runs of (t, y - se, y + se), for the standard-error bands.
fn band_segments(
    t: &[Option<f64>],
    y: &[Option<f64>],
    se: &[Option<f64>],
) -> Vec<Vec<(f64, f64, f64)>> {
    let rows = t
        .iter()
        .copied()
        .zip(y.iter().zip(se).map(|(y, s)| y.zip(*s)));
    split_runs(rows)
        .into_iter()
        .map(|run| {
            run.into_iter()
                .map(|(t, (y, s))| (t, y - s, y + s))
                .collect()
        })
        .collect()
}

/// What one panel draws for one folder and one curve.
struct Prepared {
    lines: Vec<Vec<(f64, f64)>>,
    bands: Vec<Vec<(f64, f64, f64)>>,
    theory: Vec<(f64, f64)>,
}

fn prepare(run: &Run, curve: &Curve) -> Prepared {
    let observed = &run.columns[&curve.column];
    let bands = match &observed.se {
        Some(se) => band_segments(&run.t, &observed.value, se),
        None => Vec::new(),
    };
    let theory = run
        .theory
        .as_ref()
        .and_then(|theory| theory.get(curve.column))
        .map(|pts| pts.iter().copied().filter(|(t, _)| *t > 0.0).collect())
        .unwrap_or_default();
    Prepared {
        lines: segments(&run.t, &observed.value),
        bands,
        theory,
    }
}

/// The positive sample times of all runs, as (min, max): every panel of
/// every figure shares this time axis, whichever values are missing.
fn time_range(runs: &[Run]) -> Option<(f64, f64)> {
    runs.iter()
        .flat_map(|run| run.t.iter().flatten().copied())
        .filter(|t| *t > 0.0)
        .fold(None, |acc, t| {
            Some(acc.map_or((t, t), |(lo, hi): (f64, f64)| (lo.min(t), hi.max(t))))
        })
}

/// The (log) time range and the value range that show everything drawn:
/// times from `times` (else from the theory curves, else 1..10), values from
/// lines, bands and the theory points inside the time range.
fn ranges(prepared: &[Vec<Prepared>], times: Option<(f64, f64)>) -> ((f64, f64), (f64, f64)) {
    let minmax = |it: &mut dyn Iterator<Item = f64>| {
        it.fold(None, |acc: Option<(f64, f64)>, v| {
            Some(acc.map_or((v, v), |(lo, hi)| (lo.min(v), hi.max(v))))
        })
    };
    let mut theory_t = prepared
        .iter()
        .flatten()
        .flat_map(|p| p.theory.iter().map(|&(t, _)| t));
    let (t0, t1) = times
        .or_else(|| minmax(&mut theory_t))
        .unwrap_or((1.0, 10.0));
    let (t0, t1) = if t0 < t1 {
        (t0, t1)
    } else {
        (t0 / 2.0, t1 * 2.0)
    };
    let in_range = |t: f64| (t0..=t1).contains(&t);
    let mut values = prepared.iter().flatten().flat_map(|p| {
        let lines = p.lines.iter().flatten().map(|&(_, y)| y);
        let bands = p.bands.iter().flatten().flat_map(|&(_, lo, hi)| [lo, hi]);
        let theory = p
            .theory
            .iter()
            .filter(move |(t, _)| in_range(*t))
            .map(|&(_, y)| y);
        lines.chain(bands).chain(theory)
    });
    let (y0, y1) = minmax(&mut values).unwrap_or((0.0, 1.0));
    let pad = if y1 > y0 {
        0.05 * (y1 - y0)
    } else {
        0.1 * y0.abs().max(1.0)
    };
    ((t0, t1), (y0 - pad, y1 + pad))
}

/// A panel's chart: log time axis, linear value axis.
type Chart<'a, DB> = ChartContext<'a, DB, Cartesian2d<LogCoord<f64>, RangedCoordf64>>;

fn style(colour: RGBColor) -> ShapeStyle {
    colour.stroke_width(2)
}

fn draw_line<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    points: &[(f64, f64)],
    dash: Dash,
    colour: RGBColor,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let st = style(colour);
    if points.len() == 1 {
        chart.draw_series(std::iter::once(Circle::new(points[0], 3, colour.filled())))?;
        return Ok(());
    }
    let pts = points.iter().copied();
    match dash {
        Dash::Solid => {
            chart.draw_series(LineSeries::new(pts, st))?;
        }
        Dash::Dashed => {
            chart.draw_series(DashedLineSeries::new(pts, 10, 6, st))?;
        }
        Dash::Dotted => {
            chart.draw_series(DashedLineSeries::new(pts, 2, 5, st))?;
        }
    }
    Ok(())
}

/// Adds a legend entry (an invisible series) with a line sample of `dash`.
fn legend_entry<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    label: &str,
    dash: Dash,
    colour: RGBColor,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let st = style(colour);
    let anno = chart
        .draw_series(std::iter::empty::<PathElement<(f64, f64)>>())?
        .label(label);
    match dash {
        Dash::Solid => {
            anno.legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], st));
        }
        Dash::Dashed => {
            anno.legend(move |(x, y)| {
                EmptyElement::at((x, y))
                    + PathElement::new(vec![(0, 0), (9, 0)], st)
                    + PathElement::new(vec![(15, 0), (24, 0)], st)
            });
        }
        Dash::Dotted => {
            anno.legend(move |(x, y)| {
                EmptyElement::at((x, y))
                    + PathElement::new(vec![(0, 0), (2, 0)], st)
                    + PathElement::new(vec![(7, 0), (9, 0)], st)
                    + PathElement::new(vec![(14, 0), (16, 0)], st)
                    + PathElement::new(vec![(21, 0), (23, 0)], st)
            });
        }
    }
    Ok(())
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    panel: &Panel,
    runs: &[Run],
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let prepared: Vec<Vec<Prepared>> = runs
        .iter()
        .map(|run| panel.curves.iter().map(|c| prepare(run, c)).collect())
        .collect();
    let ((t0, t1), (y0, y1)) = ranges(&prepared, time_range(runs));
    let mut chart = ChartBuilder::on(area)
        .caption(panel.caption, (FONT, 26))
        .margin(15)
        .margin_right(40)
        .x_label_area_size(60)
        .y_label_area_size(85)
        .build_cartesian_2d((t0..t1).log_scale(), y0..y1)?;
    chart
        .configure_mesh()
        .x_desc("t (sweeps)")
        .y_desc(panel.y_desc)
        .axis_desc_style((FONT, 20))
        .label_style((FONT, 16))
        .x_label_formatter(&|v| format_tick(*v))
        .y_label_formatter(&|v| format_tick(*v))
        .bold_line_style(BLACK.mix(0.12))
        .light_line_style(BLACK.mix(0.04))
        // Evenly spaced minor lines would mislead on a log axis.
        .x_max_light_lines(0)
        .y_max_light_lines(1)
        .draw()?;

    for (i, per_curve) in prepared.iter().enumerate() {
        let fill = series_colour(i).mix(0.22).filled();
        for band in per_curve.iter().flat_map(|p| &p.bands) {
            if band.len() < 2 {
                continue;
            }
            let outline: Vec<(f64, f64)> = band
                .iter()
                .map(|&(t, _, hi)| (t, hi))
                .chain(band.iter().rev().map(|&(t, lo, _)| (t, lo)))
                .collect();
            chart.draw_series(std::iter::once(Polygon::new(outline, fill)))?;
        }
    }
    let mut any_theory = false;
    let mut any_data = false;
    for (i, per_curve) in prepared.iter().enumerate() {
        let colour = series_colour(i);
        for (p, curve) in per_curve.iter().zip(&panel.curves) {
            for line in &p.lines {
                any_data = true;
                draw_line(&mut chart, line, curve.dash, colour)?;
            }
            // Theory outside the sampled times would run off the axes.
            let theory: Vec<(f64, f64)> = p
                .theory
                .iter()
                .copied()
                .filter(|(t, _)| (t0..=t1).contains(t))
                .collect();
            if !theory.is_empty() {
                any_theory = true;
                draw_line(&mut chart, &theory, Dash::Dotted, colour)?;
            }
        }
    }

    for (i, run) in runs.iter().enumerate() {
        legend_entry(&mut chart, &run.label, Dash::Solid, series_colour(i))?;
    }
    if panel.curves.len() > 1 {
        for curve in &panel.curves {
            legend_entry(&mut chart, curve.name, curve.dash, BLACK)?;
        }
    }
    if any_theory {
        legend_entry(&mut chart, "theory (M10 fit)", Dash::Dotted, BLACK)?;
    }
    chart
        .configure_series_labels()
        .position(panel.legend.clone())
        .margin(12)
        .label_font((FONT, 18))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK.mix(0.4))
        .draw()?;

    if !any_data {
        let (w, h) = area.dim_in_pixel();
        area.draw(&Text::new(
            "no finite values",
            (w as i32 / 2 - 70, h as i32 / 2),
            (FONT, 22).into_font().color(&BLACK.mix(0.6)),
        ))?;
    }
    Ok(())
}

fn draw_figure<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    figure: &Figure,
    runs: &[Run],
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    root.fill(&WHITE)?;
    let areas = root.split_evenly((1, figure.panels.len()));
    for (area, panel) in areas.iter().zip(&figure.panels) {
        draw_panel(area, panel, runs)?;
    }
    root.present()
}

/// Draws `figure` into `out/<stem>.png` and `out/<stem>.svg`.
pub(super) fn write_figure(
    figure: &Figure,
    runs: &[Run],
    out: &Path,
) -> Result<[PathBuf; 2], PlotError> {
    let (w, h) = FIGURE_SIZE;
    let png_path = out.join(format!("{}.png", figure.stem));
    let svg_path = out.join(format!("{}.svg", figure.stem));

    let mut pixels = vec![255u8; w as usize * h as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut pixels, (w, h)).into_drawing_area();
        draw_figure(&root, figure, runs).map_err(|e| PictureError::draw(&png_path, e))?;
    }
    write_rgb_png(&png_path, w, h, &pixels)?;

    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (w, h)).into_drawing_area();
        draw_figure(&root, figure, runs).map_err(|e| PictureError::draw(&svg_path, e))?;
    }
    fs::write(&svg_path, svg).map_err(|source| PlotError::Io {
        path: svg_path.clone(),
        source,
    })?;
    Ok([png_path, svg_path])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn missing_values_break_lines_and_t0_is_dropped() {
        let t = [
            Some(0.0),
            Some(1.0),
            Some(2.0),
            Some(3.0),
            Some(4.0),
            None,
            Some(6.0),
        ];
        let y = [
            Some(9.0),
            Some(1.0),
            None,
            Some(3.0),
            Some(4.0),
            Some(5.0),
            Some(6.0),
        ];
        assert_eq!(
            segments(&t, &y),
            vec![
                vec![(1.0, 1.0)],
                vec![(3.0, 3.0), (4.0, 4.0)],
                vec![(6.0, 6.0)]
            ]
        );
        let se = [
            Some(1.0),
            Some(0.5),
            Some(0.5),
            None,
            Some(1.0),
            Some(1.0),
            Some(1.0),
        ];
        assert_eq!(
            band_segments(&t, &y, &se),
            vec![
                vec![(1.0, 0.5, 1.5)],
                vec![(4.0, 3.0, 5.0)],
                vec![(6.0, 5.0, 7.0)]
            ]
        );
    }
}
