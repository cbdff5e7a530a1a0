//! Large arrays on transparent huge pages where the system offers them.
//!
//! The per-site arrays (the cell at each site, the energy field's counts)
//! and, on a large lattice, the per-cell and per-cluster arrays (sites,
//! clusters, member lists, weights, selection slots) are read at random
//! places, a few per event. With 4 KiB pages a lattice of L = 4000 spans
//! tens of thousands of pages, far more than the processor's
//! address-translation cache holds, so most such reads also walk the page
//! tables (on a virtual machine, two levels of them). Linux can back an
//! allocation with 2 MiB pages when asked (`madvise(MADV_HUGEPAGE)`, needed
//! where transparent huge pages are in `madvise` mode, the default of many
//! distributions). The request is a hint: where it is refused, or on other
//! systems, the memory is the same, only slower to read. Contents never
//! depend on it.
//!
//! Two ways in:
//! - [`filled`] marks the memory of one vector (the per-site arrays), for
//!   any program that uses the library;
//! - [`HugePageAlloc`], the `cellagg` program's global allocator, maps every
//!   block of 2 MiB or more from the kernel itself, starting on a 2 MiB
//!   boundary and marked before its first use, so that each whole 2 MiB of
//!   it can be one huge page. A block of 3 MB (a per-cell array at
//!   n0 = 800 000) placed by `malloc` holds a whole aligned 2 MiB page only
//!   when it happens to start within 1 MB of a boundary. Nothing is
//!   rounded up: the last part of a block that does not fill a huge page
//!   stays on small pages, so a block commits no memory it does not touch
//!   (the peak resident set stays what it was: see the README's
//!   benchmarks). A block that grows moves its pages to a fresh aligned
//!   range (`mremap`), as `malloc` does, without a copy.
//!
//! Huge pages shorten a read that misses the caches; [`prefetch`] and
//! [`prefetch_box`] start such reads early, for an engine that knows a few
//! events ahead where it will read (`engine::kmc::ahead`).

use std::alloc::{GlobalAlloc, Layout, System};

/// A vector of `len` copies of `value`, its memory marked for huge pages
/// before it is first written (marking afterwards would leave it on small
/// pages until the kernel's background merging gets to it).
pub fn filled<T: Clone>(len: usize, value: T) -> Vec<T> {
    let mut v = Vec::with_capacity(len);
    advise_huge(&v);
    v.resize(len, value);
    v
}

/// A huge page (2 MiB): the alignment of [`HugePageAlloc`]'s blocks and
/// the size from which it maps them; a vector of [`filled`] smaller than
/// two of them stays on ordinary pages.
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
        advise(start as *mut u8, end - start);
    }
}

#[cfg(not(target_os = "linux"))]
fn advise_huge<T>(_: &Vec<T>) {}

/// The system allocator, except for blocks of 2 MiB or more on Linux:
/// those are anonymous mappings of their own, aligned to 2 MiB and marked
/// for huge pages (see the module docs). Small blocks, the
/// great majority, are `malloc`'s as before.
#[derive(Clone, Copy, Debug, Default)]
pub struct HugePageAlloc;

/// Whether a block of `layout` is mapped by [`HugePageAlloc`] itself.
#[inline]
fn mapped(layout: Layout) -> bool {
    cfg!(target_os = "linux") && layout.size() >= HUGE && layout.align() <= HUGE
}

