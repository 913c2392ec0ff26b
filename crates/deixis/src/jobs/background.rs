//! Work that fills idle cores: on a thread the kernel gives way to others.

/// Runs `f` on a thread of its own at the lowest normal priority, its
/// parallel loops on that thread too, so that on two cores it takes little
/// from the frame on screen: the timeline scan's frame in flight when a
/// parameter changes no longer shares the cores evenly with that change.
/// When no thread can be made, `f` runs here.
pub fn at_low_priority<R: Send>(name: &str, f: impl FnOnce() -> R + Send) -> R {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).thread_name({
        let name = name.to_string();
        move |_| name.clone()
    });
    match pool.start_handler(|_| lower_this_thread()).build() {
        Ok(pool) => pool.install(f),
        Err(_) => f(),
    }
}

/// Lowers the calling thread's priority to nice 19, the least a normal
/// thread has: it gets about 1.5 % of a core that another thread wants.
/// (Linux's idle class would be stricter, but a scan competing with a
/// training job or a busy desktop would then hardly move at all.) Only on
/// Linux, where the nice value is a thread's: elsewhere `setpriority`
/// would lower the whole process, the viewer with it.
fn lower_this_thread() {
    #[cfg(target_os = "linux")]
    // SAFETY: setpriority only reads its three integer arguments; on Linux
    // PRIO_PROCESS with id 0 sets the nice value of the calling thread.
    unsafe {
        libc::setpriority(libc::PRIO_PROCESS, 0, 19);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rayon::prelude::*;

    #[test]
    fn runs_on_one_low_priority_thread_parallel_loops_included() {
        let names: Vec<Option<String>> = at_low_priority("deixis-test-low", || {
            (0..64).into_par_iter().map(|_| std::thread::current().name().map(String::from)).collect()
        });
        assert!(names.iter().all(|n| n.as_deref() == Some("deixis-test-low")), "{names:?}");
        #[cfg(target_os = "linux")]
        // SAFETY: getpriority only reads its two integer arguments.
        assert_eq!(at_low_priority("deixis-test-low", || unsafe { libc::getpriority(libc::PRIO_PROCESS, 0) }), 19);
    }
}
