//! Pictures of the lattice: each site a `scale` x `scale` block of a PNG.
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

use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use thiserror::Error;

use super::png::{PictureError, write_rgb_png};
use super::style::{FONT, ensure_font};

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

/// Writes the lattice of side `l` with the given occupied sites as a PNG,
/// `scale` pixels per site (colours in the module docs), under a white strip
/// of [`TITLE_HEIGHT`] pixels holding `title` (e.g. `"t = 1000 sweeps"`),
/// drawn with plotters: `(l * scale)` x `(l * scale + TITLE_HEIGHT)` pixels.
/// A title wider than the image is cut off.
pub fn write_snapshot_png_titled(
    path: &Path,
    l: usize,
    cells: &[SnapshotCell],
    scale: u32,
    title: &str,
) -> Result<(), SnapshotError> {
    let image = render_snapshot(l, cells, scale)?;
    let (w, h) = (image.width, image.height + TITLE_HEIGHT);
    let mut rgb = vec![255u8; w as usize * TITLE_HEIGHT as usize * 3];
    ensure_font();
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (w, TITLE_HEIGHT)).into_drawing_area();
        let style = TextStyle::from((FONT, 22)).pos(Pos::new(HPos::Left, VPos::Center));
        root.draw(&Text::new(title, (8, TITLE_HEIGHT as i32 / 2), style))
            .and_then(|_| root.present())
            .map_err(|e| PictureError::draw(path, e))?;
    }
    rgb.extend_from_slice(&image.rgb);
    Ok(write_rgb_png(path, w, h, &rgb)?)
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
