//! Axes of the figures: linear or logarithmic ([`Scale`]), their range and
//! their ticks, in one place for every chart.
//!
//! Conventions:
//! - A chart is drawn in *axis coordinates*: the value itself on a linear
//!   axis, its base-10 logarithm on a logarithmic one ([`Axis::coord`]);
//!   values that a log axis cannot show (<= 0) have no coordinate, and the
//!   lines break there.
//! - Ticks are computed here, never by plotters (whose log axis labels the
//!   same power of ten twice when an axis spans less than two decades).
//!   A log axis spanning at least two whole decades is labelled at the
//!   powers of ten, `10ⁿ`, with unlabelled grid lines at 2..9 x 10ⁿ when it
//!   spans at most six; a shorter one is labelled at the 1-2-5 numbers inside
//!   it. A linear axis has about six ticks at multiples of 1, 2 or 5 x 10^k.
//!   Labels follow [`crate::io::style`]: one format per axis.
//! - A range from data is padded by 4 % of its span (of its log span on a log
//!   axis), except that a linear axis whose data start at 0 starts at 0.
//!
//! Cost: O(ticks) per axis, O(values) for a range from data.

use plotters::coord::ranged1d::{DefaultFormatting, KeyPointHint, Ranged};

/// Linear or logarithmic.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Scale {
    /// Evenly spaced values.
    #[default]
    Linear,
    /// Evenly spaced powers of ten; values <= 0 cannot be shown.
    Log,
}

/// What a chart asks of one axis: its label, scale and optional fixed
/// limits (in data units, `lo < hi`; on a log axis both > 0).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct AxisSpec {
    /// Axis label (e.g. `t (sweeps)`).
    pub label: String,
    /// Linear or logarithmic.
    pub scale: Scale,
    /// Fixed limits; `None`: from the data.
    pub limits: Option<(f64, f64)>,
}

impl AxisSpec {
    /// An axis with `label` and `scale`, limits from the data.
    pub fn new(label: impl Into<String>, scale: Scale) -> AxisSpec {
        AxisSpec {
            label: label.into(),
            scale,
            limits: None,
        }
    }
}

/// One tick: its axis coordinate, its label (empty for a grid line only).
#[derive(Debug, Clone, PartialEq)]
pub struct Tick {
    /// Position in axis coordinates.
    pub at: f64,
    /// Text; empty for an unlabelled (minor) grid line.
    pub label: String,
}

/// An axis resolved for drawing: range in axis coordinates and ticks.
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    /// Linear or logarithmic.
    pub scale: Scale,
    /// Lower end, axis coordinates.
    pub lo: f64,
    /// Upper end, axis coordinates.
    pub hi: f64,
    /// Labelled ticks, increasing.
    pub major: Vec<Tick>,
    /// Unlabelled grid lines, increasing.
    pub minor: Vec<f64>,
}

/// The axis coordinate of `v` on `scale` (`None` where it cannot be shown).
pub fn coord(scale: Scale, v: f64) -> Option<f64> {
    match scale {
        _ if !v.is_finite() => None,
        Scale::Linear => Some(v),
        Scale::Log if v > 0.0 => Some(v.log10()),
        Scale::Log => None,
    }
}

impl Axis {
    /// The axis of `spec` showing `values` (non-finite values and, on a log
    /// axis, values <= 0 are ignored); with no usable value, 0..1 (1..10 on
    /// a log axis).
    pub fn new(spec: &AxisSpec, values: impl IntoIterator<Item = f64>) -> Axis {
        let (lo, hi) = match spec.limits {
            Some((lo, hi)) => (coord(spec.scale, lo), coord(spec.scale, hi)),
            None => {
                let range = values
                    .into_iter()
                    .filter_map(|v| coord(spec.scale, v))
                    .fold(None, |acc: Option<(f64, f64)>, c| {
                        Some(acc.map_or((c, c), |(lo, hi)| (lo.min(c), hi.max(c))))
                    });
                match range {
                    Some((lo, hi)) => pad(spec.scale, lo, hi),
                    None => (Some(0.0), Some(1.0)),
                }
            }
        };
        let (lo, hi) = match (lo, hi) {
            (Some(lo), Some(hi)) if lo < hi => (lo, hi),
            (Some(c), _) | (_, Some(c)) => (c - 0.5, c + 0.5),
            (None, None) => (0.0, 1.0),
        };
        Axis::with_range(spec.scale, lo, hi)
    }

