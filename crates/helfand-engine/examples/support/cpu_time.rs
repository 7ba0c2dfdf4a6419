//! The CPU clock the engine's timing examples read (shared by `#[path]`: examples cannot import
//! one another, and the library crate has no business exporting a clock).

/// CPU time of this thread, so other load on the machine counts less (Linux).
#[cfg(target_os = "linux")]
pub fn thread_cpu_seconds() -> f64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: a valid clock id and a pointer to a live timespec
    unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    ts.tv_sec as f64 + 1e-9 * ts.tv_nsec as f64
}

/// Wall time since the first call where there is no thread clock.
#[cfg(not(target_os = "linux"))]
pub fn thread_cpu_seconds() -> f64 {
    static START: std::sync::OnceLock<std::time::Instant> = std::sync::OnceLock::new();
    START
        .get_or_init(std::time::Instant::now)
        .elapsed()
        .as_secs_f64()
}
