//! Per-site arrays on transparent huge pages where the system offers them.
//!
//! The per-site arrays (the cell at each site, the energy field's counts)
//! are read at random places, a few per event. With 4 KiB pages a lattice of
//! L = 4000 spans tens of thousands of pages, far more than the processor's
//! address-translation cache holds, so most such reads also walk the page
//! tables. Linux can back an allocation with 2 MiB pages when asked
//! (`madvise(MADV_HUGEPAGE)`, needed where transparent huge pages are in
//! `madvise` mode, the default of many distributions). The request is a
//! hint: where it is refused, or on other systems, the array is the same,
//! only slower to read. Contents never depend on it.

/// A vector of `len` copies of `value`, its memory marked for huge pages
/// before it is first written (marking afterwards would leave it on small
/// pages until the kernel's background merging gets to it).
pub fn filled<T: Clone>(len: usize, value: T) -> Vec<T> {
    let mut v = Vec::with_capacity(len);
    advise_huge(&v);
    v.resize(len, value);
    v
}

/// Below this size an array stays on ordinary pages.
const HUGE: usize = 2 << 20;

#[cfg(target_os = "linux")]
fn advise_huge<T>(v: &Vec<T>) {
    let bytes = v.capacity() * std::mem::size_of::<T>();
    if bytes < 2 * HUGE {
        return;
    }
    // The whole huge pages inside the allocation.
    let start = (v.as_ptr() as usize).next_multiple_of(HUGE);
    let end = (v.as_ptr() as usize + bytes) / HUGE * HUGE;
    if end > start {
        // SAFETY: [start, end) lies inside the vector's own allocation, and
        // MADV_HUGEPAGE only changes how the kernel backs those pages, not
        // their contents or validity. An error (no THP support) is ignored.
        unsafe {
            libc::madvise(start as *mut libc::c_void, end - start, libc::MADV_HUGEPAGE);
        }
    }
}

#[cfg(not(target_os = "linux"))]
fn advise_huge<T>(_: &Vec<T>) {}

#[cfg(test)]
mod tests {
    #[test]
    fn filled_is_a_plain_vector() {
        for len in [0, 5, 3 << 20] {
            let v = super::filled(len, 7u32);
            assert_eq!(v.len(), len);
            assert!(v.iter().all(|&x| x == 7));
        }
    }
}
