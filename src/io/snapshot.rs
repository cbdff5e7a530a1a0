//! Pictures of the lattice: a PNG of the whole lattice under a title strip
//! ([`write_snapshot_png_titled`], streamed row by row), or the lattice
//! drawn into a figure's panel with plotters, as PNG and SVG alike
//! ([`draw_lattice`], with a zoom window framing one cluster,
//! [`cluster_window`]).
//!
//! Conventions:
//! - x to the right, y *down*, origin top left. At [`Scale::PixelsPerSite`]
//!   `n`, site (x, y) covers pixel columns `x*n..(x+1)*n` and rows
//!   `y*n..(y+1)*n`.
//! - Empty sites are white.
//! - Each cluster has a colour chosen by a deterministic hash of its id into
//!   a palette of 24 well-separated colours (24 hues, 15 degrees apart, at
//!   alternating brightness). Neighbouring clusters
//!   can share a colour; outlines keep aggregates apart.
//! - Immobile aggregates (`mobile == false`) are filled with the saturated
//!   colour and, from 3 pixels per site, outlined: each side of a site that
//!   faces a site not of the same cluster (or the image edge) gets a
//!   one-pixel line in the fill darkened to 45 %.
//! - Mobile clusters are filled with a light tint of their colour (half white)
//!   and have no outline.
//!
//! Scale: without a requested scale ([`Scale::fit`]) a lattice of side L is
//! drawn at the largest n in `1..=`[`MAX_AUTO_SCALE`] pixels per site whose
//! image side `n L` stays within [`PIXEL_BUDGET`] (a 200 x 200 lattice
//! gives 800 x 800 pixels, L = 1000 gives 4000, L = 4000 one pixel per
//! site). A lattice wider than the budget is *downsampled*
//! ([`Scale::SitesPerPixel`] `b = ceil(L / PIXEL_BUDGET)`): pixel (i, j)
//! covers the block of sites `i*b..(i+1)*b` by `j*b..(j+1)*b` (cut at the
//! lattice's edge; the image is `ceil(L / b)` pixels wide) and is drawn in
//! the fill colour of the *first occupied site of its block*, in row-major
//! order (smallest y, then smallest x), white when the block is empty. So
//! every cell is seen (no cluster vanishes, however small), mobile cells
//! look denser than they are, and there are no outlines. A requested scale
//! ([`Scale::pixels_per_site`]) is kept as asked, up to an image side of
//! [`MAX_SIDE`].
//!
//! The occupied sites are checked and sorted row by row (4 bytes per cell);
//! each pixel row is then painted from the cells of its lattice row(s)
//! (neighbours for the outlines found by binary search) and handed to the
//! PNG encoder ([`crate::io::png::write_rgb_png_rows`]) before the next one:
//! nothing is allocated per site or per pixel of the image, only one row of
//! pixels and the title strip (drawn with plotters, with the embedded font).
//! Cost: time O(cells log cells + image pixels), memory O(cells + image
//! width).

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use thiserror::Error;

use super::png::{PictureError, write_rgb_png_rows};
use super::style::{FONT, ensure_font};
use crate::model::rates::mobile;
use crate::model::state::State;

/// Largest number of pixels per site [`Scale::fit`] chooses: a 200 x 200
/// lattice gives 800 x 800 pixels, and from 3 pixels per site aggregates
/// are outlined.
pub const MAX_AUTO_SCALE: u32 = 4;

/// Image side, in pixels, that [`Scale::fit`] stays within. 4096 pixels is
/// more than a screen shows and still opens in every viewer and browser; the
/// PNG stays a few MB, and L = 1000 (the largest lattice of the paper's
/// figures) is still drawn at 4 pixels per site, outlines included. Beyond
/// L = 4096 sites the lattice is downsampled.
pub const PIXEL_BUDGET: u64 = 4096;

/// Largest image side, in pixels, that a requested scale may give: a 16384
/// x 16384 picture is already 800 MB of pixels to encode (streamed, so not
/// held in memory), and many viewers refuse larger ones.
pub const MAX_SIDE: u64 = 16384;

/// Height in pixels of the title strip of [`write_snapshot_png_titled`].
pub const TITLE_HEIGHT: u32 = 36;

/// How lattice sites map to pixels (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scale {
    /// Each site is an `n` x `n` block of pixels (`n >= 1`).
    PixelsPerSite(u32),
    /// Each pixel covers a `b` x `b` block of sites (`b >= 1`), drawn in the
    /// colour of the block's first occupied site.
    SitesPerPixel(u32),
}

impl Scale {
    /// The scale for a lattice of side `l` when none is requested: the
    /// largest `n` in `1..=MAX_AUTO_SCALE` pixels per site with
    /// `n * l <= PIXEL_BUDGET`, else `ceil(l / PIXEL_BUDGET)` sites per
    /// pixel.
    pub fn fit(l: usize) -> Scale {
        let l = l.max(1) as u64;
        if l <= PIXEL_BUDGET {
            Scale::PixelsPerSite((PIXEL_BUDGET / l).min(u64::from(MAX_AUTO_SCALE)) as u32)
        } else {
            Scale::SitesPerPixel(l.div_ceil(PIXEL_BUDGET) as u32)
        }
    }

