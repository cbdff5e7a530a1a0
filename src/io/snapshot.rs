//! Pictures of the lattice: each site a `scale` x `scale` block of a PNG
//! ([`write_snapshot_png_titled`]), or drawn into a figure's panel with
//! plotters, as PNG and SVG alike ([`draw_lattice`], with a zoom window
//! framing one cluster, [`cluster_window`]).
//!
//! Conventions:
//! - Site (x, y) covers pixel columns `x*scale..(x+1)*scale` and rows
//!   `y*scale..(y+1)*scale`: x to the right, y *down*, origin top left.
//! - Empty sites are white.
//! - Each cluster has a colour chosen by a deterministic hash of its id into
//!   a palette of 24 well-separated colours (24 hues, 15 degrees apart, at
//!   alternating brightness). Neighbouring clusters
//!   can share a colour; outlines keep aggregates apart.
//! - Immobile aggregates (`mobile == false`) are filled with the saturated
//!   colour and, when `scale >= 3`, outlined: each side of a site that faces a
//!   site not of the same cluster (or the image edge) gets a one-pixel line in
//!   the fill darkened to 45 %.
//! - Mobile clusters are filled with a light tint of their colour (half white)
//!   and have no outline.
//!
//! [`DEFAULT_SCALE`] makes a 200 x 200 lattice 800 x 800 pixels. The lattice
//! is painted into an RGB buffer block by block, the title strip above it is
//! drawn with plotters (with the embedded font), and the PNG is written by
//! [`crate::io::png`] (8-bit RGB).
//! Cost: time and memory O((l * scale)^2).

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use thiserror::Error;

use super::png::{PictureError, write_rgb_png};
use super::style::{FONT, ensure_font};
use crate::model::rates::mobile;
use crate::model::state::State;

/// Pixels per lattice site by default: a 200 x 200 lattice gives 800 x 800.
pub const DEFAULT_SCALE: u32 = 4;

/// Largest image side, in pixels, that is rendered (about 800 MB of RGB).
pub const MAX_SIDE: u64 = 16384;

