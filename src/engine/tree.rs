//! [`SumTree`]: items with individual weights, picked with probability
//! proportional to weight. Knows no physics.
//!
//! A complete binary tree over a power-of-two number of leaves, stored as an
//! array (node i has children 2i and 2i+1, the root is node 1). Every inner
//! node is *recomputed* from its two children whenever a leaf below it
//! changes, never incremented, so the tree is a pure function of its leaves:
//! no drift, and a tree rebuilt from the same leaves (a checkpoint) has the
//! same bits and makes the same picks.
//!
//! Costs: setting one leaf O(log n); [`SumTree::set_many`] recomputes each
//! touched inner node once, O(k log(n / k) + k) for k leaves; a pick descends
//! from the root, O(log n).

/// Weighted items `0..len` (see the module docs).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SumTree {
    /// `nodes[leaves + i]` is the weight of item i; `nodes[1]` the total.
    nodes: Vec<f64>,
    leaves: usize,
    len: usize,
    /// Scratch for [`SumTree::set_many`]: parents still to recompute.
    pending: Vec<usize>,
}

impl SumTree {
    /// `len` items of weight 0.
    pub fn new(len: usize) -> SumTree {
        let leaves = len.max(1).next_power_of_two();
        SumTree {
            nodes: vec![0.0; 2 * leaves],
            leaves,
            len,
            pending: Vec::new(),
        }
    }

    /// A tree over `weights` (item i weighs `weights[i]`), built bottom-up.
    pub fn from_weights(weights: &[f64]) -> SumTree {
        SumTree::from_fn(weights.len(), |i| weights[i])
    }

    /// A tree over `len` items, item i weighing `weight(i)` (called once per
    /// item, in order), built bottom-up without a copy of the weights.
    pub fn from_fn(len: usize, mut weight: impl FnMut(usize) -> f64) -> SumTree {
        let mut t = SumTree::new(len);
        for i in 0..len {
            t.nodes[t.leaves + i] = weight(i);
        }
        for i in (1..t.leaves).rev() {
            t.nodes[i] = t.nodes[2 * i] + t.nodes[2 * i + 1];
        }
        t
    }

    /// Number of items.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether there are no items.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Weight of item `i`.
    #[inline]
    pub fn get(&self, i: usize) -> f64 {
        self.nodes[self.leaves + i]
    }

    /// Sum of all weights (the root).
    #[inline]
    pub fn total(&self) -> f64 {
        self.nodes[1]
    }

    /// Sets the weight of item `i` and recomputes its ancestors.
    pub fn set(&mut self, i: usize, w: f64) {
        let mut n = self.leaves + i;
        self.nodes[n] = w;
        // Floating-point addition is commutative, so node + sibling is the
        // parent's left + right, bit for bit.
        while n > 1 {
            let sum = self.nodes[n] + self.nodes[n ^ 1];
            n /= 2;
            self.nodes[n] = sum;
        }
    }

    /// Sets several leaves, then recomputes every ancestor of them once,
    /// level by level.
    pub fn set_many(&mut self, items: impl IntoIterator<Item = (usize, f64)>) {
        let mut pending = std::mem::take(&mut self.pending);
        pending.clear();
        for (i, w) in items {
            let n = self.leaves + i;
            self.nodes[n] = w;
            pending.push(n / 2);
        }
        while !pending.is_empty() {
            pending.sort_unstable();
            pending.dedup();
            if pending[0] == 0 {
                break;
            }
            for p in pending.iter_mut() {
                self.nodes[*p] = self.nodes[2 * *p] + self.nodes[2 * *p + 1];
                *p /= 2;
            }
        }
        self.pending = pending;
    }

    /// The item at cumulative weight `u` (0 <= u < total): the item i with
    /// sum(w[..i]) <= u < sum(w[..=i]), following the tree's own sums. A
    /// `u` at or past the total (rounding) gives the last item of positive
    /// weight. `None` when every weight is 0.
    pub fn find(&self, mut u: f64) -> Option<usize> {
        if self.total().is_nan() || self.total() <= 0.0 {
            return None;
        }
        let mut n = 1;
        while n < self.leaves {
            let left = self.nodes[2 * n];
            let right = self.nodes[2 * n + 1];
            if u < left || right <= 0.0 {
                n *= 2;
            } else {
                u -= left;
                n = 2 * n + 1;
            }
        }
        Some(n - self.leaves)
    }

    /// Whether every inner node equals the sum of its children, bit for bit
    /// (checks). Returns the first node that does not.
    pub fn first_stale_node(&self) -> Option<usize> {
        (1..self.leaves).find(|&i| {
            self.nodes[i].to_bits() != (self.nodes[2 * i] + self.nodes[2 * i + 1]).to_bits()
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn finds_items_by_cumulative_weight() {
        let t = SumTree::from_weights(&[1.0, 0.0, 2.0, 3.0, 0.5]);
        assert_eq!(t.total(), 6.5);
        assert_eq!(t.find(0.0), Some(0));
        assert_eq!(t.find(0.999), Some(0));
        assert_eq!(t.find(1.0), Some(2));
        assert_eq!(t.find(2.999), Some(2));
        assert_eq!(t.find(3.0), Some(3));
        assert_eq!(t.find(6.0), Some(4));
        assert_eq!(t.find(6.5), Some(4), "rounding past the total");
        assert_eq!(t.find(100.0), Some(4));
        assert_eq!(SumTree::new(3).find(0.0), None);
    }

    proptest! {
        /// Incremental updates, one by one or in batches, give the same bits
        /// as a tree built from the final leaves.
        #[test]
        fn updates_equal_a_rebuild(
            len in 1usize..70,
            ops in proptest::collection::vec((0usize..70, 0.0f64..10.0, any::<bool>()), 0..200),
        ) {
            let mut t = SumTree::new(len);
            let mut w = vec![0.0; len];
            let mut batch = Vec::new();
            for (i, x, now) in ops {
                let i = i % len;
                w[i] = x;
                batch.push((i, x));
                if now {
                    t.set_many(batch.drain(..));
                }
            }
            t.set_many(batch.drain(..));
            let fresh = SumTree::from_weights(&w);
            prop_assert_eq!(t.first_stale_node(), None);
            prop_assert_eq!(t.total().to_bits(), fresh.total().to_bits());
            prop_assert_eq!(&t.nodes, &fresh.nodes);
        }
    }
}