    /// A requested `n` pixels per site for a lattice of side `l`, checked:
    /// at least 1, and an image side `n * l` of at most [`MAX_SIDE`] (the
    /// error names the valid range).
    pub fn pixels_per_site(l: usize, n: u32) -> Result<Scale, SnapshotError> {
        let scale = Scale::PixelsPerSite(n);
        scale.side(l)?;
        Ok(scale)
    }

    /// The image side, in pixels, of a lattice of side `l` (not counting a
    /// title strip), checked as [`Scale::pixels_per_site`] says.
    pub fn side(self, l: usize) -> Result<u32, SnapshotError> {
        if l == 0 {
            return Err(SnapshotError::EmptyLattice);
        }
        match self {
            Scale::PixelsPerSite(0) | Scale::SitesPerPixel(0) => Err(SnapshotError::ZeroScale),
            Scale::PixelsPerSite(n) => {
                let side = (l as u64).saturating_mul(u64::from(n));
                if side > MAX_SIDE {
                    return Err(SnapshotError::TooLarge {
                        l,
                        scale: self,
                        side,
                    });
                }
                Ok(side as u32)
            }
            Scale::SitesPerPixel(b) => {
                let side = (l as u64).div_ceil(u64::from(b));
                if side > MAX_SIDE {
                    return Err(SnapshotError::TooLarge {
                        l,
                        scale: self,
                        side,
                    });
                }
                Ok(side as u32)
            }
        }
    }
}

impl std::fmt::Display for Scale {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Scale::PixelsPerSite(n) => write!(f, "{n} pixels per site"),
            Scale::SitesPerPixel(b) => write!(f, "{b} x {b} sites per pixel"),
        }
    }
}

/// The valid pixels per site for a lattice of side `l`, as the end of an
/// error message.
fn valid_scales(l: usize) -> String {
    match MAX_SIDE / l.max(1) as u64 {
        0 => format!(
            "no scale fits a lattice wider than {MAX_SIDE} sites; without a scale \
             it is downsampled to at most {PIXEL_BUDGET} pixels"
        ),
        max => format!("the scale must be in 1..={max} for L = {l}"),
    }
}

/// One occupied site: its position and the cluster it belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SnapshotCell {
    /// Column, `0..l`.
    pub x: u32,
    /// Row, `0..l` (drawn downwards).
    pub y: u32,
    /// Cluster id (any number; it only selects the colour and the outline).
    pub cluster: u32,
    /// Whether the cluster still moves (drawn light, without outline).
    pub mobile: bool,
}

/// The occupied sites of `state`, each with its cluster and whether that
/// cluster may still translate (n < n_c). O(n0).
pub fn snapshot_cells(state: &State) -> Vec<SnapshotCell> {
    let c = &state.clusters;
    c.cell_sites()
        .iter()
        .enumerate()
        .map(|(cell, &s)| {
            let (x, y) = state.lattice.xy(s);
            let id = c.cluster_of(cell as u32);
            SnapshotCell {
                x: x as u32,
                y: y as u32,
                cluster: id,
                mobile: mobile(state.params.n_c, c.size(id)),
            }
        })
        .collect()
}

/// Why a snapshot could not be made.
#[derive(Debug, Error)]
pub enum SnapshotError {
    /// The lattice side is zero.
    #[error("lattice side L must be at least 1, got 0")]
    EmptyLattice,
    /// The scale is zero.
    #[error("snapshot scale must be at least 1, got 0")]
    ZeroScale,
    /// The image would be too large.
    #[error(
        "a snapshot of L = {l} at {scale} would be {side} pixels wide, more than \
         {MAX_SIDE}: {}",
        valid_scales(*l)
    )]
    TooLarge {
        /// Lattice side.
        l: usize,
        /// The scale asked for.
        scale: Scale,
        /// Resulting image side in pixels.
        side: u64,
    },
    /// A cell lies outside the lattice.
    #[error("cell at ({x}, {y}) lies outside the {l} x {l} lattice")]
    OutOfLattice {
        /// Column of the cell.
        x: u32,
        /// Row of the cell.
        y: u32,
        /// Lattice side.
        l: usize,
    },
    /// Two cells occupy the same site.
    #[error("two cells occupy site ({x}, {y})")]
    DuplicateSite {
        /// Column of the site.
        x: u32,
        /// Row of the site.
        y: u32,
    },
    /// Drawing the title or writing the PNG failed.
    #[error(transparent)]
    Picture(#[from] PictureError),
}

const PALETTE_SIZE: u64 = 24;

/// SplitMix64 finaliser: spreads consecutive ids over the palette.
fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// HSV (h in degrees, s and v in 0..=1) to 8-bit RGB.
fn hsv(h: f64, s: f64, v: f64) -> [u8; 3] {
    let c = v * s;
    let hp = (h / 60.0).rem_euclid(6.0);
    let x = c * (1.0 - (hp % 2.0 - 1.0).abs());
    let (r, g, b) = match hp as u32 {
        0 => (c, x, 0.0),
        1 => (x, c, 0.0),
        2 => (0.0, c, x),
        3 => (0.0, x, c),
        4 => (x, 0.0, c),
        _ => (c, 0.0, x),
    };
    let m = v - c;
    [r, g, b].map(|u| ((u + m) * 255.0).round() as u8)
}

