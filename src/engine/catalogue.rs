//! [`SizeClasses`]: the event-driven engine's [`Selection`] of clusters.
//! Items are grouped by key (the engine files each cluster under its size,
//! so all members of a class share one rate); a pick chooses a class by its
//! total weight, then a member uniformly.
//!
//! Layout: the classes sit in a `Vec` with swap-remove semantics (an
//! insertion-ordered map), found by key through `class_of_key` (a hash map:
//! memory by the number of classes, not by the largest key; it is consulted
//! only when an item changes class); each class's members sit in a `Vec`,
//! each id's position in `slot`, each id's key in `filed` (4 bytes each). A pick is a linear pass over
//! the non-empty classes, O(number of distinct keys), which stays small for
//! cluster sizes (at most about sqrt(2 n0)), then one uniform draw.
//!
//! The total is recomputed from the classes (in class order) whenever a
//! class changes, so it is bit for bit what a fresh pass gives. Both orders
//! (classes, and members inside a class) decide which item a given random
//! number picks: [`SizeClasses::to_parts`] and [`SizeClasses::from_parts`]
//! keep them across a checkpoint.

use super::SimRng;
use super::select::{Hint, Selection, index_of, uniform_index};
use crate::model::pages::prefetch;
use crate::model::state::InvariantError;
use rand::RngExt;
use rustc_hash::FxHashMap;

/// One class: every item filed under key `key`.
#[derive(Clone, Debug)]
pub struct Class {
    key: usize,
    weight: f64,
    /// Member ids; `SizeClasses::slot` holds each one's position.
    members: Vec<u32>,
}

impl Class {
    /// The key of the class.
    pub fn key(&self) -> usize {
        self.key
    }

    /// The weight of each member.
    pub fn weight(&self) -> f64 {
        self.weight
    }

    /// The members, in pick order.
    pub fn members(&self) -> &[u32] {
        &self.members
    }
}

/// Items grouped into classes of equal weight (see the module docs).
#[derive(Clone, Debug, Default)]
pub struct SizeClasses {
    classes: Vec<Class>,
    /// Index into `classes` of the class of each key, or [`NO_CLASS`].
    class_of_key: FxHashMap<u32, u32>,
    /// Key under which each id is filed (0 = not filed); empty until the
    /// first id is filed (a selection that stays empty, such as the movers
    /// of the default engine, costs nothing per id).
    filed: Vec<u32>,
    /// Position of each filed id in its class's `members`.
    slot: Vec<u32>,
    /// The id bound `filed` and `slot` take once used.
    ids: usize,
    /// Sum over classes, in class order, of weight * members.
    total: f64,
}

impl SizeClasses {
    /// The index of the class at cumulative weight `u` (0 <= u < total, in
    /// class order; rounding past the end gives the last class), `None`
    /// when nothing has positive weight.
    #[inline]
    fn class_at(&self, mut u: f64) -> Option<usize> {
        if self.total <= 0.0 {
            return None;
        }
        let mut chosen = None;
        for (i, c) in self.classes.iter().enumerate() {
            chosen = Some(i);
            let w = c.weight * c.members.len() as f64;
            if u < w {
                break;
            }
            u -= w;
        }
        chosen
    }
}

/// Why [`SizeClasses::from_parts`] refused saved classes.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum PartsError {
    /// A class without members.
    #[error("class {0} is empty")]
    Empty(usize),
    /// A key outside `1..=keys`.
    #[error("class {key} is outside 1..={keys}")]
    KeyRange {
        /// The key.
        key: usize,
        /// The largest key.
        keys: usize,
    },
    /// A class whose weight is not positive.
    #[error("class {key} has weight {weight}, so it cannot be filed")]
    NoWeight {
        /// The key.
        key: usize,
        /// Its weight (as text, to keep the error `Eq`).
        weight: String,
    },
    /// The same key twice.
    #[error("class {0} appears twice")]
    Duplicate(usize),
    /// An id beyond the id bound.
    #[error("class {key} lists item {id}, beyond the {ids} ids")]
    IdRange {
        /// The key.
        key: usize,
        /// The id.
        id: u32,
        /// The id bound.
        ids: usize,
    },
    /// The same id twice.
    #[error("item {0} filed twice")]
    Twice(u32),
}

impl SizeClasses {
    /// The classes in pick order.
    pub fn classes(&self) -> &[Class] {
        &self.classes
    }

    /// The key under which `id` is filed, if any.
    pub fn key_of(&self, id: u32) -> Option<usize> {
        match self.filed.get(id as usize) {
            Some(&k) if k != 0 => Some(k as usize),
            _ => None,
        }
    }

