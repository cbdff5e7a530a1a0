//! The look shared by every figure (`plot`, the validation report,
//! snapshots): the embedded font, the palette of overlaid series and the
//! text of tick labels.

use plotters::style::{FontStyle, RGBColor};
use std::sync::Once;

/// Font family name under which the embedded font is registered.
pub const FONT: &str = "sans-serif";

static FONT_BYTES: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");
static FONT_ONCE: Once = Once::new();

/// Registers the embedded DejaVu Sans as plotters' `sans-serif` family (all
/// styles fall back to it). Idempotent and thread-safe; plotters panics when
/// it draws text without a registered font.
pub fn ensure_font() {
    FONT_ONCE.call_once(|| {
        let ok = plotters::style::register_font(FONT, FontStyle::Normal, FONT_BYTES).is_ok();
        assert!(
            ok,
            "the embedded DejaVuSans.ttf is not a valid TrueType font"
        );
    });
}

/// Colours given to the overlaid folders, in order (the "tab10" palette).
const PALETTE: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(23, 190, 207),
];

/// The colour of the `index`-th overlaid folder (cycling after eight).
pub fn series_colour(index: usize) -> RGBColor {
    PALETTE[index % PALETTE.len()]
}

/// Tick label text: plain decimals, exponents for very large or small values.
pub fn format_tick(v: f64) -> String {
    let a = v.abs();
    if v == 0.0 {
        "0".to_owned()
    } else if !(1e-3..1e5).contains(&a) {
        format!("{v:.0e}")
    } else {
        let s = format!("{v:.3}");
        s.trim_end_matches('0').trim_end_matches('.').to_owned()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tick_labels_are_short() {
        assert_eq!(format_tick(0.0), "0");
        assert_eq!(format_tick(1000.0), "1000");
        assert_eq!(format_tick(1.65), "1.65");
        assert_eq!(format_tick(1e5), "1e5");
        assert_eq!(format_tick(-2.5), "-2.5");
    }
}
