//! Event selection: picking one item with probability proportional to its
//! weight. A selection knows no physics: items are ids, weights are numbers
//! the engine computes from the rates of `model::rates`.
//!
//! The interface is three calls, after SPPARKS's solver (`init`, `update`,
//! `event`): build an empty selection, [`Selection::update`] one item, and
//! [`Selection::pick`], which returns `None` where SPPARKS returns -1 (no
//! item has positive weight). [`super::catalogue::SizeClasses`] is the
//! implementation the event-driven engine uses; the validation suite's
//! controls hold a deliberately biased one.

use super::SimRng;
use crate::model::state::InvariantError;
use rand::{Rng, RngExt};

/// Where a selection would look for a pick (a position in its own order),
/// from [`Selection::hint`]: only ever used to prefetch memory.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Hint {
    /// The group of items (for [`super::catalogue::SizeClasses`], a class).
    pub group: u32,
    /// The position in the group.
    pub slot: u32,
}

/// The index below `len` (> 0) that the 64 random bits `bits` give by a
/// widening multiply, the high word of `bits * len` (Lemire's method):
/// [`uniform_index`] without its rejection, for hints.
#[inline]
pub fn index_of(bits: u64, len: usize) -> usize {
    ((u128::from(bits) * len as u128) >> 64) as usize
}

/// A uniform index below `len` (> 0) from the 64 random bits `bits`:
/// [`index_of`], except that the few values of `bits` that would favour
/// some indices (the low word of the product below 2^64 mod `len`, with
/// probability below `len` / 2^64) are replaced by fresh draws from `rng`,
/// so every index has probability exactly 1 / `len` (Lemire 2019, "Fast
/// random integer generation in an interval").
#[inline]
pub fn uniform_index(mut bits: u64, len: usize, rng: &mut SimRng) -> usize {
    let len = len as u64;
    let mut m = u128::from(bits) * u128::from(len);
    if (m as u64) < len {
        let threshold = len.wrapping_neg() % len;
        while (m as u64) < threshold {
            bits = rng.next_u64();
            m = u128::from(bits) * u128::from(len);
        }
    }
    (m >> 64) as usize
}

/// Items (ids `0..ids`) filed under integer keys, each key with one weight
/// shared by all its items, picked with probability proportional to weight.
pub trait Selection: Clone + std::fmt::Debug + Send + Sync {
    /// An empty selection for item ids below `ids` and keys up to `keys`.
    fn with_capacity(ids: usize, keys: usize) -> Self;

    /// Files item `id` under `key` with weight `weight`; every item of one
    /// key must be given the same weight. A weight <= 0 removes the item.
    fn update(&mut self, id: u32, key: usize, weight: f64);

    /// Sum of the weights of the filed items.
    fn total(&self) -> f64;

    /// An item drawn with probability weight / total; `None` when nothing
    /// has positive weight.
    fn pick(&self, rng: &mut SimRng) -> Option<u32> {
        let u = rng.random::<f64>() * self.total();
        self.pick_at(u, rng)
    }

    /// The item at cumulative weight `u` (0 <= u < total, in the
    /// selection's own order), drawing from `rng` what it needs beyond `u`;
    /// `None` when nothing has positive weight. An engine that picks among
    /// several groups draws one `u` over all of them.
    fn pick_at(&self, u: f64, rng: &mut SimRng) -> Option<u32>;

    /// The item at cumulative weight `u` (as in [`Selection::pick_at`]),
    /// its position among the items of its key given by the 64 random bits
    /// `bits` ([`uniform_index`], which draws from `rng` in the rare case
    /// that `bits` must be replaced). An engine that draws its picks ahead
    /// (`kmc::ahead`) passes both numbers drawn then.
    fn pick_with(&self, u: f64, bits: u64, rng: &mut SimRng) -> Option<u32>;

    /// Where [`Selection::pick_with`] would find the item of `u` and
    /// `bits` now, its memory prefetched: a hint for a pick made a few
    /// events later, when the selection may have changed. `None`: no hint.
    fn hint(&self, u: f64, bits: u64) -> Option<Hint> {
        let _ = (u, bits);
        None
    }

    /// The item at a [`Hint`] of this selection, if it still has one there
    /// (any hint, however stale, is safe to pass).
    fn hinted(&self, hint: Hint) -> Option<u32> {
        let _ = hint;
        None
    }

    /// The key item `id` is filed under, `None` when it is not filed.
    fn key_of(&self, id: u32) -> Option<usize>;

    /// Every filed item as `(id, key, weight)`, by increasing id (checks).
    fn filed(&self) -> Vec<(u32, usize, f64)>;

    /// Checks the selection's internal links and cached sums.
    fn check(&self) -> Result<(), InvariantError>;
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    /// The index is the high word of bits * len: 0 for the smallest bits,
    /// len - 1 for the largest, never decreasing in between.
    #[test]
    fn the_index_is_the_high_word_of_the_product() {
        for len in [1usize, 2, 3, 7, 1000, 1 << 40] {
            assert_eq!(index_of(0, len), 0);
            assert_eq!(index_of(u64::MAX, len), len - 1);
            let mut last = 0;
            for k in 0..=64u64 {
                let bits = k.wrapping_mul(u64::MAX / 64);
                let i = index_of(bits, len);
                assert!(i >= last && i < len, "len {len}, bits {bits}");
                last = i;
            }
        }
        // len = 3: bits of 2^64 / 3 and more give 1.
        assert_eq!(index_of(u64::MAX / 3, 3), 0);
        assert_eq!(index_of(u64::MAX / 3 + 1, 3), 1);
    }

    /// [`uniform_index`] keeps the bits where the product's low word is at
    /// least 2^64 mod len and draws anew below. For len = 3, 2^64 mod 3 = 1,
    /// so bits = 0 (low word 0) is the one value replaced, and the
    /// replacement is the index of the next draw. For len = 3 * 2^62, bits
    /// = 4k + r gives the index 3k + floor(3r / 4): r = 0 and r = 1 both
    /// give 3k, so without the rejection half of the picks would be
    /// multiples of 3; the rejection replaces exactly r = 0 (low word
    /// (3r mod 4) 2^62 below 2^62), leaving a third. Checked on 10^5
    /// picks (binomial sd below 0.0016) at 6 sd (false alarm below 1e-8),
    /// with the plain multiply as the positive control.
    #[test]
    fn uniform_index_replaces_exactly_the_biased_bits() {
        let mut rng = SimRng::seed_from_u64(3);
        let mut twin = rng.clone();
        assert_eq!(uniform_index(0, 3, &mut rng), index_of(twin.next_u64(), 3));
        assert_eq!(rng, twin, "one draw replaced bits = 0");
        assert_eq!(uniform_index(1, 3, &mut rng), 0);
        assert_eq!(rng, twin, "bits = 1 is kept");
        let len = 3usize << 62;
        let (n, mut thirds, mut plain_thirds) = (100_000, 0usize, 0usize);
        for _ in 0..n {
            let bits = rng.next_u64();
            thirds += usize::from(uniform_index(bits, len, &mut rng).is_multiple_of(3));
            plain_thirds += usize::from(index_of(bits, len).is_multiple_of(3));
        }
        let (f, plain) = (thirds as f64 / n as f64, plain_thirds as f64 / n as f64);
        assert!((f - 1.0 / 3.0).abs() < 6.0 * 0.0016, "multiples of 3: {f}");
        assert!(
            (plain - 1.0 / 3.0).abs() > 6.0 * 0.0016,
            "plain multiply, multiples of 3: {plain}"
        );
    }
}