// SAFETY: every block is either the system allocator's (and goes back to
// it with the same layout) or a mapping of at least `size` bytes aligned to
// HUGE >= align, unmapped exactly once with the same layout; `mapped`
// decides which from the layout alone, so `alloc` and `dealloc` of one
// block agree.
unsafe impl GlobalAlloc for HugePageAlloc {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if mapped(layout) {
            map(layout.size())
        } else {
            // SAFETY: the caller's contract, passed on.
            unsafe { System.alloc(layout) }
        }
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        if mapped(layout) {
            // A fresh anonymous mapping reads as zeros.
            map(layout.size())
        } else {
            // SAFETY: the caller's contract, passed on.
            unsafe { System.alloc_zeroed(layout) }
        }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        if mapped(layout) {
            // SAFETY: `ptr` came from `map(layout.size())` (same layout).
            unsafe { unmap(ptr, layout.size()) }
        } else {
            // SAFETY: the caller's contract, passed on.
            unsafe { System.dealloc(ptr, layout) }
        }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        // SAFETY (both layouts): the caller guarantees that `new_size`,
        // rounded up to the alignment, does not overflow.
        let new_layout = unsafe { Layout::from_size_align_unchecked(new_size, layout.align()) };
        match (mapped(layout), mapped(new_layout)) {
            // SAFETY: the caller's contract, passed on.
            (false, false) => return unsafe { System.realloc(ptr, layout, new_size) },
            // SAFETY: `ptr` came from `map(layout.size())`.
            (true, true) => return unsafe { remap(ptr, layout.size(), new_size) },
            _ => {}
        }
        // Across the threshold: a fresh block, and a copy.
        // SAFETY: `new_layout` has a non-zero size (the caller's contract).
        let new = unsafe { self.alloc(new_layout) };
        if !new.is_null() {
            // SAFETY: both blocks hold at least the smaller size and are
            // distinct; the old one is freed with its own layout.
            unsafe {
                std::ptr::copy_nonoverlapping(ptr, new, layout.size().min(new_size));
                self.dealloc(ptr, layout);
            }
        }
        new
    }
}

/// The system's page size (4 KiB on x86-64).
#[cfg(target_os = "linux")]
fn page_size() -> usize {
    // SAFETY: sysconf has no preconditions.
    let page = unsafe { libc::sysconf(libc::_SC_PAGESIZE) };
    usize::try_from(page).unwrap_or(4096).max(1)
}

/// A fresh mapping of `size` bytes (rounded up to whole pages) starting on
/// a [`HUGE`] boundary, marked for huge pages; null when the system has no
/// memory for it.
#[cfg(target_os = "linux")]
fn map(size: usize) -> *mut u8 {
    let len = size.next_multiple_of(page_size());
    let start = aligned_range(len, libc::PROT_READ | libc::PROT_WRITE);
    if !start.is_null() {
        advise(start, len);
    }
    start
}

/// Pages `[0, len)` from a fresh anonymous mapping with protection `prot`,
/// starting on a [`HUGE`] boundary (mapped `HUGE` bytes larger, then
/// trimmed at both ends); null when the system has no room for it.
#[cfg(target_os = "linux")]
fn aligned_range(len: usize, prot: libc::c_int) -> *mut u8 {
    let Some(padded) = len.checked_add(HUGE) else {
        return std::ptr::null_mut();
    };
    // SAFETY: an anonymous private mapping at an address of the kernel's
    // choosing touches no existing memory.
    let raw = unsafe {
        libc::mmap(
            std::ptr::null_mut(),
            padded,
            prot,
            libc::MAP_PRIVATE | libc::MAP_ANONYMOUS,
            -1,
            0,
        )
    };
    if raw == libc::MAP_FAILED {
        return std::ptr::null_mut();
    }
    let raw = raw as usize;
    let start = raw.next_multiple_of(HUGE);
    let head = start - raw;
    let tail = padded - head - len;
    // SAFETY: the head [raw, start) and the tail [start + len, raw + padded)
    // are page-aligned parts of the mapping just made, outside the range
    // returned.
    unsafe {
        if head > 0 {
            libc::munmap(raw as *mut libc::c_void, head);
        }
        if tail > 0 {
            libc::munmap((start + len) as *mut libc::c_void, tail);
        }
    }
    start as *mut u8
}

/// Marks `[start, start + len)`, page-aligned memory inside one allocation
/// of ours (a block of [`map`], or the interior of a vector), for huge
/// pages: it changes how the kernel backs them, not their contents or
/// validity (an error, no THP support, is ignored).
#[cfg(target_os = "linux")]
fn advise(start: *mut u8, len: usize) {
    // SAFETY: a hint about pages of our own allocation.
    unsafe {
        libc::madvise(start.cast(), len, libc::MADV_HUGEPAGE);
    }
}

