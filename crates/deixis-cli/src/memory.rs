//! How the `deixis` process takes memory from the kernel.

/// Turns transparent huge pages off for this process (Linux; elsewhere a
/// no-op). mimalloc asks for them on its arenas; with the kernel's usual
/// `defrag=madvise` a fault on such a region may compact memory first, and
/// on this project's 2-core machines that stalled single parameter changes
/// for 30–100 ms and held playback at ~120 frames/s (`deixis bench viewer`:
/// with small pages, at most 5–9 ms and 180–220 frames/s). The pipeline's
/// own speed did not change. Returns whether the kernel took it.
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

/// Keeps the calling thread on the CPU it runs on (Linux; elsewhere a
/// no-op). The one-core pipeline figure is one core, as `taskset -c N`
/// gives it: left free, the pool's one thread moved between this machine's
/// two cores and lost its caches (1.12 against 1.05 ms pinned). Returns
/// whether the kernel took it.
pub fn pin_to_current_cpu() -> bool {
    #[cfg(target_os = "linux")]
    {
        // SAFETY: sched_getcpu takes no argument and returns the calling
        // thread's CPU, or −1 on failure.
        let cpu = unsafe { libc::sched_getcpu() };
        let Some(cpu) = usize::try_from(cpu).ok().filter(|&c| c < libc::CPU_SETSIZE as usize) else { return false };
        // SAFETY: a zeroed cpu_set_t is a valid empty set; CPU_SET sets bit
        // `cpu` (< CPU_SETSIZE, checked above) inside it; the call reads
        // size_of::<cpu_set_t>() bytes of the set and changes only the
        // calling thread's (pid 0) affinity.
        unsafe {
            let mut set: libc::cpu_set_t = std::mem::zeroed();
            libc::CPU_SET(cpu, &mut set);
            libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set) == 0
        }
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

    #[cfg(target_os = "linux")]
    #[test]
    fn a_pinned_thread_stays_on_its_cpu() {
        let on = std::thread::spawn(|| {
            assert!(super::pin_to_current_cpu());
            // SAFETY: as in pin_to_current_cpu.
            let cpu = unsafe { libc::sched_getcpu() };
            (0..200).all(|_| {
                std::thread::yield_now();
                // SAFETY: as above.
                unsafe { libc::sched_getcpu() == cpu }
            })
        });
        assert!(on.join().expect("the thread ran"), "the thread moved");
    }
}
