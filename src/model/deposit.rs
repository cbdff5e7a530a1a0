//! Initial placement of the cells (docs/model.md M2).
//!
//! `uniform`: n0 distinct sites uniformly at random (a partial Fisher-Yates
//! shuffle: O(n0) draws, O(n0) words and one bit per site of memory).
//! `non-touching`: sequential random placement that rejects sites touching
//! an already placed cell; it draws from the shrinking list of still-allowed
//! sites, so it never loops, and it fails with [`DepositError::NoRoom`] when
//! the allowed sites run out.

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
        Deposition::Uniform => Ok(partial_shuffle(sites, n0, rng)),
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

/// The first `n0` entries of a Fisher-Yates shuffle of `0..sites` (step i
/// swaps position i with a uniform j in `i..sites`), with the same draws and
/// result as a shuffle of the whole array, in two words per cell and one
/// bit per site of memory.
///
/// The draws do not depend on the permutation, so they are made first.
/// Positions below `n0` live in a dense array. A position j >= n0 is never
/// reached by a step, so it holds j when a step first draws it, and its
/// entry is read again only if a later step draws j too: only the few
/// positions drawn twice or more (about n0^2 / 2 sites of them) are
/// remembered, in a small map. (A map of every displaced entry, as before,
/// cost a fifth of an L = 8000 set-up in hashing and cache misses.)
fn partial_shuffle<R: Rng + ?Sized>(sites: usize, n0: usize, rng: &mut R) -> Vec<u32> {
    assert!(n0 <= sites && sites <= u32::MAX as usize + 1);
    let mut placed: Vec<u32> = (0..n0).map(|i| rng.random_range(i..sites) as u32).collect();
    let mut drawn = vec![0u64; sites.div_ceil(64)];
    let mut again: FxHashMap<u32, u32> = FxHashMap::default();
    for &j in &placed {
        if (j as usize) < n0 {
            continue;
        }
        let (word, bit) = (j as usize / 64, 1u64 << (j % 64));
        if drawn[word] & bit != 0 {
            again.insert(j, j);
        }
        drawn[word] |= bit;
    }
    drop(drawn);
    let mut low: Vec<u32> = (0..n0 as u32).collect();
    for i in 0..n0 {
        let j = placed[i] as usize;
        let at_i = low[i];
        placed[i] = if j < n0 {
            std::mem::replace(&mut low[j], at_i)
        } else {
            match again.get_mut(&(j as u32)) {
                Some(entry) => std::mem::replace(entry, at_i),
                None => j as u32,
            }
        };
    }
    placed
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::params::Boundary;
    use rand::SeedableRng;
    use rand_xoshiro::Xoshiro256PlusPlus;

    /// The sparse shuffle against a shuffle of the whole array with the same
    /// draws: sizes from one cell to the full lattice, with many positions
    /// drawn two and three times.
    #[test]
    fn partial_shuffle_is_the_head_of_a_full_shuffle() {
        for (sites, n0, seed) in [
            (1, 1, 1),
            (10, 1, 2),
            (10, 10, 3),
            (100, 37, 4),
            (100, 99, 5),
            (1000, 900, 6),
            (4096, 64, 7),
            (65, 64, 8),
        ] {
            let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
            let fast = partial_shuffle(sites, n0, &mut rng);
            let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
            let mut full: Vec<u32> = (0..sites as u32).collect();
            for i in 0..n0 {
                let j = rng.random_range(i..sites);
                full.swap(i, j);
            }
            assert_eq!(fast, full[..n0], "sites {sites}, n0 {n0}");
        }
    }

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
