//! Where burn runs. The one place that picks a backend: burn's pure-Rust CPU backend (Flex,
//! single-threaded, deterministic) by default. A GPU backend is a cargo feature and a line here
//! away.

use burn::tensor::Device;

/// The device training runs on, with autodiff.
pub fn training_device() -> Device {
    inference_device().autodiff()
}

/// The device without autodiff.
pub fn inference_device() -> Device {
    reuse_freed_tensor_memory();
    Device::flex()
}

/// Lets glibc's allocator keep the memory of freed tensors for the next ones (process-wide, set
/// once, the first time a device is asked for).
///
/// Flex allocates fresh buffers for its ops (a convolution's im2col tiles run to megabytes). By
/// default glibc serves each buffer above its mmap threshold (128 KiB at first) with its own
/// `mmap`, which the kernel zeroes page by page and `free` unmaps again; and it trims the heap
/// whenever 128 KiB lie free at its top. Measured on the S2S baseline's two-view fit (its unit
/// test): 101 s, 21 of them in the kernel; with these two settings 64 s and 0.2 s, the same
/// numbers. The price: up to `TRIM` of freed memory stays with the process. Other platforms
/// keep their allocator's defaults.
fn reuse_freed_tensor_memory() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    {
        /// Buffers up to this size come from the heap (32 MiB: the most glibc accepts).
        const MMAP_THRESHOLD: libc::c_int = 32 << 20;
        /// Free memory at the heap's top beyond this goes back to the system.
        const TRIM: libc::c_int = 256 << 20;
        static ONCE: std::sync::Once = std::sync::Once::new();
        ONCE.call_once(|| {
            // SAFETY: mallopt only sets two of glibc's allocator parameters (under its own lock;
            // safe beside other threads' allocations); both values are within glibc's ranges.
            // A refusal (return 0) leaves the defaults, which are correct, only slower.
            unsafe {
                libc::mallopt(libc::M_MMAP_THRESHOLD, MMAP_THRESHOLD);
                libc::mallopt(libc::M_TRIM_THRESHOLD, TRIM);
            }
        });
    }
}
