//! Compact storage for the cluster bookkeeping of [`super::clusters`]: the
//! member list of every cluster id in one shared arena ([`Lists`]), and the
//! set of living ids with O(1) removal ([`IdSet`]).
//!
//! Why not `Vec<Vec<u32>>` and an `IndexSet`: a lattice at density 0.05
//! starts with about 0.75 clusters per cell, most of one or two cells, and a
//! vector per cluster costs its 24-byte header plus a heap block of at least
//! 32 bytes; a hash set another 25 to 35 bytes per id. Here an id costs 12
//! bytes of span and 8 of set position, and a cell about 4 to 8 bytes of
//! arena. The orders are those of the structures they replace: a list keeps
//! its cells in insertion order (appends go to its end), and removing an id
//! from the set moves the last id into its place (`swap_remove`).
//!
//! Cost: `get` and `len` O(1); `append` amortised O(cells appended) (a list
//! that outgrows its room moves to the arena's end with a quarter more room
//! than it needs; the arena grows by a quarter at a time and is compacted,
//! in id order, when it is full and holes make up a quarter of it).

use serde::de::{SeqAccess, Visitor};
use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// A list's place in the arena.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
struct Span {
    start: u32,
    len: u32,
    room: u32,
}

/// One list of `u32` per id, all in one arena (see the module docs).
/// Serialised as a list of lists (the JSON of a `Vec<Vec<u32>>`); equal
/// when the lists are, wherever they lie in the arena.
#[derive(Clone, Debug, Default)]
pub struct Lists {
    arena: Vec<u32>,
    spans: Vec<Span>,
    /// Arena slots that belong to no list's room.
    holes: usize,
}

impl Lists {
    /// No lists, with room reserved for `cells` entries and `ids` lists.
    pub fn with_capacity(cells: usize, ids: usize) -> Lists {
        Lists {
            arena: Vec::with_capacity(cells),
            spans: Vec::with_capacity(ids),
            holes: 0,
        }
    }

    /// Number of ids (lists, empty or not).
    #[inline]
    pub fn ids(&self) -> usize {
        self.spans.len()
    }

    /// The list of `id`.
    #[inline]
    pub fn get(&self, id: u32) -> &[u32] {
        let Span { start, len, .. } = self.spans[id as usize];
        &self.arena[start as usize..(start + len) as usize]
    }

    /// Prefetches the place of the list of `id` (any id: a hint).
    #[inline]
    pub fn hint_span(&self, id: u32) {
        super::pages::prefetch(self.spans.as_ptr().wrapping_add(id as usize));
    }

    /// The arena position and length of the list of `id`, its first
    /// `up_to` entries prefetched; `None` for an id past the lists.
    #[inline]
    pub fn hint_list(&self, id: u32, up_to: usize) -> Option<(u32, u32)> {
        let span = *self.spans.get(id as usize)?;
        let n = (span.len as usize).min(up_to);
        if n > 0 {
            let p = self.arena.as_ptr().wrapping_add(span.start as usize);
            super::pages::prefetch(p);
            super::pages::prefetch(p.wrapping_add(n - 1));
        }
        Some((span.start, span.len))
    }

    /// The arena's entries from position `start`, at most `len` of them
    /// (fewer where the arena ends: positions from a stale hint are safe).
    #[inline]
    pub fn arena_from(&self, start: u32, len: u32) -> &[u32] {
        let start = (start as usize).min(self.arena.len());
        let end = (start + len as usize).min(self.arena.len());
        &self.arena[start..end]
    }

    /// Length of the list of `id`.
    #[inline]
    pub fn len(&self, id: u32) -> usize {
        self.spans[id as usize].len as usize
    }

    /// Gives back the memory reserved for ids and entries beyond those in
    /// use (after a bulk build whose final count was not known).
    pub fn shrink_to_fit(&mut self) {
        self.spans.shrink_to_fit();
        self.arena.shrink_to_fit();
    }

    /// Adds a new id whose list is `items` (exactly its room); returns the id.
    pub fn push(&mut self, items: &[u32]) -> u32 {
        let id = self.spans.len() as u32;
        let start = self.arena.len() as u32;
        self.arena.extend_from_slice(items);
        self.spans.push(Span {
            start,
            len: items.len() as u32,
            room: items.len() as u32,
        });
        id
    }

