//! What the four figures show ([`figures`]): for each, its panels, and for
//! each panel its caption, value axis, curves (an observable of
//! `timeseries.csv` and its line style) and legend corner. Only data; the
//! drawing is in [`super::draw`].

use plotters::chart::SeriesLabelPosition;

use crate::observe::series::Column;

/// How a line is stroked.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Dash {
    Solid,
    Dashed,
    Dotted,
}

/// One observable drawn in a panel (with its theory curve, when the folder's
/// `theory.csv` has one for this column).
pub(super) struct Curve {
    pub column: Column,
    /// Legend text explaining the line style, when a panel has several curves.
    pub name: &'static str,
    pub dash: Dash,
}

/// One set of axes.
pub(super) struct Panel {
    pub caption: &'static str,
    pub y_desc: &'static str,
    pub curves: Vec<Curve>,
    pub legend: SeriesLabelPosition,
}

/// One output figure (`stem.png`, `stem.svg`).
pub(super) struct Figure {
    pub stem: &'static str,
    pub panels: Vec<Panel>,
}

/// A panel of one solid curve of `column`, legend at the upper left.
fn single(caption: &'static str, y_desc: &'static str, column: Column) -> Panel {
    Panel {
        caption,
        y_desc,
        curves: vec![Curve {
            column,
            name: "simulation",
            dash: Dash::Solid,
        }],
        legend: SeriesLabelPosition::UpperLeft,
    }
}

/// The four figures, in output order.
pub(super) fn figures() -> Vec<Figure> {
    vec![
        Figure {
            stem: "clusters",
            panels: vec![Panel {
                legend: SeriesLabelPosition::UpperRight,
                ..single("Number of clusters N(t)", "N (clusters)", Column::Clusters)
            }],
        },
        Figure {
            stem: "area",
            panels: vec![Panel {
                caption: "Mean aggregate area",
                y_desc: "A (lattice sites)",
                curves: vec![
                    Curve {
                        column: Column::AreaPerimeter,
                        name: "A_P = P²/(4π)",
                        dash: Dash::Solid,
                    },
                    Curve {
                        column: Column::AreaGyration,
                        name: "A_g = 2π Rg²",
                        dash: Dash::Dashed,
                    },
                ],
                legend: SeriesLabelPosition::UpperLeft,
            }],
        },
        Figure {
            stem: "compactness",
            panels: vec![
                single(
                    "Compactness C_r",
                    "C_r (bonds per aggregate)",
                    Column::Bonds,
                ),
                single(
                    "Normalised compactness C_nr",
                    "C_nr = C_r / (n − 1)",
                    Column::BondsNormalized,
                ),
            ],
        },
        Figure {
            stem: "fractal_dimension",
            panels: vec![single(
                "Fractal dimension D(t)",
                "D (from Rg ~ n^(1/D))",
                Column::FractalDimension,
            )],
        },
    ]
}
