//! Process-wide settings for tensor work, made once at the start of
//! `train`, `policy loss`, `policy serve` and `experiment` (which serves
//! its checkpoints in process), before any thread exists.
//!
//! - **candle's threads.** candle runs large element-wise operations on
//!   a pool of its own, sized once from `CANDLE_NUM_THREADS` (else every
//!   physical core), whatever rayon pool the caller installs, and its
//!   threads spin while they wait for each other. Beside other busy
//!   processes a waiting thread spins away the time slice the working
//!   one needs: keypoints runs on `--threads 1` beside a two-worker
//!   `generate` made 31-47 steps/s with candle's default pool and
//!   168-254 with one thread, the same weights. A child process inherits
//!   the setting; one that does tensor work (`experiment`'s `train`
//!   stages) makes its own.
//! - **The allocator.** candle makes every intermediate tensor a new
//!   allocation, megabytes each for the image policy, and glibc by
//!   default returns such blocks to the kernel when they are freed, so
//!   the next step's tensors fault their pages in again: a third of an
//!   image step's time went to the kernel. Kept instead, the freed memory
//!   serves the next step's tensors of the same sizes.

/// Largest block glibc will take from its heaps instead of mapping it
/// alone (its ceiling on 64-bit).
#[cfg(all(target_os = "linux", target_env = "gnu"))]
const HEAP_BLOCK_LIMIT: libc::c_int = 32 << 20;

/// Memory a heap grows by beyond each request, so growth is rare.
#[cfg(all(target_os = "linux", target_env = "gnu"))]
const HEAP_GROWTH: libc::c_int = 256 << 20;

/// Gives candle's tensor operations `threads` threads in all and keeps
/// freed memory for reuse. Call it once, first thing, while the process
/// has one thread.
pub fn prepare_for_tensors(threads: usize) {
    // SAFETY: no other thread exists yet to read the environment.
    unsafe { std::env::set_var("CANDLE_NUM_THREADS", threads.max(1).to_string()) };
    keep_freed_memory();
}

/// Keeps freed memory in the process: blocks up to 32 MiB come from the
/// heaps, heaps grow 256 MiB at a time and are never trimmed. A no-op
/// where the C library is not glibc.
fn keep_freed_memory() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: mallopt only changes glibc's allocator parameters.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, HEAP_BLOCK_LIMIT);
        libc::mallopt(libc::M_TRIM_THRESHOLD, libc::c_int::MAX);
        libc::mallopt(libc::M_TOP_PAD, HEAP_GROWTH);
    }
}
