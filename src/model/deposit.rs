//! Initial placement of the cells (docs/model.md M2).
//!
//! `uniform`: n0 distinct sites uniformly at random (a partial Fisher-Yates
//! shuffle, O(L^2) memory, O(n0) draws). `non-touching`: sequential random
//! placement that rejects sites touching an already placed cell; it draws
//! from the shrinking list of still-allowed sites, so it never loops, and it
//! fails with [`DepositError::NoRoom`] when the allowed sites run out.

use super::lattice::{Lattice, NO_SITE};
use super::params::Deposition;
use rand::{Rng, RngExt};
use rustc_hash::FxHashMap;

/// Why a deposition could not be completed.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum DepositError {
    /// Non-touching placement ran out of allowed sites.
    #[error(
        "deposition = \"non-touching\" cannot place n0 = {n0} cells on an L = {l} lattice: \
         no free non-touching site was left after {placed} cells (lower n0 or use \"uniform\")"
    )]
    NoRoom {
        /// Cells requested.
        n0: usize,
        /// Lattice side.
        l: usize,
        /// Cells placed before running out.
        placed: usize,
    },
}

/// Sites of the n0 deposited cells; cell i sits at the i-th site returned.
pub fn deposit<R: Rng + ?Sized>(
    lattice: &Lattice,
    n0: usize,
    mode: Deposition,
    rng: &mut R,
) -> Result<Vec<u32>, DepositError> {
    let sites = lattice.sites();
    match mode {
        Deposition::Uniform => {
            // The first n0 steps of a Fisher-Yates shuffle of 0..sites, with
            // the permutation kept sparse: `moved[j]` is the entry at
            // position j where it differs from j. Memory O(n0), not O(L^2);
            // the same draws and sites as a shuffle of the full array.
            // At most n0 entries: one per step, each removed when its
            // position is reached.
            let mut moved: FxHashMap<u32, u32> = FxHashMap::default();
            moved.reserve(n0);
            let mut placed = Vec::with_capacity(n0);
            for i in 0..n0 as u32 {
                let j = rng.random_range(i as usize..sites) as u32;
                let at_j = moved.get(&j).copied().unwrap_or(j);
                let at_i = moved.remove(&i).unwrap_or(i);
                if j != i {
                    moved.insert(j, at_i);
                }
                placed.push(at_j);
            }
            Ok(placed)
        }
        Deposition::NonTouching => {
            let mut pool: Vec<u32> = (0..sites as u32).collect();
            // pos[s]: index of s in pool[..live], or NO_SITE once excluded.
            let mut pos: Vec<u32> = (0..sites as u32).collect();
            let mut live = sites;
            let mut placed = Vec::with_capacity(n0);
            let exclude = |s: u32, pool: &mut Vec<u32>, pos: &mut Vec<u32>, live: &mut usize| {
                let i = pos[s as usize];
                if i == NO_SITE {
                    return;
                }
                *live -= 1;
                let last = pool[*live];
                pool.swap(i as usize, *live);
                pos[last as usize] = i;
                pos[s as usize] = NO_SITE;
            };
            while placed.len() < n0 {
                if live == 0 {
                    return Err(DepositError::NoRoom {
                        n0,
                        l: lattice.side(),
                        placed: placed.len(),
                    });
                }
                let s = pool[rng.random_range(0..live)];
                placed.push(s);
                exclude(s, &mut pool, &mut pos, &mut live);
                for nb in lattice.moore_row(s) {
                    if nb != NO_SITE {
                        exclude(nb, &mut pool, &mut pos, &mut live);
                    }
                }
            }
            Ok(placed)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::params::Boundary;
    use rand::SeedableRng;
    use rand_xoshiro::Xoshiro256PlusPlus;

    #[test]
    fn uniform_sites_are_distinct() {
        let lat = Lattice::new(10, Boundary::Periodic);
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
        let mut s = deposit(&lat, 100, Deposition::Uniform, &mut rng).unwrap();
        s.sort();
        s.dedup();
        assert_eq!(s.len(), 100, "the full lattice is a valid deposition");
    }

    #[test]
    fn non_touching_never_touches_and_fails_clearly() {
        let lat = Lattice::new(20, Boundary::Walls);
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
        let s = deposit(&lat, 40, Deposition::NonTouching, &mut rng).unwrap();
        for (i, &a) in s.iter().enumerate() {
            for &b in &s[i + 1..] {
                assert!(!lat.touching(a, b));
            }
        }
        // At most ceil(20/2)^2 = 100 cells fit without touching.
        let e = deposit(&lat, 101, Deposition::NonTouching, &mut rng).unwrap_err();
        assert!(e.to_string().contains("n0 = 101"), "{e}");
    }
}
