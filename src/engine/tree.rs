//! [`SumTree`]: items with individual weights, picked with probability
//! proportional to weight. Knows no physics.
//!
//! The weights sit in blocks of 8 (one cache line each, the last block
//! padded with zeros), and a complete binary tree over the blocks' sums is
//! stored as an array (node i has children 2i and 2i+1, the root is node
//! 1). A block's sum is always *recomputed* from its 8 weights in one fixed
//! order (`block_sum`), and every inner node from its two children, never
//! incremented, so the tree is a pure function of its leaves: no drift, and
//! a tree rebuilt from the same leaves (a checkpoint) has the same bits and
//! makes the same picks.
//!
//! Against a binary tree over the items themselves: about 10 to 12 bytes
//! per item instead of 16 to 32 (the padding to a power of two is paid on
//! an eighth of the items), three levels fewer, and a pick ends with one
//! cache line scanned without a branch per entry. Summing a block right
//! after writing one of its entries reads the entries one at a time
//! (`read_each`).
//!
//! Costs: setting one weight O(log(n / 8)); [`SumTree::set_many`]
//! recomputes each touched block and inner node once;
//! [`SumTree::set_below_top`] stops below the top five levels, which
//! [`SumTree::close_top`] then recomputes once for several weights (31
//! nodes); a pick descends from the root three levels at a time, each
//! step a scan of eight nodes without a branch on the data, O(log(n / 8)),
//! then scans one block.

/// The entries of one block.
const BLOCK: usize = 8;

/// The nodes `1..TOP` (the top five levels) are what
/// [`SumTree::set_below_top`] leaves to [`SumTree::close_top`]. Against the
/// top four (16): 1.01x to 1.025x in a compaction run (probably: the paths of a
/// window's ~8 weights meet less often below the nodes left to the close,
/// whose adds do not wait on each other), the early phase unchanged; the
/// top six (64): 0.97x.
const TOP: usize = 32;

/// Eight weights on one cache line.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[repr(C, align(64))]
struct Block([f64; BLOCK]);

/// The sum of a block in the tree's fixed order:
/// ((b0 + b1) + (b2 + b3)) + ((b4 + b5) + (b6 + b7)).
#[inline]
fn block_sum(b: &[f64; BLOCK]) -> f64 {
    ((b[0] + b[1]) + (b[2] + b[3])) + ((b[4] + b[5]) + (b[6] + b[7]))
}

/// Weighted items `0..len` (see the module docs).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SumTree {
    /// Item i is entry i % 8 of block i / 8.
    blocks: Vec<Block>,
    /// `nodes[leaves + b]` is the sum of block b; `nodes[1]` the total.
    nodes: Vec<f64>,
    leaves: usize,
    len: usize,
    /// Scratch for [`SumTree::set_many`]: blocks and parents still to sum.
    pending: Vec<usize>,
}

