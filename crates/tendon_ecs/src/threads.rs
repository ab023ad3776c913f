//! Worker threads for Tendon's parallel work (rayon pools).
//!
//! Each worker is pinned to its own core of the process's allowed set when there are no
//! more workers than cores. Why: Linux wakes a sleeping worker on the core of the thread
//! that woke it, so a parallel job of a millisecond or two (one tick's skinning or
//! sampling) can run both of two workers on one core while the other idles; the load
//! balancer moves one only after the job is over. Pinned workers cannot share a core.
//! `TENDON_PIN_THREADS=0` in the environment turns pinning off.

/// The builder of a pool of `threads` workers (at least one), pinned one per core when
/// `threads` is at most the number of cores this process may run on (see the module).
pub fn worker_pool_builder(threads: usize) -> rayon::ThreadPoolBuilder {
    worker_pool_builder_pinned(threads, pinning_wanted())
}

/// [`worker_pool_builder`] with pinning chosen by the caller (benchmarks compare both).
pub fn worker_pool_builder_pinned(threads: usize, pin: bool) -> rayon::ThreadPoolBuilder {
    let threads = threads.max(1);
    let builder = rayon::ThreadPoolBuilder::new().num_threads(threads);
    match allowed_cores() {
        Some(cores) if pin && threads <= cores.len() => {
            builder.start_handler(move |i| pin_current_thread(cores[i]))
        }
        _ => builder,
    }
}

/// A pool of `threads` workers from [`worker_pool_builder`].
pub fn worker_pool(threads: usize) -> Result<rayon::ThreadPool, rayon::ThreadPoolBuildError> {
    worker_pool_builder(threads).build()
}

/// Makes rayon's global pool (what every `par_iter` outside a pool uses) `threads`
/// workers from [`worker_pool_builder`]. Fails if the global pool already started.
pub fn init_global_pool(threads: usize) -> Result<(), rayon::ThreadPoolBuildError> {
    worker_pool_builder(threads).build_global()
}

/// How many cores this process may run on (its affinity mask), at least one.
pub fn available_cores() -> usize {
    allowed_cores().map_or_else(
        || std::thread::available_parallelism().map_or(1, |n| n.get()),
        |c| c.len().max(1),
    )
}

/// This process's CPU time so far, seconds (user + system, every thread; NaN where it
/// cannot be read). Over a span of wall time it tells how many cores were kept busy.
#[cfg(target_os = "linux")]
pub fn process_cpu_seconds() -> f64 {
    let mut usage = std::mem::MaybeUninit::<libc::rusage>::zeroed();
    // SAFETY: getrusage writes a whole `rusage` into the pointer it is given.
    let usage = unsafe {
        if libc::getrusage(libc::RUSAGE_SELF, usage.as_mut_ptr()) != 0 {
            return f64::NAN;
        }
        usage.assume_init()
    };
    let secs = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
    secs(usage.ru_utime) + secs(usage.ru_stime)
}

/// This process's CPU time so far: not read on this system (NaN).
#[cfg(not(target_os = "linux"))]
pub fn process_cpu_seconds() -> f64 {
    f64::NAN
}

fn pinning_wanted() -> bool {
    std::env::var_os("TENDON_PIN_THREADS").is_none_or(|v| v != "0")
}

#[cfg(target_os = "linux")]
fn allowed_cores() -> Option<Vec<usize>> {
    // SAFETY: `cpu_set_t` is plain bits; sched_getaffinity writes at most its size.
    unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        if libc::sched_getaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &mut set) != 0 {
            return None;
        }
        let cores: Vec<usize> = (0..libc::CPU_SETSIZE as usize)
            .filter(|&c| libc::CPU_ISSET(c, &set))
            .collect();
        (!cores.is_empty()).then_some(cores)
    }
}

#[cfg(not(target_os = "linux"))]
fn allowed_cores() -> Option<Vec<usize>> {
    None
}

#[cfg(target_os = "linux")]
fn pin_current_thread(core: usize) {
    // SAFETY: as above; a failure leaves the thread unpinned, which is only slower.
    unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        libc::CPU_SET(core, &mut set);
        libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set);
    }
}

#[cfg(not(target_os = "linux"))]
fn pin_current_thread(_core: usize) {}
