//! PNG files of 8-bit RGB pixels (the png crate): the one place PNG files
//! are written, for the figures, the validation report and the lattice
//! snapshots. Pixels are written as RGB, or quantised to a fixed 256-colour
//! palette and written indexed (about a third of the size for figures of
//! flat colours and antialiased text), or streamed row by row as RGB
//! ([`write_rgb_png_rows`], for pictures too large to hold at once);
//! [`PictureError`] is the error they all report when a picture cannot be
//! made.
//!
//! Cost: one pass over the pixels plus the encoder's deflate; memory: the
//! caller's pixels, or one row when streamed.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// Why a picture (a figure or a snapshot) could not be written.
#[derive(Debug, thiserror::Error)]
pub enum PictureError {
    /// Drawing with plotters failed.
    #[error("drawing {}: {message}", path.display())]
    Draw {
        /// The file being drawn.
        path: PathBuf,
        /// The drawing backend's message.
        message: String,
    },
    /// Encoding or writing the PNG failed (I/O errors included).
    #[error("writing {}: {source}", path.display())]
    Encode {
        /// The PNG file.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: png::EncodingError,
    },
}

impl PictureError {
    /// A drawing error `e` met while making `path`.
    pub fn draw(path: &Path, e: impl std::fmt::Display) -> PictureError {
        PictureError::Draw {
            path: path.to_path_buf(),
            message: e.to_string(),
        }
    }
}

/// [`encode_rgb_png`], with an error that names `path`.
pub fn write_rgb_png(path: &Path, w: u32, h: u32, rgb: &[u8]) -> Result<(), PictureError> {
    encode_rgb_png(path, w, h, rgb).map_err(|source| PictureError::Encode {
        path: path.to_path_buf(),
        source,
    })
}

/// Writes 8-bit RGB pixels (`w * h * 3` bytes, rows top to bottom) as a PNG.
pub fn encode_rgb_png(path: &Path, w: u32, h: u32, rgb: &[u8]) -> Result<(), png::EncodingError> {
    let file = File::create(path)?;
    let mut encoder = png::Encoder::new(BufWriter::new(file), w, h);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder.write_header()?;
    writer.write_image_data(rgb)?;
    writer.finish()
}

/// Writes an 8-bit RGB PNG of `w` x `h` pixels row by row, holding one row
/// in memory: `row(y, buf)` fills row `y` (`buf` is `w * 3` bytes, R, G, B
/// per pixel) for `y = 0, 1, ..., h - 1` in turn, and each row goes to the
/// encoder (the png crate's `StreamWriter`) before the next is asked for.
/// The error names `path`.
pub fn write_rgb_png_rows(
    path: &Path,
    w: u32,
    h: u32,
    row: impl FnMut(u32, &mut [u8]),
) -> Result<(), PictureError> {
    stream_rgb_png(path, w, h, row).map_err(|source| PictureError::Encode {
        path: path.to_path_buf(),
        source,
    })
}

/// [`write_rgb_png_rows`] without the path in the error.
fn stream_rgb_png(
    path: &Path,
    w: u32,
    h: u32,
    mut row: impl FnMut(u32, &mut [u8]),
) -> Result<(), png::EncodingError> {
    let file = File::create(path)?;
    let mut encoder = png::Encoder::new(BufWriter::new(file), w, h);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder.write_header()?;
    let mut stream = writer.stream_writer()?;
    let mut buf = vec![0u8; w as usize * 3];
    for y in 0..h {
        row(y, &mut buf);
        stream.write_all(&buf)?;
    }
    stream.finish()?;
    // Writes the closing chunk and flushes the file, reporting failures.
    writer.finish()
}

/// The fixed palette of [`encode_indexed_png`]: a 6 x 6 x 6 colour cube
/// (levels 0, 51, ..., 255) then [`GREYS`] evenly spaced grey levels.
const GREYS: u32 = 40;