/// The saturated colour of `cluster`: hue `15 * k` degrees for palette
/// entry `k = hash(cluster) mod 24`, brighter for even `k`.
fn base_colour(cluster: u32) -> [u8; 3] {
    let k = mix(u64::from(cluster)) % PALETTE_SIZE;
    let v = if k.is_multiple_of(2) { 0.9 } else { 0.62 };
    hsv(15.0 * k as f64, 0.9, v)
}

/// Fill colour of the sites of `cluster`: the saturated palette colour for an
/// immobile aggregate, a light tint of it (mixed half and half with white) when mobile.
fn cluster_colour(cluster: u32, mobile: bool) -> [u8; 3] {
    let c = base_colour(cluster);
    if mobile {
        c.map(|u| ((f64::from(u) + 255.0) / 2.0).round() as u8)
    } else {
        c
    }
}

/// Outline colour of an immobile aggregate: its fill at 45% brightness.
fn outline_colour(cluster: u32) -> [u8; 3] {
    base_colour(cluster).map(|u| (0.45 * f64::from(u)).round() as u8)
}

/// How one site of the lattice row being drawn is painted at
/// [`Scale::PixelsPerSite`].
#[derive(Debug, Clone, Copy)]
struct SitePaint {
    /// Column of the site.
    x: usize,
    /// Fill colour.
    fill: [u8; 3],
    /// Outline colour.
    line: [u8; 3],
    /// Outlined sides: left, right, top, bottom.
    edge: [bool; 4],
}

/// The occupied sites of a lattice, checked and sorted by row, painted one
/// pixel row at a time ([`Raster::fill_row`]). Holds 4 bytes per cell, the
/// paint of one lattice row and, when downsampling, a flag per pixel column.
struct Raster<'a> {
    /// Lattice side.
    l: usize,
    /// The occupied sites.
    cells: &'a [SnapshotCell],
    /// Indices into `cells`, sorted by (y, x).
    order: Vec<u32>,
    /// Sites to pixels.
    scale: Scale,
    /// Image side in pixels.
    side: u32,
    /// The lattice row whose sites `paint` holds.
    painted_row: Option<usize>,
    /// The paint of the sites of `painted_row`, in x order.
    paint: Vec<SitePaint>,
    /// Downsampling: whether each pixel column of the row has been drawn.
    drawn: Vec<bool>,
}

impl<'a> Raster<'a> {
    /// Checks the lattice, the scale and the cells (inside the lattice, one
    /// per site) and sorts the cells by row. O(cells log cells).
    fn new(l: usize, cells: &'a [SnapshotCell], scale: Scale) -> Result<Self, SnapshotError> {
        let side = scale.side(l)?;
        if let Some(c) = cells
            .iter()
            .find(|c| c.x as usize >= l || c.y as usize >= l)
        {
            return Err(SnapshotError::OutOfLattice { x: c.x, y: c.y, l });
        }
        let at = |i: u32| {
            let c = &cells[i as usize];
            (c.y, c.x)
        };
        let mut order: Vec<u32> = (0..cells.len() as u32).collect();
        order.sort_unstable_by_key(|&i| at(i));
        if let Some(w) = order.windows(2).find(|w| at(w[0]) == at(w[1])) {
            let (y, x) = at(w[0]);
            return Err(SnapshotError::DuplicateSite { x, y });
        }
        let drawn = match scale {
            Scale::SitesPerPixel(_) => vec![false; side as usize],
            Scale::PixelsPerSite(_) => Vec::new(),
        };
        Ok(Raster {
            l,
            cells,
            order,
            scale,
            side,
            painted_row: None,
            paint: Vec::new(),
            drawn,
        })
    }

    /// Where the cells of lattice rows `y0..y1` lie in `order`. O(log cells).
    fn row_range(&self, y0: usize, y1: usize) -> std::ops::Range<usize> {
        let first = |y: usize| {
            self.order
                .partition_point(|&i| (self.cells[i as usize].y as usize) < y)
        };
        first(y0)..first(y1)
    }

    /// The cells of lattice rows `y0..y1`, sorted by (y, x). O(log cells).
    fn rows(&self, y0: usize, y1: usize) -> &[u32] {
        &self.order[self.row_range(y0, y1)]
    }

    /// The cluster at site (x, y), `None` when empty or outside the lattice
    /// (no wrapping: the image edge outlines). O(log cells).
    fn cluster_at(&self, x: i64, y: i64) -> Option<u32> {
        let l = self.l as i64;
        if x < 0 || y < 0 || x >= l || y >= l {
            return None;
        }
        let row = self.rows(y as usize, y as usize + 1);
        row.binary_search_by_key(&(x as u32), |&i| self.cells[i as usize].x)
            .ok()
            .map(|k| self.cells[row[k] as usize].cluster)
    }

    /// The paint of the sites of lattice row `y`, outlines from 3 pixels per
    /// site.
    fn paint_row(&self, y: usize, n: u32, paint: &mut Vec<SitePaint>) {
        paint.clear();
        let outlined = n >= 3;
        for &i in self.rows(y, y + 1) {
            let cell = self.cells[i as usize];
            let (x, y) = (i64::from(cell.x), i64::from(cell.y));
            let own = Some(cell.cluster);
            // Sides facing another cluster or nothing: left, right, top, bottom.
            let edge = if outlined && !cell.mobile {
                [
                    self.cluster_at(x - 1, y) != own,
                    self.cluster_at(x + 1, y) != own,
                    self.cluster_at(x, y - 1) != own,
                    self.cluster_at(x, y + 1) != own,
                ]
            } else {
                [false; 4]
            };
            paint.push(SitePaint {
                x: cell.x as usize,
                fill: cluster_colour(cell.cluster, cell.mobile),
                line: outline_colour(cell.cluster),
                edge,
            });
        }
    }

