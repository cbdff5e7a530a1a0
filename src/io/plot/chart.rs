//! The one figure drawer: a [`Figure`] is a grid of [`Panel`]s, each a
//! chart of lines ([`Chart`]), a heat map ([`Heatmap`]) or a lattice
//! ([`LatticeView`]), with a letter, a title, lines of parameters under it
//! and optional insets; [`write_figure`] draws it into `<stem>.png` and
//! `<stem>.svg` with the same content.
//!
//! Conventions:
//! - Every chart axis comes from [`super::axis`] (linear or log, ticks in
//!   one format); a point a log axis cannot show breaks its line.
//! - A [`Line`] is a series of points (a non-finite value breaks it), an
//!   optional band (mean ± 1 standard error, at 22 % opacity), optional
//!   filled markers at its points and hollow circles for points that rest
//!   on one replica.
//! - The legend (labelled lines, then the black entries that explain line
//!   styles) and the insets are placed in the corners of the plotting area
//!   where they cover the fewest drawn points ([`super::legend`]), so they
//!   never hide a curve when a free corner exists.
//! - Text uses the embedded DejaVu Sans ([`crate::io::style`]).
//!
//! Cost: O(points) per chart, O(cells) per lattice; a figure takes
//! milliseconds to tens of milliseconds.

use std::fs;
use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::PlotError;
use super::axis::{Axis, AxisSpec, Ticked};
use super::legend::{Rect, place};
use crate::io::png::{PictureError, write_rgb_png};
use crate::io::snapshot::{LatticeView, draw_lattice};
use crate::io::style::FONT;

/// How a line is stroked.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stroke {
    /// Continuous.
    Solid,
    /// Dashes of 10 pixels.
    Dashed,
    /// Dots.
    Dotted,
    /// Dashes of 18 pixels.
    LongDash,
}

/// One series of a chart.
#[derive(Debug, Clone, PartialEq)]
pub struct Line {
    /// Legend text (`None`: not in the legend).
    pub label: Option<String>,
    /// Colour of the line, band and markers.
    pub colour: RGBColor,
    /// Stroke of the line.
    pub stroke: Stroke,
    /// Points `(x, y)` in data units; a non-finite y breaks the line.
    pub points: Vec<(f64, f64)>,
    /// Band `(x, lo, hi)`; a non-finite bound breaks it.
    pub band: Vec<(f64, f64, f64)>,
    /// Points drawn only as hollow circles (values resting on one replica).
    pub hollow: Vec<(f64, f64)>,
    /// Filled circles at the points.
    pub markers: bool,
}

impl Line {
    /// A line without band, markers or hollow points.
    pub fn new(label: Option<String>, colour: RGBColor, stroke: Stroke) -> Line {
        Line {
            label,
            colour,
            stroke,
            points: Vec::new(),
            band: Vec::new(),
            hollow: Vec::new(),
            markers: false,
        }
    }
}

/// Axes and lines.
#[derive(Debug, Clone, PartialEq)]
pub struct Chart {
    /// Horizontal axis.
    pub x: AxisSpec,
    /// Vertical axis.
    pub y: AxisSpec,
    /// The series, drawn in order (bands first).
    pub lines: Vec<Line>,
    /// Black legend entries explaining line styles, after the lines'.
    pub key: Vec<(String, Stroke)>,
    /// Whether to draw a legend.
    pub legend: bool,
}

/// A value over two categorical axes, one coloured cell each.
#[derive(Debug, Clone, PartialEq)]
pub struct Heatmap {
    /// Horizontal axis label and its categories, left to right.
    pub x: (String, Vec<String>),
    /// Vertical axis label and its categories, bottom to top.
    pub y: (String, Vec<String>),
    /// `values[j][i]`: the cell of y category j and x category i.
    pub values: Vec<Vec<Option<f64>>>,
    /// What the colour means.
    pub value_label: String,
}

/// What a panel shows.
#[derive(Debug, Clone, PartialEq)]
pub enum Body {
    /// Axes and lines.
    Chart(Chart),
    /// A heat map.
    Heatmap(Heatmap),
    /// A lattice.
    Lattice(LatticeView),
}

