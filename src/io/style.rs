//! The look shared by every figure (`plot`, the validation report,
//! snapshots, the paper reproduction): the embedded font, the palette of
//! overlaid series and the text of tick labels.
//!
//! Tick labels come in one format per axis: powers of ten as `10³` on a
//! logarithmic axis ([`decade_label`]), and on a linear axis plain decimals
//! with as many decimals as the tick step needs, or, when the largest label
//! would reach 10^5, one common power of ten (`2×10⁵`) for every label
//! ([`linear_labels`]). [`format_tick`] is the older one-value formatter of
//! the validation report's figures.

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

/// `n` in superscript digits (`-12` -> `⁻¹²`).
fn superscript(n: i32) -> String {
    const DIGITS: [char; 10] = ['⁰', '¹', '²', '³', '⁴', '⁵', '⁶', '⁷', '⁸', '⁹'];
    let mut s = String::new();
    if n < 0 {
        s.push('⁻');
    }
    for c in n.unsigned_abs().to_string().chars() {
        s.push(DIGITS[c.to_digit(10).expect("a decimal digit") as usize]);
    }
    s
}

/// The label of the power of ten `10^k`: `10ᵏ` in superscript digits.
pub fn decade_label(k: i32) -> String {
    format!("10{}", superscript(k))
}

/// Labels of the ticks `ticks` of a linear axis spaced by `step` (> 0), all
/// in one format (module docs): `0.5, 1, 1.5` become `0.5, 1.0, 1.5`, and
/// `0, 200000, 400000` become `0, 2×10⁵, 4×10⁵`.
pub fn linear_labels(ticks: &[f64], step: f64) -> Vec<String> {
    let largest = ticks.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let (scale, exponent) = if largest >= 1e5 {
        let e = largest.log10().floor() as i32;
        (10f64.powi(e), Some(e))
    } else {
        (1.0, None)
    };
    let decimals = (-(step / scale).log10().floor()).max(0.0) as usize;
    // A step such as 2.5 needs one more decimal than its magnitude says.
    let decimals = (decimals..decimals + 3)
        .find(|&d| {
            let m = step / scale * 10f64.powi(d as i32);
            (m - m.round()).abs() < 1e-6 * m.max(1.0)
        })
        .unwrap_or(decimals);
    ticks
        .iter()
        .map(|&v| {
            let m = v / scale;
            let text = format!("{m:.decimals$}");
            let text = if text
                .trim_start_matches('-')
                .chars()
                .all(|c| c == '0' || c == '.')
            {
                "0".to_owned()
            } else {
                text
            };
            match exponent {
                Some(e) if text != "0" => format!("{text}×10{}", superscript(e)),
                _ => text,
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axis_labels_share_one_format() {
        assert_eq!(decade_label(3), "10³");
        assert_eq!(decade_label(0), "10⁰");
        assert_eq!(decade_label(-12), "10⁻¹²");
        assert_eq!(
            linear_labels(&[0.0, 0.5, 1.0, 1.5], 0.5),
            ["0", "0.5", "1.0", "1.5"]
        );
        assert_eq!(
            linear_labels(&[0.0, 2000.0, 4000.0], 2000.0),
            ["0", "2000", "4000"]
        );
        assert_eq!(
            linear_labels(&[0.0, 200000.0, 400000.0], 200000.0),
            ["0", "2×10⁵", "4×10⁵"]
        );
        assert_eq!(
            linear_labels(&[100000.0, 150000.0], 50000.0),
            ["1.0×10⁵", "1.5×10⁵"]
        );
        assert_eq!(linear_labels(&[0.0, 2.5, 5.0], 2.5), ["0", "2.5", "5.0"]);
        assert_eq!(linear_labels(&[-0.2, 0.0, 0.2], 0.2), ["-0.2", "0", "0.2"]);
    }

    #[test]
    fn tick_labels_are_short() {
        assert_eq!(format_tick(0.0), "0");
        assert_eq!(format_tick(1000.0), "1000");
        assert_eq!(format_tick(1.65), "1.65");
        assert_eq!(format_tick(1e5), "1e5");
        assert_eq!(format_tick(-2.5), "-2.5");
    }
}