    /// Paints pixel row `py` (`0..side`) of the lattice into `out`
    /// (`side * 3` bytes). Rows are cheapest in increasing order: the paint
    /// of a lattice row is kept for its `n` pixel rows.
    fn fill_row(&mut self, py: u32, out: &mut [u8]) {
        out.fill(255);
        let mut put = |px: usize, colour: [u8; 3]| out[px * 3..px * 3 + 3].copy_from_slice(&colour);
        match self.scale {
            Scale::PixelsPerSite(n) => {
                let (y, dy) = ((py / n) as usize, py % n);
                if self.painted_row != Some(y) {
                    let mut paint = std::mem::take(&mut self.paint);
                    self.paint_row(y, n, &mut paint);
                    self.paint = paint;
                    self.painted_row = Some(y);
                }
                let s = n as usize;
                for site in &self.paint {
                    for dx in 0..n {
                        let on_edge = (site.edge[0] && dx == 0)
                            || (site.edge[1] && dx == n - 1)
                            || (site.edge[2] && dy == 0)
                            || (site.edge[3] && dy == n - 1);
                        let colour = if on_edge { site.line } else { site.fill };
                        put(site.x * s + dx as usize, colour);
                    }
                }
            }
            Scale::SitesPerPixel(b) => {
                let b = b as usize;
                let y0 = py as usize * b;
                self.drawn.fill(false);
                // Sorted by (y, x): the first cell met in a pixel column is
                // its block's first occupied site in row-major order.
                for k in self.row_range(y0, y0 + b) {
                    let cell = self.cells[self.order[k] as usize];
                    let px = cell.x as usize / b;
                    if !self.drawn[px] {
                        self.drawn[px] = true;
                        put(px, cluster_colour(cell.cluster, cell.mobile));
                    }
                }
            }
        }
    }
}

/// Renders the whole lattice into memory (the rows [`write_snapshot_png_titled`]
/// streams), for tests: `(side, rgb)`.
#[cfg(test)]
fn render_snapshot(
    l: usize,
    cells: &[SnapshotCell],
    scale: Scale,
) -> Result<(u32, Vec<u8>), SnapshotError> {
    let mut raster = Raster::new(l, cells, scale)?;
    let row = raster.side as usize * 3;
    let mut rgb = vec![0u8; row * raster.side as usize];
    for (py, out) in rgb.chunks_exact_mut(row).enumerate() {
        raster.fill_row(py as u32, out);
    }
    Ok((raster.side, rgb))
}

/// Font size, in pixels, of the title of [`write_snapshot_png_titled`].
const TITLE_FONT: u32 = 22;

/// Left margin, in pixels, of the title (and its right margin when the
/// image is widened for it).
const TITLE_MARGIN: u32 = 8;

/// Writes the lattice of side `l` with the given occupied sites as a PNG at
/// `scale` (colours and scales in the module docs), under a white strip of
/// [`TITLE_HEIGHT`] pixels holding `title` (e.g. `"t = 1000 sweeps"`),
/// drawn with plotters: `side` x `(side + TITLE_HEIGHT)` pixels for the
/// image side `side` of [`Scale::side`]. A title wider than the lattice
/// widens the image (white on the right of the lattice), so that it is never
/// cut off. The pixels are streamed to the file row by row; the file is not
/// created when the input is invalid.
pub fn write_snapshot_png_titled(
    path: &Path,
    l: usize,
    cells: &[SnapshotCell],
    scale: Scale,
    title: &str,
) -> Result<(), SnapshotError> {
    let mut raster = Raster::new(l, cells, scale)?;
    ensure_font();
    let font = (FONT, TITLE_FONT).into_font();
    let text_width = if title.is_empty() {
        0
    } else {
        font.box_size(title)
            .map_err(|e| PictureError::draw(path, e))?
            .0
            + 2 * TITLE_MARGIN
    };
    let w = raster.side.max(text_width);
    let h = raster.side + TITLE_HEIGHT;
    let row = w as usize * 3;
    let mut strip = vec![255u8; row * TITLE_HEIGHT as usize];
    {
        let root = BitMapBackend::with_buffer(&mut strip, (w, TITLE_HEIGHT)).into_drawing_area();
        let style = TextStyle::from(font).pos(Pos::new(HPos::Left, VPos::Center));
        root.draw(&Text::new(
            title,
            (TITLE_MARGIN as i32, TITLE_HEIGHT as i32 / 2),
            style,
        ))
        .and_then(|_| root.present())
        .map_err(|e| PictureError::draw(path, e))?;
    }
    let lattice = raster.side as usize * 3;
    Ok(write_rgb_png_rows(path, w, h, |y, out| {
        if y < TITLE_HEIGHT {
            out.copy_from_slice(&strip[y as usize * row..][..row]);
        } else {
            let (left, right) = out.split_at_mut(lattice);
            raster.fill_row(y - TITLE_HEIGHT, left);
            right.fill(255);
        }
    })?)
}