/// A small panel drawn inside a panel's plotting area.
#[derive(Debug, Clone, PartialEq)]
pub struct Inset {
    /// A short title above it.
    pub title: String,
    /// What it shows (a chart inset draws no legend).
    pub body: Body,
    /// Its side as a fraction of the plotting area's width (0..1).
    pub fraction: f64,
}

/// One panel of a figure.
#[derive(Debug, Clone, PartialEq)]
pub struct Panel {
    /// Panel letter (`a` gives `(a)` before the title).
    pub letter: Option<char>,
    /// Title.
    pub title: String,
    /// Lines of smaller text under the title (parameters, replicas).
    pub subtitle: Vec<String>,
    /// What it shows.
    pub body: Body,
    /// Insets.
    pub insets: Vec<Inset>,
}

/// A figure: panels in a grid, an optional title above and notes below.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    /// File stem: `<stem>.png` and `<stem>.svg`.
    pub stem: String,
    /// Title over the whole figure.
    pub title: Option<String>,
    /// Notes under the panels (each wrapped to the figure's width).
    pub notes: Vec<String>,
    /// The panels, row by row.
    pub panels: Vec<Panel>,
    /// Panels per row.
    pub columns: usize,
    /// Size of one panel, pixels.
    pub panel_size: (u32, u32),
}

const TITLE_FONT: u32 = 24;
const PANEL_TITLE_FONT: u32 = 21;
const SUBTITLE_FONT: u32 = 15;
const NOTE_FONT: u32 = 14;
const AXIS_FONT: u32 = 18;
const TICK_FONT: u32 = 15;
const LEGEND_FONT: u32 = 15;
const LEGEND_ROW: i32 = 21;
const LEGEND_SAMPLE: i32 = 28;

impl Figure {
    /// The notes broken into lines that fit the figure's width (at word
    /// boundaries, by the embedded font's measure).
    fn note_lines(&self) -> Vec<String> {
        crate::io::style::ensure_font();
        let width = self.panel_size.0 * self.columns.max(1) as u32;
        let font = (FONT, NOTE_FONT).into_font();
        let fits = |s: &str| font.box_size(s).map_or(true, |(w, _)| w + 24 <= width);
        let mut lines = Vec::new();
        for note in &self.notes {
            let mut line = String::new();
            for word in note.split(' ') {
                let candidate = if line.is_empty() {
                    word.to_owned()
                } else {
                    format!("{line} {word}")
                };
                if fits(&candidate) || line.is_empty() {
                    line = candidate;
                } else {
                    lines.push(std::mem::replace(&mut line, word.to_owned()));
                }
            }
            if !line.is_empty() {
                lines.push(line);
            }
        }
        lines
    }

    /// Width and height in pixels.
    pub fn size(&self) -> (u32, u32) {
        let columns = self.columns.max(1);
        let rows = self.panels.len().div_ceil(columns).max(1);
        let title = if self.title.is_some() { 40 } else { 0 };
        let lines = self.note_lines().len() as u32;
        let notes = if lines == 0 { 0 } else { 12 + 19 * lines };
        (
            self.panel_size.0 * columns as u32,
            title + self.panel_size.1 * rows as u32 + notes,
        )
    }
}

type Drawn<DB> = Result<(), DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

fn text_style(size: u32, colour: RGBColor) -> TextStyle<'static> {
    TextStyle {
        color: colour.to_backend_color(),
        ..TextStyle::from((FONT, size).into_font())
    }
}

