//! A global allocator that counts the allocations made by one thread while it asks to be
//! counted, for the tests that prove a per-step path allocates nothing.
//!
//! Only the calling thread counts because the test harness's own threads allocate at any
//! time: libtest's main thread clones the test's description and queues its timeout right
//! after it starts the test thread, and on a loaded machine that work lands inside the
//! measured steps (4 allocations seen in `pipeline_alloc` at load 9). A test binary installs
//! it and measures like this:
//!
//! ```
//! use shared_intent_testkit::alloc_count::{allocations_in, ThreadCounting};
//!
//! #[global_allocator]
//! static GLOBAL: ThreadCounting = ThreadCounting;
//!
//! let mut buffer = Vec::<u64>::with_capacity(64);
//! let ((), n) = allocations_in(|| buffer.extend(0..64));
//! assert_eq!(n, 0, "filling reserved capacity allocates nothing");
//! let (_, n) = allocations_in(|| std::hint::black_box(vec![0u8; 16]));
//! assert_eq!(n, 1);
//! ```

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

thread_local! {
    // Const-initialised and without a destructor, so reading it never allocates.
    static COUNT: Cell<Option<usize>> = const { Cell::new(None) };
}

/// The system allocator, counting `alloc`, `alloc_zeroed` and `realloc` on a thread inside
/// [`allocations_in`].
pub struct ThreadCounting;

fn count_one() {
    // `try_with`: allocations during thread teardown, after the slot is gone, are not ours.
    let _ = COUNT.try_with(|c| {
        if let Some(n) = c.get() {
            c.set(Some(n + 1));
        }
    });
}

// SAFETY: every call is forwarded unchanged to `System`; counting touches only a
// thread-local cell and never allocates.
unsafe impl GlobalAlloc for ThreadCounting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count_one();
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        count_one();
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count_one();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

/// Runs `f` on this thread and returns its result with the number of allocations it made
/// (0 unless the binary's global allocator is [`ThreadCounting`]). Not reentrant: a nested
/// call's count is not added to the outer one.
pub fn allocations_in<T>(f: impl FnOnce() -> T) -> (T, usize) {
    COUNT.with(|c| c.set(Some(0)));
    let out = f();
    let n = COUNT.with(|c| c.replace(None)).unwrap_or(0);
    (out, n)
}