    /// Gives `filed` and `slot` their full length, once.
    fn allocate(&mut self) {
        if self.filed.len() < self.ids {
            self.filed.resize(self.ids, 0);
            self.slot.resize(self.ids, 0);
        }
    }

    /// The total summed afresh over the classes, in class order.
    fn fresh_total(&self) -> f64 {
        self.classes
            .iter()
            .map(|c| c.weight * c.members.len() as f64)
            .sum()
    }

    fn remove(&mut self, id: u32) {
        let old = self.filed.get(id as usize).copied().unwrap_or(0);
        if old == 0 {
            return;
        }
        let c = self.class_of_key[&old] as usize;
        let members = &mut self.classes[c].members;
        let at = self.slot[id as usize] as usize;
        members.swap_remove(at);
        if let Some(&moved) = members.get(at) {
            self.slot[moved as usize] = at as u32;
        }
        if members.is_empty() {
            self.classes.swap_remove(c);
            self.class_of_key.remove(&old);
            if let Some(moved) = self.classes.get(c) {
                self.class_of_key.insert(moved.key as u32, c as u32);
            }
        }
        self.filed[id as usize] = 0;
    }

    /// The classes with their members, in pick order (checkpoints).
    pub fn to_parts(&self) -> Vec<(usize, Vec<u32>)> {
        self.classes
            .iter()
            .map(|c| (c.key, c.members.clone()))
            .collect()
    }

    /// Rebuilds a selection from [`SizeClasses::to_parts`], orders kept,
    /// with ids below `ids`, keys in `1..=keys` and each class's weight from
    /// `weight(key)`. Checks that the parts are self-consistent; whether
    /// they describe a state is the engine's to check.
    pub fn from_parts(
        parts: Vec<(usize, Vec<u32>)>,
        ids: usize,
        keys: usize,
        weight: impl Fn(usize) -> f64,
    ) -> Result<SizeClasses, PartsError> {
        let mut sel = SizeClasses::with_capacity(ids, keys);
        sel.allocate();
        for (key, members) in parts {
            if members.is_empty() {
                return Err(PartsError::Empty(key));
            }
            if key == 0 || key > keys {
                return Err(PartsError::KeyRange { key, keys });
            }
            let w = weight(key);
            if w.is_nan() || w <= 0.0 {
                return Err(PartsError::NoWeight {
                    key,
                    weight: w.to_string(),
                });
            }
            if sel.class_of_key.contains_key(&(key as u32)) {
                return Err(PartsError::Duplicate(key));
            }
            for (i, &id) in members.iter().enumerate() {
                if id as usize >= ids {
                    return Err(PartsError::IdRange { key, id, ids });
                }
                if sel.filed[id as usize] != 0 {
                    return Err(PartsError::Twice(id));
                }
                sel.filed[id as usize] = key as u32;
                sel.slot[id as usize] = i as u32;
            }
            sel.class_of_key
                .insert(key as u32, sel.classes.len() as u32);
            sel.classes.push(Class {
                key,
                weight: w,
                members,
            });
        }
        sel.total = sel.fresh_total();
        Ok(sel)
    }
}

impl Selection for SizeClasses {
    fn with_capacity(ids: usize, _keys: usize) -> SizeClasses {
        SizeClasses {
            classes: Vec::new(),
            class_of_key: FxHashMap::default(),
            filed: Vec::new(),
            slot: Vec::new(),
            ids,
            total: 0.0,
        }
    }

    fn update(&mut self, id: u32, key: usize, weight: f64) {
        let filed = weight > 0.0 && key != 0;
        if filed && self.key_of(id) == Some(key) {
            return;
        }
        self.remove(id);
        if filed {
            self.allocate();
            let next = self.classes.len() as u32;
            let c = *self.class_of_key.entry(key as u32).or_insert(next) as usize;
            if c == next as usize {
                self.classes.push(Class {
                    key,
                    weight,
                    members: Vec::new(),
                });
            }
            debug_assert_eq!(self.classes[c].weight, weight, "one weight per key");
            let members = &mut self.classes[c].members;
            self.slot[id as usize] = members.len() as u32;
            members.push(id);
            self.filed[id as usize] = key as u32;
        }
        self.total = self.fresh_total();
    }

    #[inline]
    fn total(&self) -> f64 {
        self.total
    }

    fn pick_at(&self, u: f64, rng: &mut SimRng) -> Option<u32> {
        let members = &self.classes[self.class_at(u)?].members;
        members.get(rng.random_range(0..members.len())).copied()
    }

    fn pick_with(&self, u: f64, bits: u64, rng: &mut SimRng) -> Option<u32> {
        let members = &self.classes[self.class_at(u)?].members;
        members
            .get(uniform_index(bits, members.len(), rng))
            .copied()
    }