/// A square window of the lattice: the sites `x0..x0 + side` by
/// `y0..y0 + side`, taken modulo L (so it may wrap around a periodic
/// lattice).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Window {
    /// First column.
    pub x0: u32,
    /// First row.
    pub y0: u32,
    /// Width and height, in sites.
    pub side: u32,
}

/// A lattice drawn into a figure's panel ([`draw_lattice`]): the occupied
/// sites of an `l` x `l` lattice, the part shown and an optional framed
/// window (the part an inset zooms into).
#[derive(Debug, Clone, PartialEq)]
pub struct LatticeView {
    /// Lattice side.
    pub l: usize,
    /// The occupied sites.
    pub cells: Vec<SnapshotCell>,
    /// The part shown; `None`: the whole lattice.
    pub window: Option<Window>,
    /// A window outlined in black (e.g. the one an inset zooms into).
    pub frame: Option<Window>,
}

/// The smallest arc of the circle `0..l` that holds every value of
/// `values` (non-empty, each `< l`): `(start, length)`.
fn covering_arc(values: &mut [u32], l: u32) -> (u32, u32) {
    values.sort_unstable();
    let mut best = (values[0], values[values.len() - 1] - values[0] + 1);
    for w in values.windows(2) {
        // The arc starting after the gap w[0] -> w[1], wrapping round.
        let length = l - (w[1] - w[0]) + 1;
        if length < best.1 {
            best = (w[1], length);
        }
    }
    best
}

/// The square window that frames the cells of `cluster` with `margin`
/// empty sites around them (on a periodic lattice the cluster may wrap
/// around the edge); `None` when it has no cell.
pub fn cluster_window(
    l: usize,
    cells: &[SnapshotCell],
    cluster: u32,
    margin: u32,
) -> Option<Window> {
    let l = l as u32;
    let mut xs: Vec<u32> = cells
        .iter()
        .filter(|c| c.cluster == cluster)
        .map(|c| c.x)
        .collect();
    let mut ys: Vec<u32> = cells
        .iter()
        .filter(|c| c.cluster == cluster)
        .map(|c| c.y)
        .collect();
    if xs.is_empty() {
        return None;
    }
    let (x0, w) = covering_arc(&mut xs, l);
    let (y0, h) = covering_arc(&mut ys, l);
    let side = (w.max(h) + 2 * margin).min(l);
    // Centre the cluster's arc in the window.
    let start = |s: u32, len: u32| {
        let pad = (side - len.min(side)) / 2;
        (s + l - pad % l) % l
    };
    Some(Window {
        x0: start(x0, w),
        y0: start(y0, h),
        side,
    })
}

