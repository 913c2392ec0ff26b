//! How the `deixis` process takes memory from the kernel.

//!
//! mimalloc asks for transparent huge pages on its arenas. The per-frame
//! pipeline on frames in memory gains from them: on this project's 2-core
//! VMs it ran 4 % faster with them (fewer TLB misses, each a two-level walk
//! under a hypervisor). Other work loses or does not gain: with the
//! kernel's usual `defrag=madvise` a fault on such a region may compact
//! memory first, which stalled single parameter changes of the viewer for
//! 30–100 ms and held playback at ~120 frames/s; rendering to video ran
//! 12 % slower with them and feature extraction no faster (`bench render`,
//! `bench eval`, alternated pairs). So `analyze`, `skin` and the pipeline's
//! benchmarks take what the kernel allows, and every other command keeps
//! to small pages.

/// Turns transparent huge pages off for this process from now on (Linux;
/// elsewhere a no-op): later faults map small pages, and pages already
/// mapped stay as they are. Returns whether the kernel took it.
pub fn use_small_pages() -> bool {
    #[cfg(target_os = "linux")]
    {
        // SAFETY: PR_SET_THP_DISABLE takes one integer argument (1) and
        // three unused zeros, touches no memory of ours and only sets a flag
        // of the process's address space, which later page faults read.
        unsafe { libc::prctl(libc::PR_SET_THP_DISABLE, 1, 0, 0, 0) == 0 }
    }
    #[cfg(not(target_os = "linux"))]
    {
        false
    }
}

/// Lets this process take transparent huge pages again, as the kernel
/// allows them (a parent's [`use_small_pages`] is inherited). Returns
/// whether the kernel took it.
pub fn allow_huge_pages() -> bool {
    #[cfg(target_os = "linux")]
    {
        // SAFETY: as in use_small_pages, with 0 to clear the flag.
        unsafe { libc::prctl(libc::PR_SET_THP_DISABLE, 0, 0, 0, 0) == 0 }
    }
    #[cfg(not(target_os = "linux"))]
    {
        false
    }
}

/// Whether transparent huge pages are off for this process.
pub fn small_pages_only() -> bool {
    #[cfg(target_os = "linux")]
    {
        // SAFETY: PR_GET_THP_DISABLE takes no argument beyond four zeros
        // and only reads the process's flag.
        unsafe { libc::prctl(libc::PR_GET_THP_DISABLE, 0, 0, 0, 0) == 1 }
    }
    #[cfg(not(target_os = "linux"))]
    {
        false
    }
}

#[cfg(test)]
mod tests {
    #[cfg(target_os = "linux")]
    #[test]
    fn the_process_keeps_to_small_pages() {
        assert!(super::use_small_pages());
        assert!(super::small_pages_only());
    }
}
