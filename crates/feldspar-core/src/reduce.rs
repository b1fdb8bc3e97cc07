//! Deterministic parallel reductions.
//!
//! Floating-point sums depend on their order. rayon's `sum` splits work adaptively, so its result
//! can change with the number of threads. Here work is cut into chunks of a fixed length
//! ([`CHUNK`]); each chunk is reduced sequentially and the chunk results are added in chunk order.
//! The result is then the same for 1 or N threads.

use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::{Duration, Instant};

/// Fixed chunk length for all parallel loops of the engine.
pub const CHUNK: usize = 2048;

/// Number of chunks of length [`CHUNK`] covering `n` items.
#[inline]
pub fn n_chunks(n: usize) -> usize {
    n.div_ceil(CHUNK)
}

/// Sum `f(i)` over `0..n`, deterministically for any thread count.
pub fn det_sum<F>(n: usize, f: F) -> f64
where
    F: Fn(usize) -> f64 + Sync,
{
    let partial: Vec<f64> = (0..n_chunks(n))
        .into_par_iter()
        .map(|c| {
            let mut s = 0.0;
            for i in c * CHUNK..((c + 1) * CHUNK).min(n) {
                s += f(i);
            }
            s
        })
        .collect();
    partial.iter().sum()
}

/// Run `f` on a thread of rayon's pool (directly when already on one), with the pool's other
/// threads kept awake for the duration.
///
/// A step has several parallel passes. Called from outside the pool, each pass hands its work
/// to the pool and waits for it: two context switches per pass, about a third of the time of a
/// 3,500-disk specimen on this project's 2-core machine. Inside the pool the passes are split
/// and joined by work stealing. Wrap stepping loops in it ([`crate::Engine::cycle`] does).
///
/// Between two passes the other workers find no work and, after a short spin, go to sleep;
/// waking them for the next pass costs tens of microseconds on a virtual machine, as much as a
/// whole pass of a small specimen. So each other worker first takes a *keep-awake* task that
/// runs whatever work the pool offers (`rayon::yield_now`) until `f` returns, or until it has
/// found nothing to do for [`KEEP_AWAKE_IDLE`] and [`KEEP_AWAKE_IDLE_POLLS`] polls (so that
/// callers on several threads, whose tasks may nest, always make progress). `f` waits up to that
/// long for the tasks to start on their own workers, so that the thread running `f` does not pick
/// one up itself. Scheduling only: results do not change.
pub fn on_pool<R: Send>(f: impl FnOnce() -> R + Send) -> R {
    if rayon::current_thread_index().is_some() {
        return f();
    }
    let others = rayon::current_num_threads().saturating_sub(1);
    let started = AtomicUsize::new(0);
    let done = AtomicBool::new(false);
    rayon::scope(|s| {
        for _ in 0..others {
            s.spawn(|_| {
                started.fetch_add(1, Ordering::AcqRel);
                let mut idle_since: Option<Instant> = None;
                let mut idle_polls = 0u32;
                while !done.load(Ordering::Acquire) {
                    if rayon::yield_now() == Some(rayon::Yield::Executed) {
                        idle_since = None;
                        idle_polls = 0;
                    } else {
                        let t = *idle_since.get_or_insert_with(Instant::now);
                        idle_polls = idle_polls.saturating_add(1);
                        if idle_polls >= KEEP_AWAKE_IDLE_POLLS && t.elapsed() > KEEP_AWAKE_IDLE {
                            break;
                        }
                        std::hint::spin_loop();
                    }
                }
            });
        }
        let t0 = Instant::now();
        while started.load(Ordering::Acquire) < others && t0.elapsed() < KEEP_AWAKE_IDLE {
            std::hint::spin_loop();
        }
        let r = f();
        done.store(true, Ordering::Release);
        r
    })
}

/// How long a keep-awake task of [`on_pool`] spins without finding work before it lets its
/// worker sleep (far longer than the gap between two passes of a step).
pub const KEEP_AWAKE_IDLE: Duration = Duration::from_millis(5);

/// Fruitless polls a keep-awake task must also have made before it gives up (about 2 ms of
/// spinning). Wall time alone is not enough: on a virtual machine the host may stop a worker
/// for several milliseconds, after which a wall-clock test would see a long idle stretch that
/// was never spent idle, and the rest of the run would go without its keep-awake task (seen on
/// this project's 2-core machine a few hundred milliseconds into a run).
pub const KEEP_AWAKE_IDLE_POLLS: u32 = 20_000;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn det_sum_same_on_any_pool() {
        let f = |i: usize| ((i as f64) * 0.37).sin() * 1e-3 + 1.0 / (1.0 + i as f64);
        let n = 100_003;
        let a = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap()
            .install(|| det_sum(n, f));
        let b = rayon::ThreadPoolBuilder::new()
            .num_threads(3)
            .build()
            .unwrap()
            .install(|| det_sum(n, f));
        assert_eq!(a.to_bits(), b.to_bits());
    }

    /// Several threads stepping at once through `on_pool` (as parallel tests do) all finish,
    /// with the results they would get alone, although their keep-awake tasks share a pool.
    #[test]
    fn on_pool_from_many_threads_finishes() {
        let f = |i: usize| ((i as f64) * 0.11).cos() + 1.0 / (2.0 + i as f64);
        let want = det_sum(20_000, f);
        let handles: Vec<_> = (0..6)
            .map(|_| {
                std::thread::spawn(move || {
                    on_pool(|| {
                        let mut s = 0.0;
                        for _ in 0..200 {
                            s = det_sum(20_000, f);
                        }
                        s
                    })
                })
            })
            .collect();
        for h in handles {
            assert_eq!(h.join().unwrap().to_bits(), want.to_bits());
        }
    }
}