/// Draws `view` into `area`: the shown part of the lattice as large as the
/// area allows (square sites, centred), white sites empty, clusters in the
/// colours of the module docs (outlines from 4 pixels per site), a grey
/// border, and the framed window in black (in up to four pieces when it
/// wraps around the lattice's edge). Returns the pixels drawn on (cell
/// centres and the frame), relative to `area`, so that insets can avoid
/// them.
pub fn draw_lattice<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    view: &LatticeView,
) -> Result<Vec<(i32, i32)>, DrawingAreaErrorKind<DB::ErrorType>> {
    let l = view.l as u32;
    let window = view.window.unwrap_or(Window {
        x0: 0,
        y0: 0,
        side: l,
    });
    let (w, h) = area.dim_in_pixel();
    let px = f64::from(w.min(h)) / f64::from(window.side.max(1));
    let left = (f64::from(w) - px * f64::from(window.side)) / 2.0;
    let top = (f64::from(h) - px * f64::from(window.side)) / 2.0;
    // Site (dx, dy) of the window (may be fractional or outside) -> pixel.
    let at = |dx: f64, dy: f64| {
        (
            (left + px * dx).round() as i32,
            (top + px * dy).round() as i32,
        )
    };
    let rect = |dx: u32, dy: u32, size: u32| {
        [
            at(f64::from(dx), f64::from(dy)),
            at(f64::from(dx + size), f64::from(dy + size)),
        ]
    };
    let local = |x: u32, y: u32| {
        let dx = (x + l - window.x0) % l;
        let dy = (y + l - window.y0) % l;
        (dx < window.side && dy < window.side).then_some((dx, dy))
    };
    area.draw(&Rectangle::new(rect(0, 0, window.side), WHITE.filled()))?;
    let outlined = px >= 4.0;
    let grid: std::collections::HashMap<(u32, u32), u32> = if outlined {
        view.cells.iter().map(|c| ((c.x, c.y), c.cluster)).collect()
    } else {
        std::collections::HashMap::new()
    };
    let rgb = |c: [u8; 3]| RGBColor(c[0], c[1], c[2]);
    let mut drawn = Vec::new();
    for cell in &view.cells {
        let Some((dx, dy)) = local(cell.x, cell.y) else {
            continue;
        };
        drawn.push(at(f64::from(dx) + 0.5, f64::from(dy) + 0.5));
        let fill = rgb(cluster_colour(cell.cluster, cell.mobile));
        area.draw(&Rectangle::new(rect(dx, dy, 1), fill.filled()))?;
        if outlined && !cell.mobile {
            let line = rgb(outline_colour(cell.cluster));
            let other = |x: i64, y: i64| {
                let x = x.rem_euclid(i64::from(l)) as u32;
                let y = y.rem_euclid(i64::from(l)) as u32;
                grid.get(&(x, y)) != Some(&cell.cluster)
            };
            let [(x0, y0), (x1, y1)] = rect(dx, dy, 1);
            let (cx, cy) = (i64::from(cell.x), i64::from(cell.y));
            let sides = [
                (other(cx - 1, cy), [(x0, y0), (x0, y1)]),
                (other(cx + 1, cy), [(x1, y0), (x1, y1)]),
                (other(cx, cy - 1), [(x0, y0), (x1, y0)]),
                (other(cx, cy + 1), [(x0, y1), (x1, y1)]),
            ];
            for (edge, points) in sides {
                if edge {
                    area.draw(&PathElement::new(points.to_vec(), line.stroke_width(1)))?;
                }
            }
        }
    }
    area.draw(&Rectangle::new(
        rect(0, 0, window.side),
        BLACK.mix(0.35).stroke_width(1),
    ))?;
    if let Some(frame) = view.frame {
        // The frame's copies shifted by -L, clipped to the window.
        let side = f64::from(window.side);
        let start = |f0: u32, w0: u32| f64::from((f0 + l - w0) % l);
        for ox in [
            start(frame.x0, window.x0),
            start(frame.x0, window.x0) - f64::from(l),
        ] {
            for oy in [
                start(frame.y0, window.y0),
                start(frame.y0, window.y0) - f64::from(l),
            ] {
                let (x0, y0) = (ox.max(0.0), oy.max(0.0));
                let (x1, y1) = (
                    (ox + f64::from(frame.side)).min(side),
                    (oy + f64::from(frame.side)).min(side),
                );
                if x1 > x0 && y1 > y0 {
                    let corners = [at(x0, y0), at(x1, y1)];
                    area.draw(&Rectangle::new(corners, BLACK.stroke_width(2)))?;
                    let steps = 8;
                    for k in 0..=steps {
                        let f = f64::from(k) / f64::from(steps);
                        drawn.extend([
                            at(x0 + f * (x1 - x0), y0),
                            at(x0 + f * (x1 - x0), y1),
                            at(x0, y0 + f * (y1 - y0)),
                            at(x1, y0 + f * (y1 - y0)),
                        ]);
                    }
                }
            }
        }
    }
    Ok(drawn)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::png::decode_rgb_png;

    fn pixel(rgb: &[u8], width: u32, x: u32, y: u32) -> [u8; 3] {
        let p = ((y * width + x) * 3) as usize;
        [rgb[p], rgb[p + 1], rgb[p + 2]]
    }

    fn cell(x: u32, y: u32, cluster: u32, mobile: bool) -> SnapshotCell {
        SnapshotCell {
            x,
            y,
            cluster,
            mobile,
        }
    }

    /// A 3 x 3 immobile aggregate (cluster 7) at (2..5, 2..5), a mobile
    /// single cell (cluster 8) at (8, 1), on a 10 x 10 lattice.
    fn cells() -> Vec<SnapshotCell> {
        let mut cells: Vec<_> = (2..5)
            .flat_map(|y| (2..5).map(move |x| cell(x, y, 7, false)))
            .collect();
        cells.push(cell(8, 1, 8, true));
        cells
    }

    #[test]
    fn snapshot_png_has_lattice_size_and_colours() {
        let tmp = tempfile::tempdir().unwrap();
        let path = tmp.path().join("snap.png");
        write_snapshot_png_titled(&path, 10, &cells(), Scale::PixelsPerSite(4), "").unwrap();
        let (w, h, rgb) = decode_rgb_png(&path);
        assert_eq!((w, h), (40, 40 + TITLE_HEIGHT));
        assert_eq!(rgb.len(), (40 * h * 3) as usize);
        // The lattice's pixel (x, y), below the title strip.
        let at = |x: u32, y: u32| pixel(&rgb, w, x, TITLE_HEIGHT + y);
        // Interior pixel of an aggregate site: the aggregate colour.
        assert_eq!(at(3 * 4 + 1, 3 * 4 + 2), cluster_colour(7, false));
        // Left edge of the aggregate's left column: outline.
        assert_eq!(at(2 * 4, 3 * 4 + 1), outline_colour(7));
        // Between two sites of the same aggregate: no outline.
        assert_eq!(at(3 * 4, 3 * 4 + 1), cluster_colour(7, false));
        // The mobile cell: light tint, no outline.
        assert_eq!(at(8 * 4, 4), cluster_colour(8, true));
        // Empty sites are white.
        assert_eq!(at(0, 0), [255, 255, 255]);
        assert_eq!(at(39, 39), [255, 255, 255]);
    }

    #[test]
    fn default_scale_makes_200_lattice_800_pixels() {
        let (side, rgb) =
            render_snapshot(200, &[cell(199, 199, 1, false)], Scale::fit(200)).unwrap();
        assert_eq!(side, 800);
        assert_eq!(rgb.len(), 800 * 800 * 3);
    }

    #[test]
    fn the_fitted_scale_keeps_the_image_within_the_budget() {
        let fit = |l: usize| (Scale::fit(l), Scale::fit(l).side(l).unwrap());
        assert_eq!(fit(200), (Scale::PixelsPerSite(4), 800));
        assert_eq!(fit(1000), (Scale::PixelsPerSite(4), 4000));
        assert_eq!(fit(1500), (Scale::PixelsPerSite(2), 3000));
        assert_eq!(fit(4000), (Scale::PixelsPerSite(1), 4000));
        assert_eq!(fit(4096), (Scale::PixelsPerSite(1), 4096));
        assert_eq!(fit(4097), (Scale::SitesPerPixel(2), 2049));
        assert_eq!(fit(20000), (Scale::SitesPerPixel(5), 4000));
        assert_eq!(fit(46340), (Scale::SitesPerPixel(12), 3862));
        for l in [1, 7, 1024, 1025, 4095, 8192, 8193, 12289, 46340] {
            let (scale, side) = fit(l);
            assert!(u64::from(side) <= PIXEL_BUDGET, "L = {l}: {scale:?}");
            // The largest scale within the budget: one more would exceed it.
            match scale {
                Scale::PixelsPerSite(n) => assert!(
                    n == MAX_AUTO_SCALE || (l as u64) * u64::from(n + 1) > PIXEL_BUDGET,
                    "L = {l}: {n}"
                ),
                Scale::SitesPerPixel(b) => {
                    assert!((l as u64).div_ceil(u64::from(b - 1)) > PIXEL_BUDGET)
                }
            }
        }
    }

    #[test]
    fn a_too_large_scale_names_the_valid_range() {
        assert_eq!(
            Scale::pixels_per_site(5000, 3).unwrap(),
            Scale::PixelsPerSite(3)
        );
        let err = Scale::pixels_per_site(5000, 4).unwrap_err();
        assert!(matches!(
            err,
            SnapshotError::TooLarge {
                l: 5000,
                scale: Scale::PixelsPerSite(4),
                side: 20000
            }
        ));
        let text = err.to_string();
        assert!(
            text.contains("at 4 pixels per site") && text.contains("1..=3 for L = 5000"),
            "{text}"
        );
        let text = Scale::pixels_per_site(20000, 1).unwrap_err().to_string();
        assert!(
            text.contains("no scale fits") && text.contains("downsampled"),
            "{text}"
        );
        assert!(matches!(
            Scale::pixels_per_site(10, 0),
            Err(SnapshotError::ZeroScale)
        ));
    }

    /// Each pixel is its block's first occupied site in row-major order
    /// (smallest y, then smallest x), white when the block is empty; the
    /// blocks at the far edge are cut (5 sites at 2 per pixel: 3 pixels).
    #[test]
    fn downsampling_draws_the_first_occupied_site_of_each_block() {
        let cells = [
            // Block (0, 0): (1, 0) comes before (0, 1).
            cell(0, 1, 1, false),
            cell(1, 0, 2, true),
            // Block (1, 0): the same row, smaller x first.
            cell(3, 1, 3, false),
            cell(2, 1, 4, false),
            // Block (2, 2): the cut corner block, one site.
            cell(4, 4, 5, true),
        ];
        let (side, rgb) = render_snapshot(5, &cells, Scale::SitesPerPixel(2)).unwrap();
        assert_eq!(side, 3);
        let expected = |x: u32, y: u32| match (x, y) {
            (0, 0) => cluster_colour(2, true),
            (1, 0) => cluster_colour(4, false),
            (2, 2) => cluster_colour(5, true),
            _ => [255, 255, 255],
        };
        for y in 0..3 {
            for x in 0..3 {
                assert_eq!(pixel(&rgb, 3, x, y), expected(x, y), "pixel ({x}, {y})");
            }
        }
    }

    /// L = 20000 is drawn 4000 pixels wide, 5 x 5 sites a pixel.
    #[test]
    fn a_lattice_wider_than_the_budget_is_downsampled_to_it() {
        let tmp = tempfile::tempdir().unwrap();
        let path = tmp.path().join("big.png");
        let cells = [
            cell(4, 1, 1, false),
            cell(0, 3, 2, true),
            cell(19_999, 19_999, 3, false),
            cell(12_345, 6_789, 4, true),
        ];
        let l = 20_000;
        write_snapshot_png_titled(&path, l, &cells, Scale::fit(l), "t = 1 sweeps").unwrap();
        let (w, h, rgb) = decode_rgb_png(&path);
        assert_eq!((w, h), (4000, 4000 + TITLE_HEIGHT));
        let at = |x: u32, y: u32| pixel(&rgb, w, x, TITLE_HEIGHT + y);
        assert_eq!(at(0, 0), cluster_colour(1, false));
        assert_eq!(at(3999, 3999), cluster_colour(3, false));
        assert_eq!(at(12_345 / 5, 6_789 / 5), cluster_colour(4, true));
        let coloured = (0..4000)
            .flat_map(|y| (0..4000).map(move |x| (x, y)))
            .filter(|&(x, y)| at(x, y) != [255, 255, 255])
            .count();
        assert_eq!(coloured, 3);
    }

    #[test]
    fn small_scale_has_no_outline() {
        let (_, rgb) = render_snapshot(10, &cells(), Scale::PixelsPerSite(2)).unwrap();
        assert_eq!(pixel(&rgb, 20, 4, 6), cluster_colour(7, false));
    }

    #[test]
    fn palette_is_deterministic_varied_and_never_white() {
        let colours: std::collections::HashSet<_> =
            (0..200).map(|id| cluster_colour(id, false)).collect();
        assert!(colours.len() >= 20, "only {} colours", colours.len());
        for id in 0..200 {
            let (agg, mob) = (cluster_colour(id, false), cluster_colour(id, true));
            assert_eq!(agg, cluster_colour(id, false));
            assert_ne!(agg, mob);
            assert_ne!(mob, [255, 255, 255]);
            // Mobile tints are lighter than aggregates, outlines darker.
            let sum = |c: [u8; 3]| c.iter().map(|&u| u32::from(u)).sum::<u32>();
            assert!(sum(mob) > sum(agg) && sum(outline_colour(id)) < sum(agg));
        }
    }

    #[test]
    fn bad_input_is_an_error() {
        assert!(matches!(
            render_snapshot(10, &[cell(10, 0, 1, false)], Scale::PixelsPerSite(4)),
            Err(SnapshotError::OutOfLattice { x: 10, y: 0, l: 10 })
        ));
        assert!(matches!(
            render_snapshot(
                10,
                &[cell(1, 1, 1, false), cell(1, 1, 2, true)],
                Scale::PixelsPerSite(4)
            ),
            Err(SnapshotError::DuplicateSite { x: 1, y: 1 })
        ));
        assert!(matches!(
            render_snapshot(10, &[], Scale::PixelsPerSite(0)),
            Err(SnapshotError::ZeroScale)
        ));
        assert!(matches!(
            render_snapshot(0, &[], Scale::PixelsPerSite(4)),
            Err(SnapshotError::EmptyLattice)
        ));
        assert!(matches!(
            render_snapshot(10_000, &[], Scale::PixelsPerSite(4)),
            Err(SnapshotError::TooLarge { side: 40_000, .. })
        ));
        let missing = std::env::temp_dir().join("cellagg-no-such-dir/x/snap.png");
        let err =
            write_snapshot_png_titled(&missing, 4, &[], Scale::PixelsPerSite(1), "t").unwrap_err();
        assert!(err.to_string().contains("snap.png"), "{err}");
    }

    #[test]
    fn a_title_wider_than_the_lattice_widens_the_image() {
        let tmp = tempfile::tempdir().unwrap();
        let path = tmp.path().join("small.png");
        // L = 30 at 4 pixels a site: 120 pixels, less than the title.
        write_snapshot_png_titled(&path, 30, &cells(), Scale::fit(30), "t = 100 sweeps").unwrap();
        let (w, h, rgb) = decode_rgb_png(&path);
        assert!(w > 120, "width {w}");
        assert_eq!(h, 120 + TITLE_HEIGHT);
        // The title ends before the right margin: its last dark pixel lies
        // at least a margin away from the edge.
        let dark_right = (0..TITLE_HEIGHT)
            .flat_map(|y| (0..w).map(move |x| (x, y)))
            .filter(|&(x, y)| pixel(&rgb, w, x, y).iter().all(|&u| u < 100))
            .map(|(x, _)| x)
            .max()
            .unwrap();
        assert!(dark_right + TITLE_MARGIN / 2 < w, "{dark_right} of {w}");
        // The lattice keeps its pixels; the widened part is white.
        assert_eq!(
            pixel(&rgb, w, 3 * 4 + 1, TITLE_HEIGHT + 3 * 4 + 2),
            cluster_colour(7, false)
        );
        assert_eq!(pixel(&rgb, w, w - 1, h - 1), [255, 255, 255]);
    }

    #[test]
    fn cluster_windows_frame_clusters_across_the_edge() {
        assert_eq!(covering_arc(&mut [3, 4, 5], 10), (3, 3));
        assert_eq!(covering_arc(&mut [0, 9, 1], 10), (9, 3));
        let cells = [
            cell(9, 5, 1, false),
            cell(0, 5, 1, false),
            cell(4, 4, 2, false),
        ];
        let w = cluster_window(10, &cells, 1, 1).unwrap();
        assert_eq!(w.side, 4);
        assert_eq!((w.x0, w.y0), (8, 4));
        assert_eq!(cluster_window(10, &cells, 3, 1), None);
    }

    #[test]
    fn titled_snapshot_has_a_strip_with_text() {
        let tmp = tempfile::tempdir().unwrap();
        let path = tmp.path().join("titled.png");
        write_snapshot_png_titled(&path, 50, &cells(), Scale::fit(50), "t = 1000 sweeps").unwrap();
        let (w, h, rgb) = decode_rgb_png(&path);
        assert_eq!((w, h), (200, 200 + TITLE_HEIGHT));
        let strip = &rgb[..(w * TITLE_HEIGHT * 3) as usize];
        let dark = strip
            .chunks(3)
            .filter(|p| p.iter().all(|&u| u < 100))
            .count();
        assert!(dark > 20, "title strip has {dark} dark pixels");
        // The lattice sits below the strip.
        assert_eq!(
            pixel(&rgb, w, 3 * 4 + 1, TITLE_HEIGHT + 3 * 4 + 2),
            cluster_colour(7, false)
        );
    }
}