/// Draws `figure` on `root` (its whole size).
fn draw_figure<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, figure: &Figure) -> Drawn<DB> {
    root.fill(&WHITE)?;
    let (w, _) = root.dim_in_pixel();
    let mut top = 0;
    if let Some(title) = &figure.title {
        root.draw(&Text::new(
            title.clone(),
            (w as i32 / 2, 20),
            text_style(TITLE_FONT, BLACK).pos(Pos::new(HPos::Center, VPos::Center)),
        ))?;
        top = 40;
    }
    let (pw, ph) = figure.panel_size;
    let columns = figure.columns.max(1);
    for (i, panel) in figure.panels.iter().enumerate() {
        let (col, row) = ((i % columns) as u32, (i / columns) as u32);
        let area = root.clone().shrink((col * pw, top + row * ph), (pw, ph));
        draw_panel(&area, panel)?;
    }
    let rows = figure.panels.len().div_ceil(columns).max(1) as u32;
    let notes_top = top + rows * ph + 8;
    for (k, note) in figure.note_lines().iter().enumerate() {
        root.draw(&Text::new(
            note.clone(),
            (12, (notes_top + 19 * k as u32) as i32),
            text_style(NOTE_FONT, RGBColor(60, 60, 60)),
        ))?;
    }
    root.present()
}

/// Draws one panel: letter and title, subtitle lines, then its body.
fn draw_panel<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, panel: &Panel) -> Drawn<DB> {
    let title = match panel.letter {
        Some(c) => format!("({c}) {}", panel.title),
        None => panel.title.clone(),
    };
    area.draw(&Text::new(
        title,
        (14, 8),
        text_style(PANEL_TITLE_FONT, BLACK),
    ))?;
    for (k, line) in panel.subtitle.iter().enumerate() {
        area.draw(&Text::new(
            line.clone(),
            (14, 34 + 18 * k as i32),
            text_style(SUBTITLE_FONT, RGBColor(80, 80, 80)),
        ))?;
    }
    let head = 36 + 18 * panel.subtitle.len() as u32;
    let (w, h) = area.dim_in_pixel();
    let body = area.clone().shrink((0, head), (w, h.saturating_sub(head)));
    draw_body(&body, &panel.body, &panel.insets, 1.0)
}

/// Draws a body into `area` (fonts scaled by `scale`, smaller in insets).
fn draw_body<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    body: &Body,
    insets: &[Inset],
    scale: f64,
) -> Drawn<DB> {
    match body {
        Body::Chart(chart) => draw_chart(area, chart, insets, scale),
        Body::Heatmap(map) => draw_heatmap(area, map, scale),
        Body::Lattice(view) => {
            let (w, h) = area.dim_in_pixel();
            let inner = area
                .clone()
                .shrink((8, 4), (w.saturating_sub(16), h.saturating_sub(12)));
            let drawn = draw_lattice(&inner, view)?;
            let (iw, ih) = inner.dim_in_pixel();
            draw_insets(&inner, insets, &drawn, &[], (iw, ih), scale)
        }
    }
}

fn font_px(size: u32, scale: f64) -> u32 {
    ((f64::from(size) * scale).round() as u32).max(8)
}

