//! PNG files of 8-bit RGB pixels (the png crate): the one place PNG files
//! are written, for the figures and the lattice snapshots, and the error
//! both report when a picture cannot be made ([`PictureError`]).
//!
//! Cost: encoding is linear in the pixels.

use std::fs::File;
use std::io::BufWriter;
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