/// A block of [`map`]`(old)` resized to `new` bytes without copying: shrunk
/// in place, or grown by moving its pages (`mremap`) to a fresh range that
/// starts on a [`HUGE`] boundary, so that it stays aligned and no second
/// copy of it is resident meanwhile. Null, with the block untouched, when
/// the system has no room.
///
/// # Safety
/// `ptr` is a block of [`map`]`(old)`, not yet given back.
#[cfg(target_os = "linux")]
unsafe fn remap(ptr: *mut u8, old: usize, new: usize) -> *mut u8 {
    let page = page_size();
    let (old_len, new_len) = (old.next_multiple_of(page), new.next_multiple_of(page));
    if new_len <= old_len {
        if new_len < old_len {
            // SAFETY: the block's own pages past its new end.
            unsafe {
                libc::munmap(ptr.add(new_len).cast(), old_len - new_len);
            }
        }
        return ptr;
    }
    // An inaccessible reservation, replaced by the moved pages.
    let dst = aligned_range(new_len, libc::PROT_NONE);
    if dst.is_null() {
        return dst;
    }
    // SAFETY: `ptr` holds `old_len` mapped bytes (the contract) and `dst`
    // the reservation of `new_len` just made, which MREMAP_FIXED replaces;
    // on failure the old mapping is left as it was.
    let moved = unsafe {
        libc::mremap(
            ptr.cast(),
            old_len,
            new_len,
            libc::MREMAP_MAYMOVE | libc::MREMAP_FIXED,
            dst.cast::<libc::c_void>(),
        )
    };
    if moved == libc::MAP_FAILED {
        // SAFETY: the reservation, still ours.
        unsafe {
            libc::munmap(dst.cast(), new_len);
        }
        return std::ptr::null_mut();
    }
    advise(dst, new_len);
    dst
}

/// Gives back a block of `size` bytes made by [`map`].
///
/// # Safety
/// `ptr` is a block of [`map`]`(size)`, not yet given back.
#[cfg(target_os = "linux")]
unsafe fn unmap(ptr: *mut u8, size: usize) {
    let len = size.next_multiple_of(page_size());
    // SAFETY: exactly the pages `map` kept for this block.
    unsafe {
        libc::munmap(ptr.cast(), len);
    }
}

#[cfg(not(target_os = "linux"))]
fn map(_: usize) -> *mut u8 {
    unreachable!("blocks are mapped on Linux only")
}

#[cfg(not(target_os = "linux"))]
unsafe fn unmap(_: *mut u8, _: usize) {
    unreachable!("blocks are mapped on Linux only")
}

#[cfg(not(target_os = "linux"))]
unsafe fn remap(_: *mut u8, _: usize, _: usize) -> *mut u8 {
    unreachable!("blocks are mapped on Linux only")
}