    /// The axis from `lo` to `hi` (axis coordinates, `lo < hi`) with its
    /// ticks.
    pub fn with_range(scale: Scale, lo: f64, hi: f64) -> Axis {
        let (major, minor) = match scale {
            Scale::Linear => (linear_ticks(lo, hi), Vec::new()),
            Scale::Log => log_ticks(lo, hi),
        };
        Axis {
            scale,
            lo,
            hi,
            major,
            minor,
        }
    }

    /// The axis coordinate of the value `v` (see [`coord`]).
    pub fn coord(&self, v: f64) -> Option<f64> {
        coord(self.scale, v)
    }

    /// `v` in axis coordinates, clamped into the axis (for band edges that
    /// a log axis cannot show).
    pub fn clamped(&self, v: f64) -> f64 {
        self.coord(v).unwrap_or(self.lo).clamp(self.lo, self.hi)
    }

    /// The label of the tick at `at`, empty if there is none there.
    pub fn label_at(&self, at: f64) -> String {
        let tol = 1e-9 * (self.hi - self.lo);
        self.major
            .iter()
            .find(|t| (t.at - at).abs() <= tol)
            .map(|t| t.label.clone())
            .unwrap_or_default()
    }
}

/// An axis as plotters sees it: a linear range of axis coordinates whose
/// grid lines are exactly our ticks (bold: the labelled ones, light: the
/// minor ones), so that plotters never chooses ticks of its own.
#[derive(Debug, Clone)]
pub struct Ticked {
    lo: f64,
    hi: f64,
    major: Vec<f64>,
    minor: Vec<f64>,
}

impl From<&Axis> for Ticked {
    fn from(axis: &Axis) -> Ticked {
        Ticked {
            lo: axis.lo,
            hi: axis.hi,
            major: axis.major.iter().map(|t| t.at).collect(),
            minor: axis.minor.clone(),
        }
    }
}

impl Ranged for Ticked {
    type FormatOption = DefaultFormatting;
    type ValueType = f64;

    /// As plotters maps a linear `f64` range.
    fn map(&self, v: &f64, limit: (i32, i32)) -> i32 {
        let length = limit.1 - limit.0;
        let f = (v - self.lo) / (self.hi - self.lo);
        if !f.is_finite() {
            return if f > 0.0 { limit.1 } else { limit.0 };
        }
        limit.0 + (f64::from(length) * f).round() as i32
    }

    fn key_points<H: KeyPointHint>(&self, hint: H) -> Vec<f64> {
        if hint.weight().allow_light_points() {
            self.minor.clone()
        } else {
            self.major.clone()
        }
    }

    fn range(&self) -> std::ops::Range<f64> {
        self.lo..self.hi
    }
}

/// Pads a data range (axis coordinates) by 4 % of its span.
fn pad(scale: Scale, lo: f64, hi: f64) -> (Option<f64>, Option<f64>) {
    let span = hi - lo;
    if span <= 0.0 {
        let half = match scale {
            Scale::Linear => 0.1 * lo.abs().max(1.0),
            Scale::Log => 0.3,
        };
        return (Some(lo - half), Some(hi + half));
    }
    let lo = if scale == Scale::Linear && lo == 0.0 {
        0.0
    } else {
        lo - 0.04 * span
    };
    (Some(lo), Some(hi + 0.04 * span))
}

/// About six ticks at multiples of 1, 2 or 5 x 10^k inside `lo..=hi`.
fn linear_ticks(lo: f64, hi: f64) -> Vec<Tick> {
    let raw = (hi - lo) / 6.0;
    let magnitude = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 2.5, 5.0, 10.0]
        .into_iter()
        .map(|m| m * magnitude)
        .find(|&s| s >= raw)
        .unwrap_or(10.0 * magnitude);
    let first = (lo / step).ceil() as i64;
    let last = (hi / step + 1e-9).floor() as i64;
    let values: Vec<f64> = (first..=last).map(|i| i as f64 * step).collect();
    let labels = crate::io::style::linear_labels(&values, step);
    values
        .into_iter()
        .zip(labels)
        .map(|(at, label)| Tick { at, label })
        .collect()
}

