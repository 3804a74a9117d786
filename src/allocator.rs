//! The process's memory allocator, tuned for tensor work.
//!
//! A training step allocates and frees the same few large buffers (activations,
//! attention scores of several MB each) over and over. glibc's malloc serves each
//! buffer over 128 KB–32 MB with its own `mmap` and returns it with `munmap`, so every
//! step faults its pages in again: a fifth of a `base` step on burn-flex was the kernel
//! zeroing and mapping pages. Keeping such buffers in the heap instead makes the step
//! about a fifth faster (figures in book/src/training.md).

/// Serve buffers up to 32 MB (glibc's largest setting) from the heap and keep up to
/// 1 GB of freed memory there for reuse rather than handing it back to the kernel.
/// A no-op where the C library is not glibc.
pub fn tune_for_tensors() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    {
        const MB: libc::c_int = 1 << 20;
        // SAFETY: mallopt only sets malloc's parameters; it reports failure by its
        // return value (0), which leaves the defaults in place, and that is harmless.
        unsafe {
            libc::mallopt(libc::M_MMAP_THRESHOLD, 32 * MB);
            libc::mallopt(libc::M_TRIM_THRESHOLD, 1024 * MB);
            libc::mallopt(libc::M_TOP_PAD, 64 * MB);
        }
    }
}
