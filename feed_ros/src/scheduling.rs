//! `cpu_affinity` and `thread_priority` (feed_params::scheduling): applied to every thread of the
//! process, the runtime's workers and the DDS threads alike, since the loop's latency is the
//! sum of hand-overs between all of them. Threads started later inherit both. And the deadline
//! clock of a real-time loop ([`sleep_until`]), shared by the plant and the benchmark that
//! measures what the machine alone allows.

/// What was applied, for the start-up log.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Applied {
    pub threads: usize,
    pub cpu: Option<usize>,
    pub fifo_priority: Option<i32>,
    /// Why the priority could not be applied (typically EPERM without CAP_SYS_NICE).
    pub priority_refused: Option<String>,
}

fn thread_ids() -> std::io::Result<Vec<libc::pid_t>> {
    let mut tids = Vec::new();
    for entry in std::fs::read_dir("/proc/self/task")? {
        if let Some(tid) = entry?.file_name().to_str().and_then(|s| s.parse().ok()) {
            tids.push(tid);
        }
    }
    Ok(tids)
}

/// Pins every thread of this process to `cpu` (None: leaves affinity alone) and gives each
/// SCHED_FIFO at `fifo_priority` (None: leaves the policy alone). A CPU this process may not run
/// on is an error (nothing changed); a refused priority is reported in [`Applied`] and the node
/// runs on under its present policy.
pub fn apply(cpu: Option<usize>, fifo_priority: Option<i32>) -> Result<Applied, String> {
    let tids = thread_ids().map_err(|e| format!("cannot list the threads of this process: {e}"))?;
    if let Some(cpu) = cpu {
        if cpu >= libc::CPU_SETSIZE as usize {
            return Err(format!("cpu_affinity {cpu} is beyond the {} CPUs Linux can address", libc::CPU_SETSIZE));
        }
        // SAFETY: cpu_set_t is plain data; CPU_ZERO/CPU_SET write within it (cpu < CPU_SETSIZE).
        let mut set: libc::cpu_set_t = unsafe { std::mem::zeroed() };
        unsafe {
            libc::CPU_ZERO(&mut set);
            libc::CPU_SET(cpu, &mut set);
        }
        let allowed = allowed_cpus();
        if !allowed.contains(&cpu) {
            return Err(format!("cpu_affinity {cpu} is not a CPU this process may run on (allowed: {allowed:?})"));
        }
        for &tid in &tids {
            // SAFETY: `set` is a valid cpu_set_t of the size passed.
            if unsafe { libc::sched_setaffinity(tid, std::mem::size_of::<libc::cpu_set_t>(), &set) } != 0 {
                let e = std::io::Error::last_os_error();
                // A thread that ended meanwhile is no error.
                if e.raw_os_error() != Some(libc::ESRCH) {
                    return Err(format!("cpu_affinity {cpu}: sched_setaffinity failed: {e}"));
                }
            }
        }
    }
    let mut priority_refused = None;
    if let Some(priority) = fifo_priority {
        for &tid in &tids {
            match set_fifo(tid, priority) {
                Err(e) if e.raw_os_error() != Some(libc::ESRCH) => {
                    priority_refused = Some(e.to_string());
                    break;
                }
                _ => {}
            }
        }
    }
    Ok(Applied { threads: tids.len(), cpu, fifo_priority: fifo_priority.filter(|_| priority_refused.is_none()), priority_refused })
}

/// Puts the calling thread under SCHED_FIFO at `priority`.
pub fn set_current_thread_fifo(priority: i32) -> Result<(), String> {
    set_fifo(0, priority).map_err(|e| e.to_string())
}

/// SCHED_FIFO at `priority` for thread `tid` (0: the calling thread).
fn set_fifo(tid: libc::pid_t, priority: i32) -> std::io::Result<()> {
    let param = libc::sched_param { sched_priority: priority };
    // SAFETY: `param` is a valid sched_param.
    if unsafe { libc::sched_setscheduler(tid, libc::SCHED_FIFO, &param) } != 0 {
        return Err(std::io::Error::last_os_error());
    }
    Ok(())
}

/// The CPUs this process may run on now.
pub fn allowed_cpus() -> Vec<usize> {
    // SAFETY: sched_getaffinity fills the zeroed set of the size passed.
    let mut set: libc::cpu_set_t = unsafe { std::mem::zeroed() };
    if unsafe { libc::sched_getaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &mut set) } != 0 {
        return Vec::new();
    }
    (0..libc::CPU_SETSIZE as usize).filter(|&c| unsafe { libc::CPU_ISSET(c, &set) }).collect()
}

/// CLOCK_MONOTONIC in nanoseconds.
// time_t and c_long are 32 bits on some targets: the conversions are not useless there.
#[allow(clippy::useless_conversion)]
pub fn monotonic_ns() -> i64 {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: ts is a valid timespec to write into; CLOCK_MONOTONIC always exists on Linux.
    unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    i64::from(ts.tv_sec) * 1_000_000_000 + i64::from(ts.tv_nsec)
}

/// Sleeps until monotonic time `deadline_ns` (absolute, immune to drift), retrying on signals.
/// With `spin_ns > 0` it sleeps until `spin_ns` before the deadline and busy-waits the rest.
/// Returns the wake-up time.
pub fn sleep_until(deadline_ns: i64, spin_ns: i64) -> i64 {
    let sleep_to = deadline_ns - spin_ns;
    let ts = libc::timespec {
        tv_sec: sleep_to.div_euclid(1_000_000_000) as libc::time_t,
        tv_nsec: sleep_to.rem_euclid(1_000_000_000) as libc::c_long,
    };
    loop {
        // SAFETY: ts is a valid timespec; a null remainder is allowed with TIMER_ABSTIME.
        let r = unsafe { libc::clock_nanosleep(libc::CLOCK_MONOTONIC, libc::TIMER_ABSTIME, &ts, std::ptr::null_mut()) };
        if r != libc::EINTR {
            break;
        }
    }
    let mut now = monotonic_ns();
    while now < deadline_ns {
        std::hint::spin_loop();
        now = monotonic_ns();
    }
    now
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_cpu_the_process_may_not_use_is_refused_and_nothing_changes() {
        let before = allowed_cpus();
        let err = apply(Some(1023), None).unwrap_err();
        assert!(err.contains("cpu_affinity 1023"), "{err}");
        assert_eq!(allowed_cpus(), before);
    }

    #[test]
    fn nothing_asked_changes_nothing() {
        let before = allowed_cpus();
        let applied = apply(None, None).unwrap();
        assert!(applied.threads >= 1);
        assert_eq!(allowed_cpus(), before);
    }

    #[test]
    fn absolute_sleep_does_not_wake_early() {
        let start = monotonic_ns();
        for k in 1..=5 {
            let deadline = start + k * 2_000_000;
            let woke = sleep_until(deadline, if k % 2 == 0 { 200_000 } else { 0 });
            assert!(woke >= deadline);
        }
    }
}
