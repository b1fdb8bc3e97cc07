//! The machine's memory bandwidth, to set beside `feldspar bench`'s "state streamed" figure:
//! a STREAM-style triad a[i] = b[i] + 3 c[i] over three arrays of 80 MB each (far larger than
//! any cache), split into contiguous shares over T threads, best of 10 passes.
//!
//! `cargo run --release -p feldspar-core --example stream -- [THREADS]` (default 2)
//!
//! Prints the bandwidth counted as STREAM does (24 bytes per element: two reads and a write)
//! and with the write-allocate read that a cached store also costs (32 bytes per element).
use std::time::Instant;

fn main() {
    let threads: usize = match std::env::args().nth(1).map(|s| s.parse()) {
        None => 2,
        Some(Ok(t)) if t > 0 => t,
        Some(_) => {
            eprintln!("usage: stream [THREADS], THREADS a whole number >= 1");
            std::process::exit(2);
        }
    };
    let n = 10_000_000usize;
    let mut a = vec![0.0f64; n];
    let b = vec![1.0f64; n];
    let c = vec![2.0f64; n];
    let share = n.div_ceil(threads);
    let mut best = f64::INFINITY;
    for _ in 0..10 {
        let t0 = Instant::now();
        std::thread::scope(|s| {
            for ((ak, bk), ck) in a
                .chunks_mut(share)
                .zip(b.chunks(share))
                .zip(c.chunks(share))
            {
                s.spawn(move || {
                    for ((x, y), z) in ak.iter_mut().zip(bk).zip(ck) {
                        *x = y + 3.0 * z;
                    }
                });
            }
        });
        best = best.min(t0.elapsed().as_secs_f64());
    }
    std::hint::black_box(&a);
    let gb = |bytes_per_element: f64| bytes_per_element * n as f64 / best / 1e9;
    println!(
        "threads {threads}: triad {:.2} GB/s (24 B per element), {:.2} GB/s with write-allocate (32 B)",
        gb(24.0),
        gb(32.0)
    );
}