/// Palette index of one RGB pixel: the nearest grey level when the channels
/// are within 12 of each other (antialiased text and grid lines), else the
/// nearest colour of the cube.
fn palette_index(r: u32, g: u32, b: u32) -> u8 {
    if r.max(g).max(b) - r.min(g).min(b) < 12 {
        let grey = (r + g + b) / 3;
        (216 + (grey * (GREYS - 1) + 127) / 255) as u8
    } else {
        let q = |c: u32| (c * 5 + 127) / 255;
        (36 * q(r) + 6 * q(g) + q(b)) as u8
    }
}

/// Writes 8-bit RGB pixels (`w * h * 3` bytes, rows top to bottom) as an
/// 8-bit indexed PNG with a fixed palette (a 6 x 6 x 6 colour cube and 40
/// grey levels; near-grey pixels map to the nearest grey, the others to the
/// nearest cube colour), at the encoder's highest compression.
pub fn encode_indexed_png(
    path: &Path,
    w: u32,
    h: u32,
    rgb: &[u8],
) -> Result<(), png::EncodingError> {
    let mut palette = Vec::with_capacity(3 * 256);
    for i in 0..216u32 {
        palette.extend([(i / 36) * 51, (i / 6 % 6) * 51, (i % 6) * 51].map(|c| c as u8));
    }
    for k in 0..GREYS {
        palette.extend([(k * 255 / (GREYS - 1)) as u8; 3]);
    }
    let index: Vec<u8> = rgb
        .chunks_exact(3)
        .map(|p| palette_index(p[0].into(), p[1].into(), p[2].into()))
        .collect();
    let mut encoder = png::Encoder::new(BufWriter::new(File::create(path)?), w, h);
    encoder.set_color(png::ColorType::Indexed);
    encoder.set_depth(png::BitDepth::Eight);
    encoder.set_palette(palette);
    encoder.set_compression(png::Compression::High);
    let mut writer = encoder.write_header()?;
    writer.write_image_data(&index)?;
    writer.finish()
}

/// Decodes an 8-bit RGB PNG written by this module (for tests).
#[cfg(test)]
pub(crate) fn decode_rgb_png(path: &Path) -> (u32, u32, Vec<u8>) {
    let file = std::io::BufReader::new(File::open(path).expect("open PNG"));
    let mut reader = png::Decoder::new(file).read_info().expect("PNG header");
    let mut buf = vec![0; reader.output_buffer_size().expect("buffer size")];
    let info = reader.next_frame(&mut buf).expect("PNG data");
    assert_eq!(info.color_type, png::ColorType::Rgb);
    assert_eq!(info.bit_depth, png::BitDepth::Eight);
    buf.truncate(info.buffer_size());
    (info.width, info.height, buf)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Indexed PNGs decode to the nearest palette colour: greys to greys,
    /// colours to the cube.
    #[test]
    fn indexed_png_keeps_greys_and_rounds_colours_to_the_cube() {
        let pixels: [[u8; 3]; 4] = [[255, 255, 255], [0, 0, 0], [128, 130, 126], [31, 119, 180]];
        let rgb: Vec<u8> = pixels.iter().flatten().copied().collect();
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("x.png");
        encode_indexed_png(&path, 2, 2, &rgb).unwrap();
        let file = std::io::BufReader::new(File::open(&path).unwrap());
        let mut decoder = png::Decoder::new(file);
        decoder.set_transformations(png::Transformations::EXPAND);
        let mut reader = decoder.read_info().unwrap();
        assert_eq!(reader.info().color_type, png::ColorType::Indexed);
        let mut buf = vec![0; reader.output_buffer_size().unwrap()];
        let info = reader.next_frame(&mut buf).unwrap();
        assert_eq!(info.color_type, png::ColorType::Rgb);
        let out: Vec<[u8; 3]> = buf[..12]
            .chunks_exact(3)
            .map(|p| [p[0], p[1], p[2]])
            .collect();
        assert_eq!(out[0], [255; 3]);
        assert_eq!(out[1], [0; 3]);
        // Grey level 20 of 39: 20 * 255 / 39 = 130.
        assert_eq!(out[2], [130; 3]);
        // tab10 blue (31, 119, 180) -> cube levels (1, 2, 4) * 51.
        assert_eq!(out[3], [51, 102, 204]);
    }
}
