//! The process's allocator, set for training. candle makes every
//! intermediate tensor a new allocation, megabytes each for the image
//! policy, and glibc by default returns such blocks to the kernel when
//! they are freed, so the next step's tensors fault their pages in again:
//! a third of an image step's time went to the kernel. Kept instead, the
//! freed memory serves the next step's tensors of the same sizes.

/// Largest block glibc will take from its heaps instead of mapping it
/// alone (its ceiling on 64-bit).
#[cfg(all(target_os = "linux", target_env = "gnu"))]
const HEAP_BLOCK_LIMIT: libc::c_int = 32 << 20;

/// Memory a heap grows by beyond each request, so growth is rare.
#[cfg(all(target_os = "linux", target_env = "gnu"))]
const HEAP_GROWTH: libc::c_int = 256 << 20;

/// Keeps freed memory in the process for reuse: blocks up to 32 MiB come
/// from the heaps, heaps grow 256 MiB at a time and are never trimmed.
/// Call it once, before any threads start. A no-op where the C library
/// is not glibc.
pub fn keep_freed_memory() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: mallopt only changes glibc's allocator parameters; it is
    // called before the training threads exist.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, HEAP_BLOCK_LIMIT);
        libc::mallopt(libc::M_TRIM_THRESHOLD, libc::c_int::MAX);
        libc::mallopt(libc::M_TOP_PAD, HEAP_GROWTH);
    }
}