/// Ticks of a log axis from `lo` to `hi` (base-10 exponents): see the
/// module docs.
fn log_ticks(lo: f64, hi: f64) -> (Vec<Tick>, Vec<f64>) {
    let eps = 1e-9;
    let first = (lo - eps).ceil() as i32;
    let last = (hi + eps).floor() as i32;
    let inside = |c: f64| c >= lo - eps && c <= hi + eps;
    if last - first >= 1 {
        let major = (first..=last)
            .map(|k| Tick {
                at: f64::from(k),
                label: crate::io::style::decade_label(k),
            })
            .collect();
        let minor = if last - first <= 6 {
            (first - 1..=last)
                .flat_map(|k| (2..10).map(move |m| f64::from(k) + f64::from(m).log10()))
                .filter(|&c| inside(c))
                .collect()
        } else {
            Vec::new()
        };
        return (major, minor);
    }
    // Less than two decades: the 1-2-5 numbers inside, or every 1..9 x 10^k
    // when those are fewer than three.
    let candidates = |mantissas: &[u32]| -> Vec<(f64, f64)> {
        (first - 1..=last)
            .flat_map(|k| {
                mantissas
                    .iter()
                    .map(move |&m| f64::from(m) * 10f64.powi(k))
                    .collect::<Vec<_>>()
            })
            .map(|v| (v.log10(), v))
            .filter(|&(c, _)| inside(c))
            .collect()
    };
    let mut picked = candidates(&[1, 2, 5]);
    if picked.len() < 3 {
        picked = candidates(&[1, 2, 3, 4, 5, 6, 7, 8, 9]);
    }
    let values: Vec<f64> = picked.iter().map(|&(_, v)| v).collect();
    let smallest = values.first().copied().unwrap_or(1.0);
    let step = 10f64.powf(smallest.log10().floor());
    let labels = crate::io::style::linear_labels(&values, step);
    let major = picked
        .into_iter()
        .zip(labels)
        .map(|((at, _), label)| Tick { at, label })
        .collect();
    (major, Vec::new())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn labels(axis: &Axis) -> Vec<&str> {
        axis.major.iter().map(|t| t.label.as_str()).collect()
    }

    #[test]
    fn log_axis_labels_each_decade_once() {
        let spec = AxisSpec::new("t", Scale::Log);
        let axis = Axis::new(&spec, [1.0, 4000.0]);
        assert_eq!(labels(&axis), ["10⁰", "10¹", "10²", "10³"]);
        assert!(!axis.minor.is_empty());
        // Less than two decades (the "10" drawn twice before): 1-2-5 ticks,
        // every label once.
        for range in [[3.0, 60.0], [8.0, 30.0], [5.0, 12.0], [1.0, 10.0]] {
            let axis = Axis::new(&spec, range);
            let l = labels(&axis);
            let mut unique = l.clone();
            unique.dedup();
            assert_eq!(l, unique, "{range:?}");
            assert!(l.len() >= 2, "{range:?}: {l:?}");
            assert!(axis.major.windows(2).all(|w| w[0].at < w[1].at));
        }
        assert_eq!(
            labels(&Axis::new(&spec, [3.0, 60.0])),
            ["5", "10", "20", "50"]
        );
        // Values <= 0 cannot be shown on a log axis.
        assert_eq!(coord(Scale::Log, 0.0), None);
        let axis = Axis::new(&spec, [0.0, 10.0, 1000.0]);
        assert!(axis.lo > 0.9 && axis.lo < 1.0, "{}", axis.lo);
    }

    #[test]
    fn linear_axis_starts_at_zero_and_has_round_ticks() {
        let spec = AxisSpec::new("t", Scale::Linear);
        let axis = Axis::new(&spec, [0.0, 4000.0]);
        assert_eq!(axis.lo, 0.0);
        assert_eq!(labels(&axis), ["0", "1000", "2000", "3000", "4000"]);
        let axis = Axis::new(&spec, [0.0, 1e6]);
        assert!(
            labels(&axis).iter().skip(1).all(|l| l.contains("×10⁶")),
            "{:?}",
            labels(&axis)
        );
        let fixed = AxisSpec {
            limits: Some((1.0, 2.5)),
            ..spec.clone()
        };
        let axis = Axis::new(&fixed, [0.0, 100.0]);
        assert_eq!((axis.lo, axis.hi), (1.0, 2.5));
        assert_eq!(axis.label_at(2.0), "2.00"); // ticks every 0.25
        assert_eq!(axis.label_at(2.05), "");
        assert_eq!(axis.clamped(100.0), 2.5);
        // No data: a unit range.
        let axis = Axis::new(&spec, []);
        assert_eq!((axis.lo, axis.hi), (0.0, 1.0));
    }
}
