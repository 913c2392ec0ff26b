//! Work that only fills idle cores: on a thread the kernel schedules last.

/// Runs `f` on a thread of its own at the lowest scheduling priority, and its parallel loops on that thread too, so that on two
/// cores it takes no time from the frame on screen: the timeline scan's
/// frame in flight when a parameter changes no longer halves that change's
/// pipeline and present step. When no thread can be made, `f` runs here.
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

/// Lowers the calling thread's priority as far as it goes: Linux's idle
/// class (it runs only when a core would otherwise idle, and any other
/// thread that wakes takes the core at once), else nice 19.
fn lower_this_thread() {
    #[cfg(target_os = "linux")]
    {
        let param = libc::sched_param { sched_priority: 0 };
        // SAFETY: `param` is a valid sched_param that outlives the call; pid
        // 0 is the calling thread, and SCHED_IDLE takes priority 0.
        if unsafe { libc::sched_setscheduler(0, libc::SCHED_IDLE, &param) } == 0 {
            return;
        }
    }
    #[cfg(unix)]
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
        // SAFETY: sched_getscheduler only reads its integer argument (0: this thread).
        assert_eq!(at_low_priority("deixis-test-low", || unsafe { libc::sched_getscheduler(0) }), libc::SCHED_IDLE);
    }
}
