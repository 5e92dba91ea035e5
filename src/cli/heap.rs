//! Start-up memory for the short speech commands (`cues`, `align`): the heap grown in one
//! step and backed by transparent huge pages.
//!
//! Loading the acoustic model and building the recognition graph write about 10 MB of fresh
//! memory. Page by page, that is about 3,000 page faults: 11 of the 27 ms of CPU that `cues`
//! takes on 0.1 s of audio. Where the kernel gives huge pages on request
//! (`/sys/kernel/mm/transparent_hugepage/enabled` at `madvise` or `always`), the same memory
//! takes a few faults of 2 MB each. Elsewhere this changes nothing but where glibc puts large
//! blocks.

/// Bytes the heap grows by at once, and the smallest block glibc maps on its own rather than
/// taking from the heap.
#[cfg(all(target_os = "linux", target_env = "gnu"))]
const HEAP_STEP: usize = 32 << 20;

/// The huge page size of x86-64 and arm64 with 4 KB pages.
#[cfg(all(target_os = "linux", target_env = "gnu"))]
const HUGE_PAGE: usize = 2 << 20;

/// Grows the heap by [`HEAP_STEP`] at once and asks the kernel to back it with huge pages.
/// Meant for short commands: the heap keeps up to twice [`HEAP_STEP`] of freed memory
/// rather than returning it.
#[cfg(all(target_os = "linux", target_env = "gnu"))]
pub fn reserve_huge_pages() {
    // SAFETY: mallopt, malloc, free, sbrk(0) and madvise(MADV_HUGEPAGE) tune the allocator
    // and the kernel's paging of memory this process owns; nothing is read or written
    // through the pointers, and the advice covers only the heap between its old and new end.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, HEAP_STEP as i32);
        libc::mallopt(libc::M_TOP_PAD, HEAP_STEP as i32);
        libc::mallopt(libc::M_TRIM_THRESHOLD, (2 * HEAP_STEP) as i32);
        // One block, freed at once, grows the heap (kept: the optimiser would drop the pair).
        let before = libc::sbrk(0) as usize;
        let block = std::hint::black_box(libc::malloc(HEAP_STEP / 2));
        let after = libc::sbrk(0) as usize;
        libc::free(block);
        let start = (before + HUGE_PAGE - 1) & !(HUGE_PAGE - 1);
        if after > start + HUGE_PAGE {
            libc::madvise(
                start as *mut libc::c_void,
                after - start,
                libc::MADV_HUGEPAGE,
            );
        }
    }
}

/// Elsewhere the allocator's defaults stand.
#[cfg(not(all(target_os = "linux", target_env = "gnu")))]
pub fn reserve_huge_pages() {}