/// Splits items into contiguous runs of the `Some` values (a `None` ends a
/// run).
fn contiguous<T>(items: impl Iterator<Item = Option<T>>) -> Vec<Vec<T>> {
    let mut out = Vec::new();
    let mut current = Vec::new();
    for item in items {
        match item {
            Some(v) => current.push(v),
            None => {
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

/// Contiguous runs of points in axis coordinates (a point without a
/// coordinate ends a run).
fn runs(points: &[(f64, f64)], x: &Axis, y: &Axis) -> Vec<Vec<(f64, f64)>> {
    contiguous(points.iter().map(|&(px, py)| x.coord(px).zip(y.coord(py))))
}

/// Contiguous runs of band points `(x, lo, hi)` in axis coordinates, the
/// bounds clamped into the axis (a lower bound a log axis cannot show sits
/// on the axis).
fn band_runs(band: &[(f64, f64, f64)], x: &Axis, y: &Axis) -> Vec<Vec<(f64, f64, f64)>> {
    contiguous(band.iter().map(|&(bx, lo, hi)| {
        x.coord(bx)
            .filter(|_| lo.is_finite() && hi.is_finite())
            .map(|cx| (cx, y.clamped(lo), y.clamped(hi)))
    }))
}

type Coords = Cartesian2d<Ticked, Ticked>;

fn draw_stroke<DB: DrawingBackend>(
    chart: &mut ChartContext<'_, DB, Coords>,
    points: Vec<(f64, f64)>,
    stroke: Stroke,
    style: ShapeStyle,
) -> Drawn<DB> {
    match stroke {
        Stroke::Solid => {
            chart.draw_series(LineSeries::new(points, style))?;
        }
        Stroke::Dashed => {
            chart.draw_series(DashedLineSeries::new(points, 10, 6, style))?;
        }
        Stroke::Dotted => {
            chart.draw_series(DashedLineSeries::new(points, 2, 5, style))?;
        }
        Stroke::LongDash => {
            chart.draw_series(DashedLineSeries::new(points, 18, 7, style))?;
        }
    }
    Ok(())
}

/// A legend's line sample at (x, y), `LEGEND_SAMPLE` pixels long.
fn sample_segments(stroke: Stroke) -> Vec<(i32, i32)> {
    match stroke {
        Stroke::Solid => vec![(0, LEGEND_SAMPLE)],
        Stroke::Dashed => vec![(0, 10), (16, LEGEND_SAMPLE)],
        Stroke::Dotted => (0..LEGEND_SAMPLE).step_by(7).map(|a| (a, a + 2)).collect(),
        Stroke::LongDash => vec![(0, 12), (18, LEGEND_SAMPLE)],
    }
}

/// One entry of a legend.
struct Entry {
    text: String,
    colour: RGBColor,
    stroke: Stroke,
    hollow: bool,
}

/// The legend of a chart in two boxes, placed apart: the labelled lines,
/// then the black entries that explain line styles (two small boxes find
/// free corners where one large box would cover a curve).
fn chart_entries(chart: &Chart) -> [Vec<Entry>; 2] {
    let series: Vec<Entry> = chart
        .lines
        .iter()
        .filter_map(|l| {
            l.label.as_ref().map(|text| Entry {
                text: text.clone(),
                colour: l.colour,
                stroke: l.stroke,
                hollow: false,
            })
        })
        .collect();
    let mut key: Vec<Entry> = chart
        .key
        .iter()
        .map(|(text, stroke)| Entry {
            text: text.clone(),
            colour: BLACK,
            stroke: *stroke,
            hollow: false,
        })
        .collect();
    if chart.lines.iter().any(|l| !l.hollow.is_empty()) {
        key.push(Entry {
            text: "one replica only".to_owned(),
            colour: BLACK,
            stroke: Stroke::Solid,
            hollow: true,
        });
    }
    [series, key]
}

/// The pixel size of a legend of `entries`.
fn legend_size(entries: &[Entry], font: u32) -> (u32, u32) {
    let desc = (FONT, font).into_font();
    let text_w = entries
        .iter()
        .map(|e| desc.box_size(&e.text).map_or(0, |(w, _)| w))
        .max()
        .unwrap_or(0);
    (
        text_w + LEGEND_SAMPLE as u32 + 26,
        LEGEND_ROW as u32 * entries.len() as u32 + 10,
    )
}

fn draw_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    entries: &[Entry],
    at: (i32, i32),
    size: (u32, u32),
    font: u32,
) -> Drawn<DB> {
    let (x, y) = at;
    area.draw(&Rectangle::new(
        [(x, y), (x + size.0 as i32, y + size.1 as i32)],
        WHITE.mix(0.9).filled(),
    ))?;
    area.draw(&Rectangle::new(
        [(x, y), (x + size.0 as i32, y + size.1 as i32)],
        BLACK.mix(0.4).stroke_width(1),
    ))?;
    for (k, e) in entries.iter().enumerate() {
        let cy = y + 6 + LEGEND_ROW * k as i32 + LEGEND_ROW / 2;
        let x0 = x + 8;
        if e.hollow {
            area.draw(&Circle::new(
                (x0 + LEGEND_SAMPLE / 2, cy),
                4,
                e.colour.stroke_width(2),
            ))?;
        } else {
            for (a, b) in sample_segments(e.stroke) {
                area.draw(&PathElement::new(
                    vec![(x0 + a, cy), (x0 + b, cy)],
                    e.colour.stroke_width(2),
                ))?;
            }
        }
        area.draw(&Text::new(
            e.text.clone(),
            (x0 + LEGEND_SAMPLE + 8, cy),
            text_style(font, BLACK).pos(Pos::new(HPos::Left, VPos::Center)),
        ))?;
    }
    Ok(())
}

/// Draws insets into the free corners of a plotting area of pixel size
/// `size`, given the drawn points (`occupied`, pixels relative to `area`)
/// and the boxes already placed there (legends).
fn draw_insets<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    insets: &[Inset],
    occupied: &[(i32, i32)],
    taken: &[Rect],
    size: (u32, u32),
    scale: f64,
) -> Drawn<DB> {
    let mut taken = taken.to_vec();
    for inset in insets {
        let side = (f64::from(size.0) * inset.fraction).round() as u32;
        let box_size = (side, side + 22);
        let (corner, _) = place(occupied, &taken, size, box_size);
        let (x, y) = corner.origin(size, box_size);
        taken.push(((x, y), box_size));
        area.draw(&Rectangle::new(
            [(x, y), (x + box_size.0 as i32, y + box_size.1 as i32)],
            WHITE.filled(),
        ))?;
        area.draw(&Rectangle::new(
            [(x, y), (x + box_size.0 as i32, y + box_size.1 as i32)],
            BLACK.mix(0.5).stroke_width(1),
        ))?;
        area.draw(&Text::new(
            inset.title.clone(),
            (x + 6, y + 4),
            text_style(font_px(SUBTITLE_FONT, scale * 0.9), BLACK),
        ))?;
        let inner = area
            .clone()
            .shrink((x + 2, y + 22), (box_size.0 - 4, box_size.1 - 24));
        draw_body(&inner, &inset.body, &[], 0.7 * scale)?;
    }
    Ok(())
}

/// The pixels (relative to the plotting area) that the lines of `chart`
/// pass through, every 3 pixels, and their hollow points.
fn occupied_pixels(
    chart: &Chart,
    x: &Axis,
    y: &Axis,
    to_pixel: &dyn Fn((f64, f64)) -> (i32, i32),
) -> Vec<(i32, i32)> {
    let mut occupied = Vec::new();
    for line in &chart.lines {
        for run in runs(&line.points, x, y) {
            for w in run.windows(2) {
                let (a, b) = (to_pixel(w[0]), to_pixel(w[1]));
                let steps = ((a.0 - b.0).abs().max((a.1 - b.1).abs()) / 3).max(1);
                occupied.extend(
                    (0..=steps)
                        .map(|s| (a.0 + (b.0 - a.0) * s / steps, a.1 + (b.1 - a.1) * s / steps)),
                );
            }
            occupied.extend(run.iter().map(|&p| to_pixel(p)));
        }
        occupied.extend(runs(&line.hollow, x, y).concat().into_iter().map(to_pixel));
    }
    occupied
}

/// A legend box placed: its entries and where it goes.
struct Placed {
    entries: Vec<Entry>,
    rect: Rect,
}

/// Where the legend boxes of `chart` go, and how many drawn points they
/// cover in all.
fn place_legends(
    chart: &Chart,
    occupied: &[(i32, i32)],
    size: (u32, u32),
    font: u32,
) -> (Vec<Placed>, usize) {
    let mut placed: Vec<Placed> = Vec::new();
    let mut taken: Vec<Rect> = Vec::new();
    let mut covered = 0;
    if chart.legend {
        for entries in chart_entries(chart).into_iter().filter(|e| !e.is_empty()) {
            let box_size = legend_size(&entries, font);
            let (corner, count) = place(occupied, &taken, size, box_size);
            let origin = corner.origin(size, box_size);
            covered += count;
            taken.push((origin, box_size));
            placed.push(Placed {
                entries,
                rect: (origin, box_size),
            });
        }
    }
    (placed, covered)
}

/// Draws a chart (and its legend and insets) into `area`. When no corner
/// leaves the legend clear of the curves, the value axis (unless its limits
/// are fixed) grows at the top by the legend's height, so that the legend
/// sits above the data.
fn draw_chart<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    chart: &Chart,
    insets: &[Inset],
    scale: f64,
) -> Drawn<DB> {
    let x = Axis::new(
        &chart.x,
        chart.lines.iter().flat_map(|l| {
            l.points
                .iter()
                .map(|p| p.0)
                .chain(l.hollow.iter().map(|p| p.0))
        }),
    );
    let mut y = Axis::new(
        &chart.y,
        chart.lines.iter().flat_map(|l| {
            let xs = &x;
            let visible = move |t: f64| xs.coord(t).is_some_and(|c| c >= xs.lo && c <= xs.hi);
            let points = l
                .points
                .iter()
                .chain(&l.hollow)
                .filter(move |p| visible(p.0) && p.1.is_finite())
                .map(|p| p.1);
            let band = l
                .band
                .iter()
                .filter(move |b| visible(b.0))
                .flat_map(|b| [b.1, b.2])
                .filter(|v| v.is_finite());
            points.chain(band).collect::<Vec<_>>()
        }),
    );
    let tick_font = font_px(TICK_FONT, scale);
    let legend_font = font_px(LEGEND_FONT, scale);
    let build = |y: &Axis| {
        let mut builder = ChartBuilder::on(area);
        builder
            .margin(font_px(10, scale))
            .margin_right(font_px(24, scale))
            .x_label_area_size(font_px(52, scale))
            .y_label_area_size(font_px(78, scale));
        builder.build_cartesian_2d(Ticked::from(&x), Ticked::from(y))
    };
    let mut ctx = build(&y)?;
    let layout = |ctx: &ChartContext<'_, DB, Coords>, y: &Axis| {
        let base = ctx.plotting_area().get_base_pixel();
        let to_pixel = |p: (f64, f64)| {
            let (px, py) = ctx.backend_coord(&p);
            (px - base.0, py - base.1)
        };
        let occupied = occupied_pixels(chart, &x, y, &to_pixel);
        let size = ctx.plotting_area().dim_in_pixel();
        let (placed, covered) = place_legends(chart, &occupied, size, legend_font);
        (occupied, size, placed, covered)
    };
    let (mut occupied, mut size, mut placed, covered) = layout(&ctx, &y);
    if covered > 0 && chart.y.limits.is_none() {
        let need: u32 =
            placed.iter().map(|p| p.rect.1.1).max().unwrap_or(0) + 2 * super::legend::GAP as u32;
        let h = f64::from(size.1.max(need + 1));
        let grow = (y.hi - y.lo) * f64::from(need) / (h - f64::from(need));
        y = Axis::with_range(y.scale, y.lo, y.hi + grow);
        ctx = build(&y)?;
        (occupied, size, placed, _) = layout(&ctx, &y);
    }
    let x_label = |v: &f64| x.label_at(*v);
    let y_label = |v: &f64| y.label_at(*v);
    ctx.configure_mesh()
        .x_desc(chart.x.label.clone())
        .y_desc(chart.y.label.clone())
        .axis_desc_style((FONT, font_px(AXIS_FONT, scale)))
        .label_style((FONT, tick_font))
        .x_label_formatter(&x_label)
        .y_label_formatter(&y_label)
        .bold_line_style(BLACK.mix(0.12))
        .light_line_style(BLACK.mix(0.05))
        .draw()?;

    // Bands first, then lines, markers and hollow points.
    for line in &chart.lines {
        let fill = line.colour.mix(0.22).filled();
        for run in band_runs(&line.band, &x, &y) {
            if run.len() < 2 {
                continue;
            }
            let outline: Vec<(f64, f64)> = run
                .iter()
                .map(|&(t, _, hi)| (t, hi))
                .chain(run.iter().rev().map(|&(t, lo, _)| (t, lo)))
                .collect();
            ctx.draw_series(std::iter::once(Polygon::new(outline, fill)))?;
        }
    }
    for line in &chart.lines {
        let style = line.colour.stroke_width(2);
        for run in runs(&line.points, &x, &y) {
            if run.len() == 1 || line.markers {
                ctx.draw_series(run.iter().map(|&p| Circle::new(p, 3, line.colour.filled())))?;
            }
            if run.len() > 1 {
                draw_stroke(&mut ctx, run, line.stroke, style)?;
            }
        }
        let hollow: Vec<(f64, f64)> = runs(&line.hollow, &x, &y).concat();
        ctx.draw_series(
            hollow
                .into_iter()
                .map(|p| Circle::new(p, 4, line.colour.stroke_width(2))),
        )?;
    }
    let plot = ctx.plotting_area().strip_coord_spec();
    if occupied.is_empty() && insets.is_empty() {
        plot.draw(&Text::new(
            "no finite values",
            (size.0 as i32 / 2, size.1 as i32 / 2),
            text_style(font_px(20, scale), RGBColor(100, 100, 100))
                .pos(Pos::new(HPos::Center, VPos::Center)),
        ))?;
    }
    let mut taken = Vec::new();
    for p in &placed {
        draw_legend(&plot, &p.entries, p.rect.0, p.rect.1, legend_font)?;
        taken.push(p.rect);
    }
    draw_insets(&plot, insets, &occupied, &taken, size, scale)
}