impl SumTree {
    /// `len` items of weight 0.
    pub fn new(len: usize) -> SumTree {
        let blocks = len.div_ceil(BLOCK).max(1);
        let leaves = blocks.next_power_of_two();
        SumTree {
            blocks: vec![Block::default(); blocks],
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
            t.blocks[i / BLOCK].0[i % BLOCK] = weight(i);
        }
        for (b, block) in t.blocks.iter().enumerate() {
            t.nodes[t.leaves + b] = block_sum(&block.0);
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
        self.blocks[i / BLOCK].0[i % BLOCK]
    }

    /// Sum of all weights (the root).
    #[inline]
    pub fn total(&self) -> f64 {
        self.nodes[1]
    }

    /// Sets the weight of item `i` and recomputes the sums above it.
    #[inline]
    pub fn set(&mut self, i: usize, w: f64) {
        self.set_up_to(i, w, 1);
    }

    /// [`SumTree::set`] without the top of the tree: the path from item
    /// `i` is recomputed up to the nodes of [`TOP`] and below, and the few
    /// nodes above them are left stale until [`SumTree::close_top`]. For
    /// several weights set in a row (a move's window, about 8), which
    /// would each recompute the same top nodes: the tree is a function of
    /// its leaves, so recomputing a node later gives the bits it would
    /// have had. Nothing may read the total or pick before `close_top`.
    #[inline]
    pub fn set_below_top(&mut self, i: usize, w: f64) {
        self.set_up_to(i, w, self.top());
    }

    /// Sets the weight of item `i` and recomputes the sums above it up to
    /// node `top` (1: the root) and the nodes of its level.
    ///
    /// Each parent is the sum just computed plus the sibling, kept in a
    /// register rather than read back from the node just stored: the same
    /// bits (floating-point addition is commutative, so node + sibling is
    /// the parent's left + right), with one load and one addition per level
    /// on the chain instead of a store forwarded to the next level's load.
    #[inline(always)]
    fn set_up_to(&mut self, i: usize, w: f64, top: usize) {
        let (b, r) = (i / BLOCK, i % BLOCK);
        let block = &mut self.blocks[b].0;
        block[r] = w;
        let mut sum = block_sum(&read_each(block));
        let mut n = self.leaves + b;
        let nodes = &mut self.nodes[..2 * self.leaves];
        nodes[n] = sum;
        while n >= 2 * top {
            // n < 2 leaves (it starts at leaves + b, b < leaves, and halves),
            // so n ^ 1 and n / 2 are nodes too: no bounds checks.
            debug_assert!(n < nodes.len());
            // SAFETY: n ^ 1 < 2 leaves = nodes.len() and n / 2 < n, as above.
            unsafe {
                sum += *nodes.get_unchecked(n ^ 1);
                n /= 2;
                *nodes.get_unchecked_mut(n) = sum;
            }
        }
    }

    /// Recomputes the nodes above the ones [`SumTree::set_below_top`]
    /// keeps, each from its two children, deepest first: after it the tree
    /// is whole again.
    #[inline]
    pub fn close_top(&mut self) {
        if self.leaves >= TOP {
            // A fixed size: the loop unrolls, without bounds checks.
            let nodes: &mut [f64; 2 * TOP] = (&mut self.nodes[..2 * TOP])
                .try_into()
                .expect("a tree of TOP leaves or more has 2 TOP nodes");
            for n in (1..TOP).rev() {
                nodes[n] = nodes[2 * n] + nodes[2 * n + 1];
            }
            return;
        }
        let top = self.top();
        let nodes = &mut self.nodes[..2 * top];
        for n in (1..top).rev() {
            nodes[n] = nodes[2 * n] + nodes[2 * n + 1];
        }
    }

    /// The first node that [`SumTree::set_below_top`] keeps: [`TOP`], or
    /// the first block's node on a smaller tree.
    #[inline]
    fn top(&self) -> usize {
        TOP.min(self.leaves)
    }

    /// Sets several leaves, then recomputes every block sum and inner node
    /// above them once, level by level.
    pub fn set_many(&mut self, items: impl IntoIterator<Item = (usize, f64)>) {
        let mut pending = std::mem::take(&mut self.pending);
        pending.clear();
        for (i, w) in items {
            self.blocks[i / BLOCK].0[i % BLOCK] = w;
            pending.push(i / BLOCK);
        }
        pending.sort_unstable();
        pending.dedup();
        for b in pending.iter_mut() {
            self.nodes[self.leaves + *b] = block_sum(&read_each(&self.blocks[*b].0));
            *b = (self.leaves + *b) / 2;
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
    ///
    /// Three levels at a time: the binary descent's test at each level is
    /// a coin flip at the upper levels, which the processor mispredicts
    /// about every other level; a step over the eight nodes three levels
    /// down counts the prefix sums at most `u` without a branch (1.03x in a
    /// compaction run, 21 pairs). It subtracts the sums above `u` in
    /// another order than the binary descent did, so the two can differ
    /// only where `u` lies within rounding of a boundary between items.
    pub fn find(&self, mut u: f64) -> Option<usize> {
        if self.total().is_nan() || self.total() <= 0.0 {
            return None;
        }
        let nodes = &self.nodes[..2 * self.leaves];
        // Three levels at a time (the first step takes what is left over:
        // one or two), each without a branch on the data.
        let depth = self.leaves.trailing_zeros();
        let mut n = 1;
        let mut levels = depth % 3;
        if levels == 0 {
            levels = 3.min(depth);
        }
        let mut left = depth;
        while left > 0 {
            let (j, below) = match levels {
                1 => descend::<2>(nodes, n, u),
                2 => descend::<4>(nodes, n, u),
                _ => descend::<8>(nodes, n, u),
            };
            u -= below;
            n = (n << levels) + j;
            left -= levels;
            levels = 3;
        }
        let b = n - self.leaves;
        Some(b * BLOCK + choose(&self.blocks[b].0, u))
    }

    /// Whether every block sum and inner node equals the sum of its block
    /// or children, bit for bit (checks). Returns the first node that does
    /// not.
    pub fn first_stale_node(&self) -> Option<usize> {
        let stale_block = (0..self.leaves).find(|&b| {
            let sum = self.blocks.get(b).map_or(0.0, |block| block_sum(&block.0));
            self.nodes[self.leaves + b].to_bits() != sum.to_bits()
        });
        stale_block.map(|b| self.leaves + b).or_else(|| {
            (1..self.leaves).find(|&i| {
                self.nodes[i].to_bits() != (self.nodes[2 * i] + self.nodes[2 * i + 1]).to_bits()
            })
        })
    }
}

/// The entries of `block`, read one at a time. A block is summed right
/// after one of its entries was written; read two or four entries at once,
/// as the compiler otherwise would, a read that overlaps the narrower write
/// still in flight waits until the write reaches the cache (it cannot be
/// forwarded), which made setting a weight three times slower. A volatile
/// read is never merged with its neighbours.
#[inline]
fn read_each(block: &[f64; BLOCK]) -> [f64; BLOCK] {
    // SAFETY: every `&block[t]` is a valid, aligned, initialised f64 of a
    // live borrow; a volatile read of it is an ordinary read.
    std::array::from_fn(|t| unsafe { std::ptr::read_volatile(&block[t]) })
}

/// One step of [`SumTree::find`] from node `n`, over its `W` descendants
/// `log2 W` levels down (nodes `W n..W n + W`, next to each other): the
/// one at cumulative weight `u` (the last whose prefix sum is at most `u`,
/// counted without a branch per entry), and that prefix sum. The prefix
/// sums are the tree's own nodes between the levels, plus at most two
/// additions, so they do not decrease. A descendant of weight 0 (`u` at
/// or past the node's sum, by rounding) gives way to the last one of
/// positive weight.
#[inline(always)]
fn descend<const W: usize>(nodes: &[f64], n: usize, u: f64) -> (usize, f64) {
    let g: &[f64; W] = nodes[W * n..W * n + W].try_into().expect("W entries");
    let mut prefix = [0.0; 8];
    match W {
        2 => prefix[1] = g[0],
        4 => {
            let p2 = nodes[2 * n];
            prefix[1..4].copy_from_slice(&[g[0], p2, p2 + g[2]]);
        }
        _ => {
            let (p2, p4) = (nodes[4 * n], nodes[2 * n]);
            let p6 = p4 + nodes[4 * n + 2];
            prefix[1..8].copy_from_slice(&[g[0], p2, p2 + g[2], p4, p4 + g[4], p6, p6 + g[6]]);
        }
    }
    let mut j = prefix[1..W]
        .iter()
        .map(|&p| usize::from(p <= u))
        .sum::<usize>();
    if g[j] <= 0.0 {
        j = (0..W).rev().find(|&c| g[c] > 0.0).unwrap_or(j);
    }
    (j, prefix[j])
}

/// The entry of a block at cumulative weight `u`: the last entry c whose
/// prefix sum P_c (pairwise, three additions deep) is at most `u`, counted
/// without a branch per entry (the prefix sums do not decrease, the weights
/// being non-negative). When that entry weighs 0 (`u` at or past the
/// block's sum, by rounding), the last entry of positive weight takes it.
#[inline]
fn choose(w: &[f64; BLOCK], u: f64) -> usize {
    let p2 = w[0] + w[1];
    let p4 = p2 + (w[2] + w[3]);
    let p6 = p4 + (w[4] + w[5]);
    let prefix = [w[0], p2, p2 + w[2], p4, p4 + w[4], p6, p6 + w[6]];
    let c = prefix.iter().map(|&p| usize::from(p <= u)).sum::<usize>();
    if w[c] > 0.0 {
        return c;
    }
    (0..BLOCK).rev().find(|&c| w[c] > 0.0).unwrap_or(c)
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

    #[test]
    fn finds_items_across_blocks() {
        // 100 items in 13 blocks, weight i % 3 each: item i at the start of
        // its interval and just before its end; zero-weight items never.
        let w: Vec<f64> = (0..100).map(|i| (i % 3) as f64).collect();
        let t = SumTree::from_weights(&w);
        assert_eq!(t.total(), w.iter().sum::<f64>());
        let mut start = 0.0;
        for (i, &x) in w.iter().enumerate() {
            if x > 0.0 {
                assert_eq!(t.find(start), Some(i), "start of item {i}");
                assert_eq!(t.find(start + x - 0.25), Some(i), "end of item {i}");
            }
            start += x;
        }
        assert_eq!(t.find(t.total()), Some(98), "rounding past the total");
    }

    #[test]
    fn picks_in_proportion_to_weight() {
        // A chi-square goodness-of-fit of 200 000 picks over 20 items (three
        // blocks) with uniform u, at significance 1e-6; a tree that lost a
        // block's share or an item's fails it by far.
        use rand::{RngExt, SeedableRng};
        use statrs::distribution::{ChiSquared, ContinuousCDF};
        let w: Vec<f64> = (0..20).map(|i| 1.0 + (i % 4) as f64).collect();
        let t = SumTree::from_weights(&w);
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(3);
        let draws = 200_000;
        let mut hits = vec![0u64; w.len()];
        for _ in 0..draws {
            hits[t.find(rng.random::<f64>() * t.total()).unwrap()] += 1;
        }
        let chi2: f64 = hits
            .iter()
            .zip(&w)
            .map(|(&h, &x)| {
                let e = draws as f64 * x / t.total();
                (h as f64 - e).powi(2) / e
            })
            .sum();
        let p = ChiSquared::new((w.len() - 1) as f64).unwrap().sf(chi2);
        assert!(p > 1e-6, "chi-square {chi2}, p = {p}");
    }

    /// The binary descent that `find` replaced (subtracting the left
    /// sum only when going right, a level at a time).
    fn binary_find(t: &SumTree, mut u: f64) -> Option<usize> {
        (t.total() > 0.0).then(|| {
            let mut n = 1;
            while n < t.leaves {
                let (left, right) = (t.nodes[2 * n], t.nodes[2 * n + 1]);
                if u < left || right <= 0.0 {
                    n *= 2;
                } else {
                    u -= left;
                    n = 2 * n + 1;
                }
            }
            let b = n - t.leaves;
            b * BLOCK + choose(&t.blocks[b].0, u)
        })
    }

    proptest! {
        /// Incremental updates, one by one, in batches, or below the top
        /// with the top closed later, give the same bits as a tree built
        /// from the final leaves (trees smaller and larger than the top).
        #[test]
        fn updates_equal_a_rebuild(
            len in 1usize..1200,
            ops in proptest::collection::vec((0usize..1200, 0.0f64..10.0, any::<bool>(), 0u8..3), 0..200),
        ) {
            let mut t = SumTree::new(len);
            let mut w = vec![0.0; len];
            let mut batch = Vec::new();
            let mut open = false;
            for (i, x, now, how) in ops {
                let i = i % len;
                w[i] = x;
                match how {
                    0 => batch.push((i, x)),
                    1 => {
                        t.close_top();
                        t.set_many(batch.drain(..));
                        t.set(i, x);
                    }
                    _ => {
                        t.set_many(batch.drain(..));
                        t.set_below_top(i, x);
                        open = true;
                    }
                }
                if now {
                    if open {
                        t.close_top();
                        open = false;
                        prop_assert_eq!(t.first_stale_node(), None);
                    }
                    t.set_many(batch.drain(..));
                }
            }
            t.close_top();
            t.set_many(batch.drain(..));
            let fresh = SumTree::from_weights(&w);
            prop_assert_eq!(t.first_stale_node(), None);
            prop_assert_eq!(t.total().to_bits(), fresh.total().to_bits());
            prop_assert_eq!(&t.blocks, &fresh.blocks);
            prop_assert_eq!(&t.nodes, &fresh.nodes);
        }

        /// With weights whose every sum is exact (small integers), the
        /// descent three levels at a time picks what the binary one did,
        /// for every u: zero weights, u on a boundary and u at or past the
        /// total included.
        #[test]
        fn the_three_level_descent_is_the_binary_one(
            w in proptest::collection::vec(0u32..6, 1..3000),
            v in 0.0f64..1.1,
            on_boundary in any::<bool>(),
        ) {
            let w: Vec<f64> = w.into_iter().map(f64::from).collect();
            let t = SumTree::from_weights(&w);
            let u = if on_boundary { (v * t.total()).floor() } else { v * t.total() };
            prop_assert_eq!(t.find(u), binary_find(&t, u));
        }

        /// With any weights the two descents differ at most where u lies
        /// within rounding of the boundary between the items they pick
        /// (they subtract the sums above in another order).
        #[test]
        fn the_three_level_descent_is_the_binary_one_up_to_rounding(
            w in proptest::collection::vec(prop_oneof![Just(0.0), 0.0f64..10.0], 1..3000),
            v in 0.0f64..1.1,
        ) {
            let t = SumTree::from_weights(&w);
            let u = v * t.total();
            let (new, old) = (t.find(u), binary_find(&t, u));
            if new != old {
                let (i, j) = (new.unwrap(), old.unwrap());
                let boundary: f64 = w[..i.max(j)].iter().sum();
                prop_assert!((u - boundary).abs() <= 1e-12 * t.total(),
                    "items {} and {} at u = {}, boundary {}", i, j, u, boundary);
            }
        }

        /// A pick lands on an item of positive weight whose interval (by a
        /// plain running sum) holds u, up to rounding.
        #[test]
        fn picks_the_item_whose_interval_holds_u(
            w in proptest::collection::vec(prop_oneof![Just(0.0), 0.0f64..10.0], 1..300),
            v in 0.0f64..1.0,
        ) {
            let t = SumTree::from_weights(&w);
            let u = v * t.total();
            match t.find(u) {
                None => prop_assert!(w.iter().all(|&x| x == 0.0)),
                Some(i) => {
                    prop_assert!(w[i] > 0.0);
                    let before: f64 = w[..i].iter().sum();
                    let tol = 1e-9 * t.total();
                    prop_assert!(before <= u + tol && u < before + w[i] + tol,
                        "item {} covers [{}, {}), u = {}", i, before, before + w[i], u);
                }
            }
        }
    }
}