    #[inline]
    fn hint(&self, u: f64, bits: u64) -> Option<Hint> {
        let c = self.class_at(u)?;
        let members = &self.classes[c].members;
        let slot = index_of(bits, members.len());
        prefetch(members.as_ptr().wrapping_add(slot));
        Some(Hint {
            group: c as u32,
            slot: slot as u32,
        })
    }

    #[inline]
    fn hinted(&self, hint: Hint) -> Option<u32> {
        let class = self.classes.get(hint.group as usize)?;
        class.members.get(hint.slot as usize).copied()
    }

    fn key_of(&self, id: u32) -> Option<usize> {
        SizeClasses::key_of(self, id)
    }

    fn filed(&self) -> Vec<(u32, usize, f64)> {
        let mut v: Vec<(u32, usize, f64)> = self
            .classes
            .iter()
            .flat_map(|c| c.members.iter().map(move |&id| (id, c.key, c.weight)))
            .collect();
        v.sort_unstable_by_key(|e| e.0);
        v
    }

    fn check(&self) -> Result<(), InvariantError> {
        let fail = |m: String| Err(InvariantError(m));
        let mut members = 0;
        for (c, class) in self.classes.iter().enumerate() {
            if self.class_of_key.get(&(class.key as u32)) != Some(&(c as u32)) {
                return fail(format!(
                    "class {c} of key {} not found by its key",
                    class.key
                ));
            }
            if class.members.is_empty() {
                return fail(format!("class of key {} is empty", class.key));
            }
            for (i, &id) in class.members.iter().enumerate() {
                if self.filed[id as usize] as usize != class.key
                    || self.slot[id as usize] != i as u32
                {
                    return fail(format!(
                        "item {id} at position {i} of class {}: filed {} at slot {}",
                        class.key, self.filed[id as usize], self.slot[id as usize]
                    ));
                }
            }
            members += class.members.len();
        }
        let filed = self.filed.iter().filter(|&&n| n != 0).count();
        if filed != members {
            return fail(format!("{filed} items filed, {members} class members"));
        }
        let fresh = self.fresh_total();
        if fresh.to_bits() != self.total.to_bits() {
            return fail(format!("cached total {}, fresh sum {fresh}", self.total));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    #[test]
    fn picks_follow_the_weights_and_parts_round_trip() {
        let mut s = SizeClasses::with_capacity(6, 4);
        s.update(0, 1, 1.0);
        s.update(1, 2, 3.0);
        s.update(2, 2, 3.0);
        s.update(3, 4, 0.0); // not filed
        assert_eq!(s.total(), 7.0);
        s.check().unwrap();
        let mut rng = SimRng::seed_from_u64(1);
        let mut counts = [0usize; 6];
        let n = 70_000;
        for _ in 0..n {
            counts[s.pick(&mut rng).unwrap() as usize] += 1;
        }
        // Expected 10000, 30000, 30000: binomial sd <= 122, checked at 5 sd.
        for (id, want) in [(0, 10_000.0), (1, 30_000.0), (2, 30_000.0)] {
            assert!((counts[id] as f64 - want).abs() < 5.0 * 122.0, "{counts:?}");
        }
        assert_eq!(counts[3], 0);
        // The same with the picks' numbers drawn ahead (`pick_with`), and
        // the hint of each pick, made before it, names the same item.
        let mut counts = [0usize; 6];
        for _ in 0..n {
            let (u, bits) = (rng.random::<f64>() * s.total(), rng.next_u64());
            let hinted = s.hint(u, bits).and_then(|h| s.hinted(h));
            let id = s.pick_with(u, bits, &mut rng).unwrap();
            assert_eq!(hinted, Some(id));
            counts[id as usize] += 1;
        }
        for (id, want) in [(0, 10_000.0), (1, 30_000.0), (2, 30_000.0)] {
            assert!((counts[id] as f64 - want).abs() < 5.0 * 122.0, "{counts:?}");
        }
        assert_eq!(counts[3], 0);
        let back =
            SizeClasses::from_parts(s.to_parts(), 6, 4, |k| [0.0, 1.0, 3.0, 0.0, 0.0][k]).unwrap();
        assert_eq!(back.filed(), s.filed());
        assert_eq!(back.total().to_bits(), s.total().to_bits());
        s.update(1, 0, 0.0);
        s.update(2, 0, 0.0);
        s.check().unwrap();
        assert_eq!(s.total(), 1.0);
        assert_eq!(
            SizeClasses::from_parts(vec![(2, vec![1, 1])], 6, 4, |_| 1.0).unwrap_err(),
            PartsError::Twice(1)
        );
    }
}