    /// Moves the list of `from` to the end of the list of `to` (in order),
    /// leaving `from` empty.
    pub fn absorb(&mut self, to: u32, from: u32) {
        let extra = self.spans[from as usize].len;
        self.make_room(to, extra);
        let (src, dst) = (self.spans[from as usize], self.spans[to as usize]);
        let at = (dst.start + dst.len) as usize;
        self.arena
            .copy_within(src.start as usize..(src.start + src.len) as usize, at);
        self.spans[to as usize].len += extra;
        self.holes += src.room as usize;
        self.spans[from as usize] = Span::default();
    }

    /// Ensures the list of `id` has room for `extra` more entries.
    fn make_room(&mut self, id: u32, extra: u32) {
        let span = self.spans[id as usize];
        let need = span.len + extra;
        if need <= span.room {
            return;
        }
        // A quarter more than needed (not twice the old room): the moves
        // stay amortised O(1) per entry, and a list holds at most a quarter
        // of spare room.
        let room = (need + need / 4).max(4);
        if (span.start + span.room) as usize == self.arena.len() {
            // The last list grows in place.
            let grow = (span.start + room) as usize - self.arena.len();
            self.reserve(grow);
            self.arena.resize((span.start + room) as usize, 0);
            self.spans[id as usize].room = room;
            return;
        }
        if self.arena.len() + room as usize > self.arena.capacity()
            && 4 * self.holes > self.arena.len()
        {
            // Reuse the holes before asking for more memory.
            self.compact(room as usize);
        }
        self.reserve(room as usize);
        let span = self.spans[id as usize];
        let start = self.arena.len() as u32;
        self.arena
            .extend_from_within(span.start as usize..(span.start + span.len) as usize);
        self.arena.resize((start + room) as usize, 0);
        self.holes += span.room as usize;
        self.spans[id as usize] = Span {
            start,
            len: span.len,
            room,
        };
    }

    /// Room for `extra` more entries, growing the arena by a quarter (not
    /// Vec's doubling): with rooms at most a quarter over their lists and
    /// compaction at a quarter of holes, the arena holds at most about 1.7
    /// entries per cell, and its capacity about 2.1.
    fn reserve(&mut self, extra: usize) {
        if self.arena.len() + extra > self.arena.capacity() {
            self.arena.reserve_exact(extra.max(self.arena.len() / 4));
        }
    }

    /// Rewrites the arena without holes, lists in id order, each with its
    /// room, leaving space for `extra` more entries and a quarter more.
    fn compact(&mut self, extra: usize) {
        let live = self.arena.len() - self.holes;
        let mut arena = Vec::with_capacity(live + extra.max(live / 4));
        for span in &mut self.spans {
            let start = arena.len() as u32;
            arena.extend_from_slice(
                &self.arena[span.start as usize..(span.start + span.room) as usize],
            );
            span.start = start;
        }
        self.arena = arena;
        self.holes = 0;
    }
}

impl PartialEq for Lists {
    fn eq(&self, other: &Lists) -> bool {
        self.ids() == other.ids() && (0..self.ids() as u32).all(|id| self.get(id) == other.get(id))
    }
}

impl Eq for Lists {}

impl From<Vec<Vec<u32>>> for Lists {
    fn from(lists: Vec<Vec<u32>>) -> Lists {
        let mut out = Lists::with_capacity(lists.iter().map(Vec::len).sum(), lists.len());
        for list in &lists {
            out.push(list);
        }
        out
    }
}

impl Serialize for Lists {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.collect_seq((0..self.ids() as u32).map(|id| self.get(id)))
    }
}

impl<'de> Deserialize<'de> for Lists {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Lists, D::Error> {
        struct Visit;
        impl<'de> Visitor<'de> for Visit {
            type Value = Lists;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a list of lists of cell ids")
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Lists, A::Error> {
                let mut lists = Lists::default();
                while let Some(list) = seq.next_element::<Vec<u32>>()? {
                    lists.push(&list);
                }
                Ok(lists)
            }
        }
        deserializer.deserialize_seq(Visit)
    }
}

/// Marker for "not in the set" in [`IdSet`] positions.
const ABSENT: u32 = u32::MAX;

/// A set of ids below a bound, in a dense order: `as_slice()[i]` is the i-th
/// id, and removing an id moves the last one into its place.
#[derive(Clone, Debug, Default)]
pub struct IdSet {
    ids: Vec<u32>,
    /// Position in `ids` of each id, or [`ABSENT`].
    pos: Vec<u32>,
}

