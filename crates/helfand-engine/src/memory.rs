//! Allocation of the engine's large arrays.
//!
//! Events are processed in time order, which hops at random through space, so at N ≳ 10⁵ the
//! per-disk and per-cell arrays are read at random addresses and most loads miss the TLB as well
//! as the caches: with 4 KiB pages a 10⁶-disk state (133 MB) spans ~33 000 pages, and every page
//! walk is itself a chain of loads. 2 MiB pages cover it with 67 entries. Linux gives them to a
//! region only when asked (transparent huge pages in `madvise` mode, the common default), so
//! every large array is allocated, advised, and only then filled (the advice only helps before the
//! first touch: filled pages are collapsed late, if ever). Measured in BENCHMARKS.md (issue 12).
//!
//! Only a hint: where it is refused (another OS, THP disabled, an old kernel), the arrays are the
//! same, on small pages. Nothing here changes what the engine computes.

/// Arrays smaller than this gain nothing: a 2 MiB page only backs a 2 MiB-aligned stretch that
/// lies wholly inside the array, and small states fit the caches anyway.
const HUGE_PAGE_MIN_BYTES: usize = 4 << 20;

/// A vector of `len` copies of `value`, on huge pages where the system grants them.
pub(crate) fn filled<T: Clone>(len: usize, value: T) -> Vec<T> {
    let mut v = with_capacity(len);
    v.resize(len, value);
    v
}

/// An empty vector with room for `capacity` elements, advised onto huge pages before anything is
/// written to it.
pub(crate) fn with_capacity<T>(capacity: usize) -> Vec<T> {
    let v: Vec<T> = Vec::with_capacity(capacity);
    // a zero-sized type has no allocation (its capacity reads usize::MAX): nothing to advise
    if std::mem::size_of::<T>() > 0 {
        advise_huge_pages(v.as_ptr().cast::<u8>(), capacity * std::mem::size_of::<T>());
    }
    v
}

/// A vector with the same elements as `items`, on huge pages where granted.
pub(crate) fn collect<T, I: ExactSizeIterator<Item = T>>(items: I) -> Vec<T> {
    let mut v = with_capacity(items.len());
    v.extend(items);
    v
}

#[cfg(target_os = "linux")]
fn advise_huge_pages(start: *const u8, bytes: usize) {
    if bytes < HUGE_PAGE_MIN_BYTES {
        return;
    }
    // madvise wants a page-aligned start; only whole small pages inside the allocation are
    // named, so no neighbouring allocation is advised
    const SMALL_PAGE: usize = 4096;
    let begin = (start as usize).div_ceil(SMALL_PAGE) * SMALL_PAGE;
    let end = (start as usize + bytes) / SMALL_PAGE * SMALL_PAGE;
    if end <= begin {
        return;
    }
    // SAFETY: [begin, end) lies inside one live allocation owned by the caller's vector;
    // MADV_HUGEPAGE only changes how the kernel backs those pages, never their contents, and a
    // refusal (EINVAL where THP is off) is harmless, so the result is ignored.
    unsafe {
        libc::madvise(begin as *mut libc::c_void, end - begin, libc::MADV_HUGEPAGE);
    }
}

#[cfg(not(target_os = "linux"))]
fn advise_huge_pages(_start: *const u8, _bytes: usize) {}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn large_and_small_vectors_hold_what_was_asked() {
        // above and below the threshold: the advice never changes the contents
        for len in [0, 3, (HUGE_PAGE_MIN_BYTES / 8) + 5] {
            let v = filled(len, 7u64);
            assert_eq!(v.len(), len);
            assert!(v.iter().all(|&x| x == 7));
            let w: Vec<u32> = collect((0..len as u32).map(|k| k * 3));
            assert_eq!(w.len(), len);
            assert!(w.iter().enumerate().all(|(k, &x)| x == 3 * k as u32));
        }
    }
}
