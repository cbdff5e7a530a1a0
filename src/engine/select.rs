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
use rand::RngExt;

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

    /// The key item `id` is filed under, `None` when it is not filed.
    fn key_of(&self, id: u32) -> Option<usize>;

    /// Every filed item as `(id, key, weight)`, by increasing id (checks).
    fn filed(&self) -> Vec<(u32, usize, f64)>;

    /// Checks the selection's internal links and cached sums.
    fn check(&self) -> Result<(), InvariantError>;
}
