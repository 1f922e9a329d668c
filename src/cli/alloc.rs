//! The command's allocator: the system's, with large blocks backed by 2 MB pages.
//!
//! A scene of 10^6 spheres and more is mostly a few large blocks, each written once soon after
//! it is allocated: the spheres, the tree builder's boxes, the tree, the packet layout (10^7
//! spheres: 100-400 MB each, 1.3 GB in all). In 4 KB pages that is a page fault for every 4 KB
//! (400,000 at 10^7), which the kernel spends more time on than the tree builder spends on its
//! binning. So blocks from [`HUGE_FROM`] up are marked for transparent huge pages
//! (`madvise(MADV_HUGEPAGE)`): one fault for 2 MB. The kernel honours the advice where huge
//! pages are enabled, "always" or "madvise" in /sys/kernel/mm/transparent_hugepage/enabled (the
//! usual defaults), and ignores it elsewhere. Smaller blocks are left as they are: a fresh huge
//! page is cleared whole, 2 MB where a small block might have touched a few 4 KB pages.
//! Measured in docs/performance.md ("Frames at scale").

use std::alloc::{GlobalAlloc, Layout, System};
use std::ops::Range;

/// The smallest block given huge pages: 8 of them.
const HUGE_FROM: usize = 16 << 20;
const HUGE_PAGE: usize = 2 << 20;

pub struct HugePages;

// SAFETY: every block comes from `System` and goes back to it with the layout it came with;
// `advise` only gives the kernel advice about whole pages inside a block just allocated.
unsafe impl GlobalAlloc for HugePages {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        // SAFETY: the caller's contract, passed on.
        let block = unsafe { System.alloc(layout) };
        advise(block, layout.size());
        block
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        // SAFETY: the caller's contract, passed on. A large zeroed block is fresh memory that
        // the system allocator does not write, so the advice comes before its pages exist.
        let block = unsafe { System.alloc_zeroed(layout) };
        advise(block, layout.size());
        block
    }

    unsafe fn dealloc(&self, block: *mut u8, layout: Layout) {
        // SAFETY: the caller's contract, passed on.
        unsafe { System.dealloc(block, layout) }
    }

    unsafe fn realloc(&self, block: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        // SAFETY: the caller's contract, passed on.
        let block = unsafe { System.realloc(block, layout, new_size) };
        advise(block, new_size);
        block
    }
}

/// Asks for huge pages for a block of `size` bytes at `block`, if it is large.
fn advise(block: *mut u8, size: usize) {
    if block.is_null() || size < HUGE_FROM {
        return;
    }
    let pages = huge_pages_within(block as usize, size);
    // SAFETY: the range lies inside the block, which this process owns, and starts on a page
    // boundary; the advice changes no contents. A kernel without huge pages answers EINVAL,
    // which leaves the block as it was.
    unsafe {
        libc::madvise(
            pages.start as *mut libc::c_void,
            pages.len(),
            libc::MADV_HUGEPAGE,
        );
    }
}

/// The whole huge pages inside the `size` bytes from `start`: the block's first and last
/// partial pages are left out, so the advice reaches no neighbour's memory.
fn huge_pages_within(start: usize, size: usize) -> Range<usize> {
    let first = start.next_multiple_of(HUGE_PAGE);
    let end = (start + size) / HUGE_PAGE * HUGE_PAGE;
    first..end.max(first)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn advice_covers_only_whole_huge_pages_inside_the_block() {
        const MB: usize = 1 << 20;
        // Aligned at both ends: the whole block.
        assert_eq!(huge_pages_within(4 * MB, 16 * MB), 4 * MB..20 * MB);
        // Unaligned: the partial pages at either end are left out.
        assert_eq!(huge_pages_within(4 * MB + 16, 16 * MB), 6 * MB..20 * MB);
        assert_eq!(huge_pages_within(3 * MB, 16 * MB + 2 * MB), 4 * MB..20 * MB);
        // No whole page inside: nothing.
        assert!(huge_pages_within(MB, 2 * MB).is_empty());
        assert!(huge_pages_within(MB + 1, MB).is_empty());
    }

    /// A large block allocated through this allocator carries the kernel's huge-page advice
    /// (`hg` among the flags of its mapping in /proc/self/smaps), where the kernel has huge pages.
    #[test]
    fn a_large_block_is_advised_to_use_huge_pages() {
        if !std::path::Path::new("/sys/kernel/mm/transparent_hugepage/enabled").exists() {
            return;
        }
        let block = vec![0u8; 2 * HUGE_FROM];
        let address = block.as_ptr() as usize + HUGE_FROM;
        let smaps = std::fs::read_to_string("/proc/self/smaps").expect("/proc/self/smaps");
        let mut mapping_holds_block = false;
        let mut flags = None;
        for line in smaps.lines() {
            let range = line.split_whitespace().next().and_then(|first| {
                let (low, high) = first.split_once('-')?;
                let low = usize::from_str_radix(low, 16).ok()?;
                let high = usize::from_str_radix(high, 16).ok()?;
                Some(low..high)
            });
            if let Some(range) = range {
                mapping_holds_block = range.contains(&address);
            } else if mapping_holds_block {
                if let Some(rest) = line.strip_prefix("VmFlags:") {
                    flags = Some(
                        rest.split_whitespace()
                            .map(str::to_owned)
                            .collect::<Vec<_>>(),
                    );
                }
            }
        }
        let flags = flags.expect("the block's mapping in /proc/self/smaps");
        assert!(flags.iter().any(|flag| flag == "hg"), "flags {flags:?}");
        drop(block);
    }
}
