//! Data-parallel loops over particles and springs whose results do not depend
//! on the number of threads: every index is computed by the same code from
//! the same inputs, and nothing is summed across indices.

use rayon::prelude::*;
use std::marker::PhantomData;
use std::ops::Range;
use std::sync::atomic::{AtomicUsize, Ordering};

/// Loops shorter than this run on the calling thread.
const MIN_PARALLEL_LEN: usize = 2048;
/// Smallest piece of a loop handed to one thread.
const MIN_PIECE: usize = 512;

/// Calls `f` on pieces of `0..n` that together cover it once, in parallel on
/// the current rayon pool when the loop is long enough to pay for it. The
/// caller loops over each piece, so the loop body inlines.
#[inline]
pub fn for_each_range(n: usize, f: impl Fn(Range<usize>) + Sync + Send) {
    if n < MIN_PARALLEL_LEN || rayon::current_num_threads() == 1 {
        f(0..n);
    } else {
        (0..n.div_ceil(MIN_PIECE))
            .into_par_iter()
            .for_each(|piece| {
                f(piece * MIN_PIECE..((piece + 1) * MIN_PIECE).min(n));
            });
    }
}

/// A mutable slice that parallel tasks write at distinct indices.
pub struct Disjoint<'a, T> {
    ptr: *mut T,
    len: usize,
    _borrow: PhantomData<&'a mut [T]>,
}

// SAFETY: `Disjoint` only hands out `&mut T` through the unsafe `get`, whose
// contract forbids two live references to one element.
unsafe impl<T: Send> Send for Disjoint<'_, T> {}
unsafe impl<T: Send> Sync for Disjoint<'_, T> {}

impl<'a, T> Disjoint<'a, T> {
    /// Borrows `slice` for disjoint writes.
    pub fn new(slice: &'a mut [T]) -> Self {
        Self {
            ptr: slice.as_mut_ptr(),
            len: slice.len(),
            _borrow: PhantomData,
        }
    }

    /// The element at `i`.
    ///
    /// # Safety
    /// No other reference to element `i` may be alive while the result is.
    #[allow(clippy::mut_from_ref)]
    #[inline]
    pub unsafe fn get(&self, i: usize) -> &mut T {
        assert!(i < self.len, "index {i} out of bounds {}", self.len);
        // SAFETY: in bounds, and the caller guarantees exclusive access to `i`.
        unsafe { &mut *self.ptr.add(i) }
    }

    /// Elements `range`, as one slice.
    ///
    /// # Safety
    /// No other reference into that range may be alive while the result is.
    #[allow(clippy::mut_from_ref)]
    #[inline]
    pub unsafe fn slice(&self, range: Range<usize>) -> &mut [T] {
        assert!(
            range.start <= range.end && range.end <= self.len,
            "{range:?} out of bounds {}",
            self.len
        );
        // SAFETY: in bounds, and the caller guarantees exclusive access to the range.
        unsafe { std::slice::from_raw_parts_mut(self.ptr.add(range.start), range.len()) }
    }
}

/// Runs `f(piece)` for every group `g` of `groups` in order, where the
/// pieces of group `g` cover `ranges(g)` once and are spread over the pool's
/// threads; every thread finishes group `g` before any starts group `g + 1`.
/// One broadcast and a spinning barrier per group: far cheaper than one rayon
/// job per group when groups are small.
pub fn for_each_group(
    groups: usize,
    ranges: impl Fn(usize) -> Range<usize> + Sync,
    f: impl Fn(Range<usize>) + Sync,
) {
    let threads = rayon::current_num_threads();
    if threads == 1 {
        (0..groups).for_each(|g| f(ranges(g)));
        return;
    }
    let barrier = SpinBarrier::new(threads);
    rayon::broadcast(|ctx| {
        let t = ctx.index();
        for g in 0..groups {
            let range = ranges(g);
            let per = range.len().div_ceil(threads);
            let start = (range.start + t * per).min(range.end);
            f(start..(start + per).min(range.end));
            barrier.wait();
        }
    });
}

/// A barrier for a fixed number of threads that spins (yielding now and
/// then) instead of sleeping: waits here last microseconds.
struct SpinBarrier {
    threads: usize,
    arrived: AtomicUsize,
    generation: AtomicUsize,
}

impl SpinBarrier {
    fn new(threads: usize) -> Self {
        Self {
            threads,
            arrived: AtomicUsize::new(0),
            generation: AtomicUsize::new(0),
        }
    }

    fn wait(&self) {
        let generation = self.generation.load(Ordering::Acquire);
        if self.arrived.fetch_add(1, Ordering::AcqRel) + 1 == self.threads {
            self.arrived.store(0, Ordering::Relaxed);
            self.generation.fetch_add(1, Ordering::Release);
        } else {
            let mut spins = 0u32;
            while self.generation.load(Ordering::Acquire) == generation {
                spins += 1;
                if spins.is_multiple_of(1024) {
                    std::thread::yield_now();
                } else {
                    std::hint::spin_loop();
                }
            }
        }
    }
}
