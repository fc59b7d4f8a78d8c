//! Handing freed heap memory back to the operating system after bulk work.

/// Returns the free pages of every heap arena to the operating system (glibc's `malloc_trim`).
/// glibc keeps memory freed below live allocations, so a registry load, whose rows are freed
/// between the entries they became, otherwise stays resident at its peak. Elsewhere a no-op.
pub(super) fn release_free_memory() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    {
        unsafe extern "C" {
            fn malloc_trim(pad: usize) -> std::ffi::c_int;
        }
        // SAFETY: `malloc_trim` only releases memory the allocator holds free; it takes no
        // pointers and is safe to call from any thread at any time.
        unsafe {
            malloc_trim(0);
        }
    }
}