impl IdSet {
    /// An empty set with room for ids below `bound`.
    pub fn with_capacity(bound: usize) -> IdSet {
        IdSet {
            ids: Vec::with_capacity(bound),
            pos: Vec::with_capacity(bound),
        }
    }

    /// Gives back the memory reserved beyond the ids in use.
    pub fn shrink_to_fit(&mut self) {
        self.ids.shrink_to_fit();
        self.pos.shrink_to_fit();
    }

    /// Adds `id` last; false (and no change) when it is already in.
    pub fn insert(&mut self, id: u32) -> bool {
        let i = id as usize;
        if i >= self.pos.len() {
            self.pos.resize(i + 1, ABSENT);
        }
        if self.pos[i] != ABSENT {
            return false;
        }
        self.pos[i] = self.ids.len() as u32;
        self.ids.push(id);
        true
    }

    /// Removes `id`, moving the last id into its place; false when absent.
    pub fn swap_remove(&mut self, id: u32) -> bool {
        let Some(&at) = self.pos.get(id as usize) else {
            return false;
        };
        if at == ABSENT {
            return false;
        }
        let last = *self.ids.last().expect("a present id");
        self.ids.swap_remove(at as usize);
        if last != id {
            self.pos[last as usize] = at;
        }
        self.pos[id as usize] = ABSENT;
        true
    }

    /// Whether `id` is in the set.
    #[inline]
    pub fn contains(&self, id: u32) -> bool {
        self.pos.get(id as usize).is_some_and(|&p| p != ABSENT)
    }

    /// The ids, in the set's order.
    #[inline]
    pub fn as_slice(&self) -> &[u32] {
        &self.ids
    }

    /// Number of ids.
    #[inline]
    pub fn len(&self) -> usize {
        self.ids.len()
    }

    /// Whether the set is empty.
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.ids.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use indexmap::IndexSet;
    use proptest::prelude::*;

    proptest! {
        /// Lists behave as a `Vec<Vec<u32>>` under pushes and merges, through
        /// relocations and compactions.
        #[test]
        fn lists_match_nested_vectors(ops in prop::collection::vec((0u8..3, 0usize..64, 0usize..64), 1..300)) {
            let mut lists = Lists::default();
            let mut model: Vec<Vec<u32>> = Vec::new();
            let mut next = 0u32;
            for (op, a, b) in ops {
                if op == 0 || model.len() < 2 {
                    let items: Vec<u32> = (0..(a % 5) as u32 + 1).map(|k| next + k).collect();
                    next += items.len() as u32;
                    prop_assert_eq!(lists.push(&items) as usize, model.len());
                    model.push(items);
                } else {
                    let (to, from) = (a % model.len(), b % model.len());
                    if to == from {
                        continue;
                    }
                    lists.absorb(to as u32, from as u32);
                    let moved = std::mem::take(&mut model[from]);
                    model[to].extend(moved);
                }
                prop_assert!(lists.holes <= lists.arena.len());
            }
            for (id, want) in model.iter().enumerate() {
                prop_assert_eq!(lists.get(id as u32), &want[..]);
                prop_assert_eq!(lists.len(id as u32), want.len());
            }
        }

        /// Lists read back from their JSON, which is that of nested vectors.
        #[test]
        fn lists_serialise_as_nested_vectors(model in prop::collection::vec(prop::collection::vec(0u32..100, 0..4), 0..20)) {
            let lists = Lists::from(model.clone());
            let json = serde_json::to_string(&lists).unwrap();
            prop_assert_eq!(&json, &serde_json::to_string(&model).unwrap());
            prop_assert_eq!(serde_json::from_str::<Lists>(&json).unwrap(), lists);
        }

        /// The set keeps the order of an `IndexSet` under `swap_remove`.
        #[test]
        fn id_set_matches_index_set(ops in prop::collection::vec((any::<bool>(), 0u32..40), 1..200)) {
            let mut set = IdSet::default();
            let mut model = IndexSet::new();
            for (insert, id) in ops {
                if insert {
                    prop_assert_eq!(set.insert(id), model.insert(id));
                } else {
                    prop_assert_eq!(set.swap_remove(id), model.swap_remove(&id));
                }
                prop_assert_eq!(set.as_slice(), &model.iter().copied().collect::<Vec<_>>()[..]);
                prop_assert_eq!(set.contains(id), model.contains(&id));
            }
        }
    }
}
