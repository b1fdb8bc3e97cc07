//! Deterministic parallel reductions.
//!
//! Floating-point sums depend on their order. rayon's `sum` splits work adaptively, so its result
//! can change with the number of threads. Here work is cut into chunks of a fixed length
//! ([`CHUNK`]); each chunk is reduced sequentially and the chunk results are added in chunk order.
//! The result is then the same for 1 or N threads.

use rayon::prelude::*;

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

/// Run `f` on a thread of rayon's pool (directly when already on one).
///
/// A step has several parallel passes. Called from outside the pool, each pass hands its work
/// to the pool and waits for it: two context switches per pass, about a third of the time of a
/// 3,500-disk specimen on this project's 2-core machine. Inside the pool the passes are split
/// and joined by work stealing. Wrap stepping loops in it ([`crate::Engine::cycle`] does).
pub fn on_pool<R: Send>(f: impl FnOnce() -> R + Send) -> R {
    if rayon::current_thread_index().is_some() {
        f()
    } else {
        rayon::scope(|_| f())
    }
}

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
}