/// A colour of the "viridis" map at `u` in 0..=1 (linear between 5 stops).
fn viridis(u: f64) -> RGBColor {
    const STOPS: [(u8, u8, u8); 5] = [
        (68, 1, 84),
        (59, 82, 139),
        (33, 145, 140),
        (94, 201, 98),
        (253, 231, 37),
    ];
    let u = if u.is_finite() {
        u.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let pos = u * (STOPS.len() - 1) as f64;
    let i = (pos.floor() as usize).min(STOPS.len() - 2);
    let f = pos - i as f64;
    let mix = |a: u8, b: u8| (f64::from(a) + f * (f64::from(b) - f64::from(a))).round() as u8;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// The text of a heat-map cell: four significant digits.
pub(super) fn cell_text(v: f64) -> String {
    let digits = (3 - v.abs().log10().floor() as i32).clamp(0, 6) as usize;
    format!("{v:.digits$}")
}

fn draw_heatmap<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    map: &Heatmap,
    scale: f64,
) -> Drawn<DB> {
    let (w, h) = area.dim_in_pixel();
    let (left, bottom, right, top) = (110i32, 70i32, 120i32, 10i32);
    let nx = map.x.1.len().max(1) as i32;
    let ny = map.y.1.len().max(1) as i32;
    let cw = (w as i32 - left - right).max(nx) / nx;
    let ch = (h as i32 - top - bottom).max(ny) / ny;
    let finite: Vec<f64> = map
        .values
        .iter()
        .flatten()
        .flatten()
        .copied()
        .filter(|v| v.is_finite())
        .collect();
    let lo = finite.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = finite.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let unit = |v: f64| if hi > lo { (v - lo) / (hi - lo) } else { 0.5 };
    let font = font_px(TICK_FONT, scale);
    for (j, row) in map.values.iter().enumerate() {
        for (i, value) in row.iter().enumerate() {
            let x0 = left + cw * i as i32;
            let y0 = top + ch * (ny - 1 - j as i32);
            let (fill, text) = match value {
                Some(v) if v.is_finite() => (viridis(unit(*v)), cell_text(*v)),
                _ => (RGBColor(230, 230, 230), "–".to_owned()),
            };
            area.draw(&Rectangle::new(
                [(x0, y0), (x0 + cw, y0 + ch)],
                fill.filled(),
            ))?;
            area.draw(&Rectangle::new(
                [(x0, y0), (x0 + cw, y0 + ch)],
                WHITE.stroke_width(1),
            ))?;
            let dark = value.is_some_and(|v| unit(v) > 0.55);
            area.draw(&Text::new(
                text,
                (x0 + cw / 2, y0 + ch / 2),
                text_style(font, if dark { BLACK } else { WHITE })
                    .pos(Pos::new(HPos::Center, VPos::Center)),
            ))?;
        }
    }
    for (i, label) in map.x.1.iter().enumerate() {
        area.draw(&Text::new(
            label.clone(),
            (left + cw * i as i32 + cw / 2, top + ch * ny + 8),
            text_style(font, BLACK).pos(Pos::new(HPos::Center, VPos::Top)),
        ))?;
    }
    for (j, label) in map.y.1.iter().enumerate() {
        area.draw(&Text::new(
            label.clone(),
            (left - 8, top + ch * (ny - 1 - j as i32) + ch / 2),
            text_style(font, BLACK).pos(Pos::new(HPos::Right, VPos::Center)),
        ))?;
    }
    let axis_font = font_px(AXIS_FONT, scale);
    area.draw(&Text::new(
        map.x.0.clone(),
        (left + cw * nx / 2, top + ch * ny + 40),
        text_style(axis_font, BLACK).pos(Pos::new(HPos::Center, VPos::Top)),
    ))?;
    area.draw(&Text::new(
        map.y.0.clone(),
        (14, top + ch * ny / 2),
        text_style(axis_font, BLACK)
            .pos(Pos::new(HPos::Center, VPos::Center))
            .transform(FontTransform::Rotate270),
    ))?;
    // Colour bar with its range.
    let bx = left + cw * nx + 24;
    let bar_h = ch * ny;
    for k in 0..bar_h {
        let u = 1.0 - f64::from(k) / f64::from(bar_h.max(1));
        area.draw(&Rectangle::new(
            [(bx, top + k), (bx + 18, top + k + 1)],
            viridis(u).filled(),
        ))?;
    }
    if lo.is_finite() {
        for (v, y) in [(hi, top), (lo, top + bar_h)] {
            area.draw(&Text::new(
                cell_text(v),
                (bx + 24, y),
                text_style(font, BLACK).pos(Pos::new(HPos::Left, VPos::Center)),
            ))?;
        }
    }
    area.draw(&Text::new(
        map.value_label.clone(),
        (bx + 9, top + bar_h + 22),
        text_style(font, BLACK).pos(Pos::new(HPos::Center, VPos::Top)),
    ))?;
    Ok(())
}

/// Draws `figure` into `out/<stem>.png` and `out/<stem>.svg` and returns
/// both paths.
pub fn write_figure(figure: &Figure, out: &Path) -> Result<[PathBuf; 2], PlotError> {
    crate::io::style::ensure_font();
    let (w, h) = figure.size();
    let png_path = out.join(format!("{}.png", figure.stem));
    let svg_path = out.join(format!("{}.svg", figure.stem));
    let mut pixels = vec![255u8; w as usize * h as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut pixels, (w, h)).into_drawing_area();
        draw_figure(&root, figure).map_err(|e| PictureError::draw(&png_path, e))?;
    }
    write_rgb_png(&png_path, w, h, &pixels)?;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (w, h)).into_drawing_area();
        draw_figure(&root, figure).map_err(|e| PictureError::draw(&svg_path, e))?;
    }
    fs::write(&svg_path, svg).map_err(|error| PlotError::Io {
        path: svg_path.clone(),
        error,
    })?;
    Ok([png_path, svg_path])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::plot::axis::Scale;

    #[test]
    fn missing_values_and_log_zero_break_lines() {
        let x = Axis::new(&AxisSpec::new("t", Scale::Log), [1.0, 100.0]);
        let y = Axis::new(&AxisSpec::new("y", Scale::Linear), [0.0, 10.0]);
        let points = [
            (0.0, 1.0),
            (1.0, 1.0),
            (2.0, f64::NAN),
            (3.0, 3.0),
            (4.0, 4.0),
        ];
        let r = runs(&points, &x, &y);
        assert_eq!(r.len(), 2);
        assert_eq!(r[0], vec![(0.0, 1.0)]);
        assert_eq!(r[1].len(), 2);
        let band = [(1.0, 0.5, 1.5), (2.0, f64::NAN, 2.0), (3.0, 2.0, 4.0)];
        assert_eq!(band_runs(&band, &x, &y).len(), 2);
    }

    #[test]
    fn viridis_runs_from_purple_to_yellow() {
        assert_eq!(viridis(0.0), RGBColor(68, 1, 84));
        assert_eq!(viridis(1.0), RGBColor(253, 231, 37));
        assert_eq!(viridis(f64::NAN), viridis(0.0));
        assert_eq!(cell_text(32.6376), "32.64");
        assert_eq!(cell_text(0.0123456), "0.01235");
    }
}
