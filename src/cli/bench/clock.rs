//! The clocks benchmarks read: wall time, the process's CPU time and the calling thread's.

use std::time::Instant;

/// CPU seconds of this process so far, all threads, user + system (`getrusage(RUSAGE_SELF)`).
pub(super) fn cpu_s() -> Option<f64> {
    // SAFETY: `usage` is a valid rusage for getrusage to fill; RUSAGE_SELF is a constant the C library knows.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    let rc = unsafe { libc::getrusage(libc::RUSAGE_SELF, &mut usage) };
    let seconds = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
    (rc == 0).then(|| seconds(usage.ru_utime) + seconds(usage.ru_stime))
}

/// CPU seconds of this process's finished children so far, user + system (`getrusage(RUSAGE_CHILDREN)`):
/// what a command the benchmark ran and waited for cost, all its threads.
pub(super) fn children_cpu_s() -> Option<f64> {
    // SAFETY: as in `cpu_s`, with the constant RUSAGE_CHILDREN.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    let rc = unsafe { libc::getrusage(libc::RUSAGE_CHILDREN, &mut usage) };
    let seconds = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
    (rc == 0).then(|| seconds(usage.ru_utime) + seconds(usage.ru_stime))
}

/// CPU seconds of the calling thread so far (`CLOCK_THREAD_CPUTIME_ID`): what a one-thread step costs, which
/// the machine's load does not stretch as it stretches the wall clock.
pub(super) fn thread_cpu_s() -> Option<f64> {
    let mut t = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: `t` is a valid timespec for clock_gettime to fill; the clock id is a constant the C library knows.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut t) };
    (rc == 0).then_some(t.tv_sec as f64 + t.tv_nsec as f64 * 1e-9)
}

/// Runs `f`, returning its value with wall and CPU seconds.
pub(super) fn timed<T>(f: impl FnOnce() -> anyhow::Result<T>) -> anyhow::Result<(T, f64, Option<f64>)> {
    let (start, cpu) = (Instant::now(), cpu_s());
    let value = f()?;
    let cpu = cpu.zip(cpu_s()).map(|(a, b)| b - a);
    Ok((value, start.elapsed().as_secs_f64(), cpu))
}