/// Height in pixels of the title strip of [`write_snapshot_png_titled`].
pub const TITLE_HEIGHT: u32 = 36;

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
    #[error("snapshot scale must be at least 1 pixel per site, got 0")]
    ZeroScale,
    /// The image would be too large.
    #[error(
        "snapshot of L = {l} at scale {scale} would be {side} pixels wide (at most {MAX_SIDE})"
    )]
    TooLarge {
        /// Lattice side.
        l: usize,
        /// Pixels per site.
        scale: u32,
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

/// An 8-bit RGB image, rows top to bottom.
#[derive(Debug, Clone, PartialEq, Eq)]
struct SnapshotImage {
    /// Width in pixels.
    width: u32,
    /// Height in pixels.
    height: u32,
    /// `width * height * 3` bytes, R, G, B per pixel.
    rgb: Vec<u8>,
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

/// Renders the lattice of side `l` with the given occupied sites, `scale`
/// pixels per site (see the module docs for the colours).
fn render_snapshot(
    l: usize,
    cells: &[SnapshotCell],
    scale: u32,
) -> Result<SnapshotImage, SnapshotError> {
    if l == 0 {
        return Err(SnapshotError::EmptyLattice);
    }
    if scale == 0 {
        return Err(SnapshotError::ZeroScale);
    }
    let side = (l as u64).saturating_mul(u64::from(scale));
    if side > MAX_SIDE {
        return Err(SnapshotError::TooLarge { l, scale, side });
    }
    // Occupancy grid: index into `cells` per site.
    let mut grid: Vec<Option<usize>> = vec![None; l * l];
    for (i, cell) in cells.iter().enumerate() {
        let (x, y) = (cell.x as usize, cell.y as usize);
        if x >= l || y >= l {
            return Err(SnapshotError::OutOfLattice {
                x: cell.x,
                y: cell.y,
                l,
            });
        }
        let site = &mut grid[y * l + x];
        if site.is_some() {
            return Err(SnapshotError::DuplicateSite {
                x: cell.x,
                y: cell.y,
            });
        }
        *site = Some(i);
    }
    let side = side as usize;
    let s = scale as usize;
    let mut rgb = vec![255u8; side * side * 3];
    let cluster_at = |x: isize, y: isize| -> Option<u32> {
        if x < 0 || y < 0 || x >= l as isize || y >= l as isize {
            return None;
        }
        grid[y as usize * l + x as usize].map(|i| cells[i].cluster)
    };
    let outlined = s >= 3;
    for cell in cells {
        let fill = cluster_colour(cell.cluster, cell.mobile);
        let line = outline_colour(cell.cluster);
        let (x, y) = (cell.x as isize, cell.y as isize);
        let own = Some(cell.cluster);
        // Sides facing another cluster or nothing: left, right, top, bottom.
        let edge = if outlined && !cell.mobile {
            [
                cluster_at(x - 1, y) != own,
                cluster_at(x + 1, y) != own,
                cluster_at(x, y - 1) != own,
                cluster_at(x, y + 1) != own,
            ]
        } else {
            [false; 4]
        };
        for dy in 0..s {
            let row = cell.y as usize * s + dy;
            for dx in 0..s {
                let on_edge = (edge[0] && dx == 0)
                    || (edge[1] && dx == s - 1)
                    || (edge[2] && dy == 0)
                    || (edge[3] && dy == s - 1);
                let colour = if on_edge { line } else { fill };
                let p = (row * side + cell.x as usize * s + dx) * 3;
                rgb[p..p + 3].copy_from_slice(&colour);
            }
        }
    }
    Ok(SnapshotImage {
        width: side as u32,
        height: side as u32,
        rgb,
    })
}

/// Font size, in pixels, of the title of [`write_snapshot_png_titled`].
const TITLE_FONT: u32 = 22;

/// Left margin, in pixels, of the title (and its right margin when the
/// image is widened for it).
const TITLE_MARGIN: u32 = 8;

/// Writes the lattice of side `l` with the given occupied sites as a PNG,
/// `scale` pixels per site (colours in the module docs), under a white strip
/// of [`TITLE_HEIGHT`] pixels holding `title` (e.g. `"t = 1000 sweeps"`),
/// drawn with plotters: `(l * scale)` x `(l * scale + TITLE_HEIGHT)` pixels.
/// A title wider than the lattice widens the image (white on the right of
/// the lattice), so that it is never cut off.
pub fn write_snapshot_png_titled(
    path: &Path,
    l: usize,
    cells: &[SnapshotCell],
    scale: u32,
    title: &str,
) -> Result<(), SnapshotError> {
    let image = render_snapshot(l, cells, scale)?;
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
    let w = image.width.max(text_width);
    let h = image.height + TITLE_HEIGHT;
    let mut rgb = vec![255u8; w as usize * h as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (w, TITLE_HEIGHT)).into_drawing_area();
        let style = TextStyle::from(font).pos(Pos::new(HPos::Left, VPos::Center));
        root.draw(&Text::new(
            title,
            (TITLE_MARGIN as i32, TITLE_HEIGHT as i32 / 2),
            style,
        ))
        .and_then(|_| root.present())
        .map_err(|e| PictureError::draw(path, e))?;
    }
    let row = image.width as usize * 3;
    for y in 0..image.height as usize {
        let at = ((TITLE_HEIGHT as usize + y) * w as usize) * 3;
        rgb[at..at + row].copy_from_slice(&image.rgb[y * row..(y + 1) * row]);
    }
    Ok(write_rgb_png(path, w, h, &rgb)?)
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
        let scale = 4;
        write_snapshot_png_titled(&path, 10, &cells(), scale, "").unwrap();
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
        let image = render_snapshot(200, &[cell(199, 199, 1, false)], DEFAULT_SCALE).unwrap();
        assert_eq!((image.width, image.height), (800, 800));
        assert_eq!(image.rgb.len(), 800 * 800 * 3);
    }

    #[test]
    fn small_scale_has_no_outline() {
        let image = render_snapshot(10, &cells(), 2).unwrap();
        assert_eq!(pixel(&image.rgb, 20, 4, 6), cluster_colour(7, false));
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
            render_snapshot(10, &[cell(10, 0, 1, false)], 4),
            Err(SnapshotError::OutOfLattice { x: 10, y: 0, l: 10 })
        ));
        assert!(matches!(
            render_snapshot(10, &[cell(1, 1, 1, false), cell(1, 1, 2, true)], 4),
            Err(SnapshotError::DuplicateSite { x: 1, y: 1 })
        ));
        assert!(matches!(
            render_snapshot(10, &[], 0),
            Err(SnapshotError::ZeroScale)
        ));
        assert!(matches!(
            render_snapshot(0, &[], 4),
            Err(SnapshotError::EmptyLattice)
        ));
        assert!(matches!(
            render_snapshot(10_000, &[], 4),
            Err(SnapshotError::TooLarge { side: 40_000, .. })
        ));
        let missing = std::env::temp_dir().join("cellagg-no-such-dir/x/snap.png");
        let err = write_snapshot_png_titled(&missing, 4, &[], 1, "t").unwrap_err();
        assert!(err.to_string().contains("snap.png"), "{err}");
    }

    #[test]
    fn a_title_wider_than_the_lattice_widens_the_image() {
        let tmp = tempfile::tempdir().unwrap();
        let path = tmp.path().join("small.png");
        // L = 30 at 4 pixels a site: 120 pixels, less than the title.
        write_snapshot_png_titled(&path, 30, &cells(), 4, "t = 100 sweeps").unwrap();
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
        write_snapshot_png_titled(&path, 50, &cells(), 4, "t = 1000 sweeps").unwrap();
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
