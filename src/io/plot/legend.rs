//! Where a legend or an inset goes: the corner (or side middle) of a
//! plotting area where a box covers the fewest drawn points ([`place`]).
//!
//! Conventions: pixel coordinates relative to the plotting area, x to the
//! right, y down; a box keeps [`GAP`] pixels from the area's edges. Points
//! closer than [`GAP`] to a box count as covered. A box may not overlap a
//! box already placed (a legend, an earlier inset) unless no position
//! avoids it. Ties go to the first position in [`Corner::ALL`] order, so
//! the legend sits at the upper right whenever that is free.
//!
//! Cost: O(points x positions).

/// Distance, in pixels, between a box and the area's edges, and the margin
/// within which a point counts as covered.
pub const GAP: i32 = 10;

/// A position of a box in a plotting area.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Corner {
    /// Upper right.
    UpperRight,
    /// Upper left.
    UpperLeft,
    /// Lower right.
    LowerRight,
    /// Lower left.
    LowerLeft,
    /// Middle of the right side.
    MiddleRight,
    /// Middle of the left side.
    MiddleLeft,
    /// Middle of the upper side.
    UpperMiddle,
}

impl Corner {
    /// Every position, in order of preference.
    pub const ALL: [Corner; 7] = [
        Corner::UpperRight,
        Corner::UpperLeft,
        Corner::LowerRight,
        Corner::LowerLeft,
        Corner::MiddleRight,
        Corner::MiddleLeft,
        Corner::UpperMiddle,
    ];

    /// The upper-left pixel of a box of `size` at this position in an area
    /// of `area` pixels.
    pub fn origin(self, area: (u32, u32), size: (u32, u32)) -> (i32, i32) {
        let (aw, ah) = (area.0 as i32, area.1 as i32);
        let (bw, bh) = (size.0 as i32, size.1 as i32);
        let right = aw - bw - GAP;
        let bottom = ah - bh - GAP;
        let mid_y = (ah - bh) / 2;
        match self {
            Corner::UpperRight => (right, GAP),
            Corner::UpperLeft => (GAP, GAP),
            Corner::LowerRight => (right, bottom),
            Corner::LowerLeft => (GAP, bottom),
            Corner::MiddleRight => (right, mid_y),
            Corner::MiddleLeft => (GAP, mid_y),
            Corner::UpperMiddle => ((aw - bw) / 2, GAP),
        }
    }
}

/// A box: its upper-left pixel and its size.
pub type Rect = ((i32, i32), (u32, u32));

/// Whether two boxes `(origin, size)` overlap.
fn overlaps(a: Rect, b: Rect) -> bool {
    let ((ax, ay), (aw, ah)) = a;
    let ((bx, by), (bw, bh)) = b;
    ax < bx + bw as i32 && bx < ax + aw as i32 && ay < by + bh as i32 && by < ay + ah as i32
}

/// The position for a box of `size` in an area of `area` pixels that covers
/// the fewest of `points`, avoiding the boxes `taken`; returns it with the
/// number of points it covers.
pub fn place(
    points: &[(i32, i32)],
    taken: &[Rect],
    area: (u32, u32),
    size: (u32, u32),
) -> (Corner, usize) {
    let covered = |corner: Corner| {
        let (x, y) = corner.origin(area, size);
        let (w, h) = (size.0 as i32, size.1 as i32);
        let clash = taken.iter().any(|&t| overlaps(((x, y), size), t));
        let count = points
            .iter()
            .filter(|&&(px, py)| {
                px >= x - GAP && px <= x + w + GAP && py >= y - GAP && py <= y + h + GAP
            })
            .count();
        (clash, count)
    };
    Corner::ALL
        .into_iter()
        .map(|c| (c, covered(c)))
        .min_by_key(|&(_, (clash, count))| (clash, count))
        .map(|(c, (_, count))| (c, count))
        .expect("at least one position")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A falling curve from the upper left to the lower right, with a theory
    /// curve along the top: only the lower left is free.
    #[test]
    fn a_box_avoids_the_curves() {
        let area = (600, 400);
        let mut points: Vec<(i32, i32)> = (0..600).map(|x| (x, x * 400 / 600)).collect();
        points.extend((300..600).map(|x| (x, 30)));
        let (corner, covered) = place(&points, &[], area, (150, 80));
        assert_eq!((corner, covered), (Corner::LowerLeft, 0));
        // Nothing drawn: the upper right.
        assert_eq!(place(&[], &[], area, (150, 80)).0, Corner::UpperRight);
        // The upper right is taken by a legend: an inset goes elsewhere.
        let legend = (Corner::UpperRight.origin(area, (150, 80)), (150, 80));
        assert_eq!(place(&[], &[legend], area, (150, 80)).0, Corner::UpperLeft);
        assert_eq!(Corner::LowerRight.origin(area, (150, 80)), (440, 310));
    }
}