/// Asks the processor to bring the cache line of `p` in (a hint: any
/// address, valid or not, is harmless).
#[inline(always)]
pub fn prefetch<T>(p: *const T) {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: a prefetch reads nothing and cannot fault.
    unsafe {
        core::arch::x86_64::_mm_prefetch(p.cast::<i8>(), core::arch::x86_64::_MM_HINT_T0)
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = p;
}

/// Prefetches the entries of `v`, a lattice of side `side` in row order,
/// within `margin` of the box of columns `x0..=x1` and rows `y0..=y1`
/// (unwrapped coordinates; entries past the edges are not wrapped, and
/// positions outside `v` are skipped: a hint). Each cache line once per
/// row.
#[inline]
pub fn prefetch_box<T>(v: &[T], side: usize, [x0, x1, y0, y1]: [i32; 4], margin: i32) {
    const LINE: usize = 64;
    let (l, n) = (side as i64, v.len() as i64);
    if n == 0 {
        return;
    }
    for y in y0 - margin..=y1 + margin {
        let row = i64::from(y) * l;
        let a = (row + i64::from(x0 - margin)).clamp(0, n - 1);
        let b = (row + i64::from(x1 + margin)).clamp(0, n - 1);
        let first = v.as_ptr().wrapping_add(a as usize) as usize;
        let last = v.as_ptr().wrapping_add(b as usize) as usize;
        let mut line = first & !(LINE - 1);
        while line <= last {
            prefetch(line as *const u8);
            line += LINE;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A prefetch hint is safe at any coordinates: boxes past every edge,
    /// margins wider than the lattice, an empty array (nothing to check
    /// but that none of them panics).
    #[test]
    fn prefetch_hints_are_safe_anywhere() {
        let v = vec![0u16; 25];
        for (x0, x1, y0, y1) in [
            (0, 0, 0, 0),
            (-9, -7, 2, 3),
            (4, 30, -40, 60),
            (i16::MIN.into(), 0, 0, i16::MAX.into()),
        ] {
            prefetch_box(&v, 5, [x0, x1, y0, y1], 4);
            prefetch_box(&v, 5, [x0, x1, y0, y1], 9);
        }
        prefetch_box::<u32>(&[], 5, [0, 4, 0, 4], 1);
        prefetch(std::ptr::null::<u8>());
    }

    #[test]
    fn filled_is_a_plain_vector() {
        for len in [0, 5, 3 << 20] {
            let v = super::filled(len, 7u32);
            assert_eq!(v.len(), len);
            assert!(v.iter().all(|&x| x == 7));
        }
    }

    /// Blocks of every kind through the allocator: small and mapped, zeroed
    /// or not, grown and shrunk across the threshold; contents survive every
    /// move, mapped blocks start on a huge-page boundary, zeroed ones read
    /// as zeros.
    #[test]
    fn the_allocator_keeps_contents_across_sizes() {
        let a = HugePageAlloc;
        let sizes = [
            64,
            HUGE - 8,
            HUGE,
            HUGE + 12_345,
            3 * HUGE + 1,
            5 * HUGE / 2,
            100,
        ];
        for align in [8, 64, 4096] {
            for zeroed in [false, true] {
                let layout = Layout::from_size_align(sizes[0], align).unwrap();
                // SAFETY: a non-zero size; the block is used within it.
                let mut p = unsafe {
                    if zeroed {
                        a.alloc_zeroed(layout)
                    } else {
                        a.alloc(layout)
                    }
                };
                assert!(!p.is_null());
                let mut layout = layout;
                // SAFETY: writes and reads inside the block of `layout`.
                unsafe { std::ptr::write_bytes(p, 0xA5, layout.size()) };
                for &size in &sizes[1..] {
                    let keep = layout.size().min(size);
                    // SAFETY: `p` is a live block of `layout`; `size` > 0.
                    p = unsafe { a.realloc(p, layout, size) };
                    assert!(!p.is_null());
                    layout = Layout::from_size_align(size, align).unwrap();
                    // SAFETY: `keep` bytes of the new block are the old ones.
                    let kept = unsafe { std::slice::from_raw_parts(p, keep) };
                    assert!(kept.iter().all(|&b| b == 0xA5), "size {size}");
                    if mapped(layout) {
                        assert_eq!(p as usize % HUGE, 0, "size {size}");
                    }
                    assert_eq!(p as usize % align, 0);
                    // SAFETY: inside the block.
                    unsafe { std::ptr::write_bytes(p, 0xA5, size) };
                }
                // SAFETY: the live block, with its layout.
                unsafe { a.dealloc(p, layout) };
            }
        }
        for size in [HUGE, 5 * HUGE / 2] {
            let layout = Layout::from_size_align(size, 8).unwrap();
            // SAFETY: a non-zero size; read within it, then given back.
            unsafe {
                let p = a.alloc_zeroed(layout);
                assert!(!p.is_null());
                assert!(std::slice::from_raw_parts(p, size).iter().all(|&b| b == 0));
                a.dealloc(p, layout);
            }
        }
    }
}
