//! A fixed team of workers for the two passes of a step.
//!
//! The motion pass and the force pass are each cut into chunks of [`STEP_CHUNK`] items
//! (particles, or contacts of one store). Every chunk writes its own slice of the output and
//! its own accumulator, and the accumulators are reduced in chunk order afterwards, so the
//! results never depend on who computed a chunk.
//!
//! *How* the chunks are handed out still matters for speed. With rayon's work stealing, the
//! main job's 3,553-disk quick specimen ran slower on two threads than on one on this
//! project's 2-core machine: about one context switch per thread per step, from the thread
//! that finished its part of a pass first and fell asleep in rayon's idle loop, to be woken
//! (tens of microseconds on a virtual machine) for the next. Instead the passes run on a team
//! ([`team`]): member `t` of `T` starts on the same contiguous share of every store in every
//! step (the first half of each store to member 0 when `T = 2`, and so on); member 0 always
//! runs on the calling thread, which waits for the others by spinning. Since stores and
//! particles are both in spatial (Morton) order, a member's contacts mostly touch its own
//! particles, so its data can stay in its core's cache from step to step. One member (one
//! thread) runs the pass inline without touching the pool.
//!
//! The chunks of a share are claimed at run time ([`team_chunks`]), and a member that is done
//! takes the last chunks of the others. Fixed shares left member 0 spinning for 4-17 us of a
//! 70 us pass of the quick specimen (the two cores of a virtual machine do not run at the same
//! speed from moment to moment); with the claims it waits 2-3 us, about the time of one chunk.
//! The chunking itself, and with it every result, is the same for any team size.

use std::marker::PhantomData;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Mutex;

/// Items per chunk of the step passes. Small enough that a store of a few thousand contacts
/// splits evenly between the members; each chunk costs one accumulator of a few words.
pub const STEP_CHUNK: usize = 256;

/// Number of [`STEP_CHUNK`] chunks covering `n` items.
#[inline]
pub fn step_chunks(n: usize) -> usize {
    n.div_ceil(STEP_CHUNK)
}

/// Run `run(t)` once for every member `t` in `0..members`; member 0 on the calling thread.
/// With one member `run(0)` runs inline.
///
/// The members are forked by a tree of [`rayon::join`]s. The right half of each split (the
/// higher members) is *claimed* by whoever starts it first: normally another worker, which
/// steals it at once when [`on_pool`](crate::reduce::on_pool) keeps it awake; or the calling
/// thread itself once its own half is done, if nobody has. The calling thread waits for a
/// claimed right half by spinning, not by rayon's idle loop, which would put it to sleep after
/// a few dozen microseconds and cost a wake-up (tens of microseconds on a virtual machine) in
/// every pass.
pub fn team(members: usize, run: &(impl Fn(usize) + Sync)) {
    fork(0, members.max(1), run);
}

/// [`team`] for members `first..first + members`.
fn fork(first: usize, members: usize, run: &(impl Fn(usize) + Sync)) {
    if members == 1 {
        run(first);
        return;
    }
    let left = members / 2;
    let right = Mutex::new(Some(first + left));
    let done = AtomicBool::new(false);
    let claim = || right.lock().unwrap_or_else(|e| e.into_inner()).take();
    rayon::join(
        || {
            fork(first, left, run);
            match claim() {
                Some(b) => fork(b, members - left, run),
                None => {
                    let mut spins = 0u32;
                    while !done.load(Ordering::Acquire) {
                        spins = spins.wrapping_add(1);
                        if spins.is_multiple_of(1024) {
                            // more software threads than cores: let the other one run
                            std::thread::yield_now();
                        } else {
                            std::hint::spin_loop();
                        }
                    }
                }
            }
        },
        || {
            if let Some(b) = claim() {
                // set even if `run` unwinds, so that the waiting side never spins forever
                struct Done<'a>(&'a AtomicBool);
                impl Drop for Done<'_> {
                    fn drop(&mut self) {
                        self.0.store(true, Ordering::Release);
                    }
                }
                let _done = Done(&done);
                fork(b, members - left, run);
            }
        },
    );
}

/// One member's range of chunks of one store, claimed from both ends: its owner takes chunks
/// from the front, members that have run out of work take them from the back. The front and
/// the back are packed into one word (front in the low half), changed only by
/// compare-and-swap, so that a chunk is handed out once however the claims interleave.
#[derive(Default)]
#[repr(align(64))]
struct Range(AtomicU64);

impl Range {
    fn set(&self, front: usize, back: usize) {
        self.0
            .store(front as u64 | (back as u64) << 32, Ordering::Relaxed);
    }

    /// Take the first chunk left (`front_end`) or the last one.
    #[inline]
    fn claim(&self, front_end: bool) -> Option<usize> {
        let mut now = self.0.load(Ordering::Relaxed);
        loop {
            let (f, b) = (now & 0xffff_ffff, now >> 32);
            if f >= b {
                return None;
            }
            let (next, got) = if front_end {
                (now + 1, f)
            } else {
                (f | (b - 1) << 32, b - 1)
            };
            match self
                .0
                .compare_exchange_weak(now, next, Ordering::Relaxed, Ordering::Relaxed)
            {
                Ok(_) => return Some(got as usize),
                Err(seen) => now = seen,
            }
        }
    }
}

/// The chunk ranges of a pass ([`team_chunks`]), kept between passes so that a step
/// allocates nothing (they are reset at the start of every pass; a clone starts empty).
#[derive(Default)]
pub struct Claims(Vec<Range>);

impl Clone for Claims {
    fn clone(&self) -> Claims {
        Claims::default()
    }
}

impl std::fmt::Debug for Claims {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Claims({} ranges)", self.0.len())
    }
}

/// Run `run(store, chunk)` once for every chunk `0..chunks[store]` of every store, on
/// `members` team members ([`team`]; one member runs everything in order, inline).
///
/// Member `t` starts on the `t`-th of `members` equal contiguous shares of each store's chunks
/// (so its contacts mostly touch its own particles) and takes its chunks from the front; when
/// its share of a store is done it takes the remaining chunks of the other shares from their
/// back, before it goes on to the next store. So a member whose core runs slower for a while
/// (the host of a virtual machine takes it away, another process runs on it) hands its last
/// chunks to the others instead of keeping them waiting. Which member runs a chunk is decided
/// at run time; what a chunk computes is not, so the results are the same as with fixed
/// shares, for any number of members.
pub fn team_chunks(
    claims: &mut Claims,
    chunks: &[usize],
    members: usize,
    run: &(impl Fn(usize, usize) + Sync),
) {
    if members <= 1 {
        for (s, &n) in chunks.iter().enumerate() {
            for c in 0..n {
                run(s, c);
            }
        }
        return;
    }
    share_out(claims, chunks, members);
    let ranges = &claims.0;
    team(members, &|t| member_chunks(ranges, chunks, members, t, run));
}

/// Give member `t` of `members` the `t`-th equal contiguous share of each store's chunks.
fn share_out(claims: &mut Claims, chunks: &[usize], members: usize) {
    let ranges = &mut claims.0;
    ranges.resize_with(chunks.len() * members, Range::default);
    for (s, &n) in chunks.iter().enumerate() {
        let mut start = 0;
        for t in 0..members {
            let end = n * (t + 1) / members;
            ranges[s * members + t].set(start, end);
            start = end;
        }
    }
}

/// What member `t` does in [`team_chunks`]: store by store, its own share from the front, then
/// what is left of the others' shares from their back.
#[inline]
fn member_chunks(
    ranges: &[Range],
    chunks: &[usize],
    members: usize,
    t: usize,
    run: &impl Fn(usize, usize),
) {
    for s in 0..chunks.len() {
        let mine = &ranges[s * members..(s + 1) * members];
        while let Some(c) = mine[t].claim(true) {
            run(s, c);
        }
        for k in 1..members {
            while let Some(c) = mine[(t + k) % members].claim(false) {
                run(s, c);
            }
        }
    }
}

/// Mutable access to the chunks of a slice from several team members at once: chunk `c` is
/// items `c * per..(c + 1) * per` (the last one shorter). [`team_chunks`] runs every chunk
/// once, so the chunks that members take are disjoint.
pub struct Chunks<'a, T> {
    ptr: *mut T,
    len: usize,
    per: usize,
    _borrow: PhantomData<&'a mut [T]>,
}

// SAFETY: a `Chunks` is a mutable borrow of the slice cut into parts; handing parts to other
// threads is sound for `T: Send`, as for `split_at_mut`, given `get`'s contract.
unsafe impl<T: Send> Sync for Chunks<'_, T> {}
// SAFETY: as above.
unsafe impl<T: Send> Send for Chunks<'_, T> {}

impl<'a, T> Chunks<'a, T> {
    /// Borrow `items` for the pass, in chunks of `per` items.
    pub fn new(items: &'a mut [T], per: usize) -> Self {
        Chunks {
            ptr: items.as_mut_ptr(),
            len: items.len(),
            per,
            _borrow: PhantomData,
        }
    }

    /// Chunk `c` (empty past the end).
    ///
    /// # Safety
    /// No other reference to the same chunk may be live: call it once per chunk and member,
    /// as the `run` of [`team_chunks`] does for the chunk it was given.
    #[inline]
    #[allow(clippy::mut_from_ref)]
    pub unsafe fn get(&self, c: usize) -> &mut [T] {
        let r = chunk_range(c, self.per, self.len);
        // SAFETY: start <= end <= len, inside the borrowed slice; exclusivity is the caller's.
        unsafe { std::slice::from_raw_parts_mut(self.ptr.add(r.start), r.len()) }
    }
}

/// Items `c * per..(c + 1) * per` of `len`, clipped to `len` (empty past the end): chunk `c`
/// of [`Chunks`], and of a store read by all members alike.
#[inline]
pub fn chunk_range(c: usize, per: usize, len: usize) -> std::ops::Range<usize> {
    (c * per).min(len)..((c + 1) * per).min(len)
}

/// Team size for the passes of a step: one member per thread of the current pool.
#[inline]
pub fn members() -> usize {
    rayon::current_num_threads().max(1)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Run `f` on a pool of two threads with the other worker kept awake
    /// ([`crate::reduce::on_pool`]); `f` gets the index of the thread it runs on.
    fn on_two_workers(f: impl FnOnce(Option<usize>) + Send) {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        pool.install(|| crate::reduce::on_pool(|| f(rayon::current_thread_index())));
    }

    /// Member 0 runs on the calling thread, in every pass, whoever else joins.
    #[test]
    fn member_zero_runs_on_the_caller() {
        on_two_workers(|caller| {
            for _ in 0..200 {
                let first = Mutex::new(None);
                team(2, &|t| {
                    if t == 0 {
                        *first.lock().unwrap() = Some(rayon::current_thread_index());
                    }
                });
                assert_eq!(first.into_inner().unwrap(), Some(caller));
            }
        });
    }

    /// Every member index runs once, for team sizes up to and beyond the pool's threads.
    #[test]
    fn every_member_runs_once() {
        use std::sync::atomic::AtomicUsize;
        for threads in 1..=3 {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            for members in 1..=5 {
                let runs: Vec<AtomicUsize> = (0..members).map(|_| AtomicUsize::new(0)).collect();
                pool.install(|| {
                    team(members, &|t| {
                        runs[t].fetch_add(1, Ordering::Relaxed);
                    })
                });
                for (t, r) in runs.iter().enumerate() {
                    assert_eq!(
                        r.load(Ordering::Relaxed),
                        1,
                        "{threads} threads, member {t}"
                    );
                }
            }
        }
    }

    /// Every chunk of every store runs exactly once, for any team size, including stores
    /// with fewer chunks than members and empty ones.
    #[test]
    fn team_chunks_runs_every_chunk_once() {
        use std::sync::atomic::AtomicUsize;
        let stores = [37usize, 0, 1, 5, 256];
        for members in 1..=5 {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(members)
                .build()
                .unwrap();
            let runs: Vec<Vec<AtomicUsize>> = stores
                .iter()
                .map(|&n| (0..n).map(|_| AtomicUsize::new(0)).collect())
                .collect();
            let mut claims = Claims::default();
            for _pass in 0..20 {
                pool.install(|| {
                    team_chunks(&mut claims, &stores, members, &|s, c| {
                        runs[s][c].fetch_add(1, Ordering::Relaxed);
                    })
                });
            }
            for (s, r) in runs.iter().enumerate() {
                for (c, k) in r.iter().enumerate() {
                    assert_eq!(
                        k.load(Ordering::Relaxed),
                        20,
                        "members {members} store {s} chunk {c}"
                    );
                }
            }
        }
    }

    /// A member that stalls hands the end of its share to the other one, which takes those
    /// chunks from the back; every chunk still runs once. The stall is injected, not timed:
    /// member 0 runs member 1's whole pass in the middle of its own third chunk, on one
    /// thread, so the interleaving is the same on any machine under any load.
    #[test]
    fn a_stalled_member_hands_its_last_chunks_over() {
        use std::cell::RefCell;
        let stores = [16usize, 5];
        let mut claims = Claims::default();
        share_out(&mut claims, &stores, 2);
        let ranges = &claims.0;
        let log = RefCell::new(Vec::new());
        member_chunks(ranges, &stores, 2, 0, &|s, c| {
            log.borrow_mut().push((0, s, c));
            if (s, c) == (0, 2) {
                // member 0 stalls here; member 1 runs meanwhile
                member_chunks(ranges, &stores, 2, 1, &|s, c| {
                    log.borrow_mut().push((1, s, c))
                });
            }
        });
        let log = log.into_inner();
        let ran = |m: usize, s: usize| -> Vec<usize> {
            log.iter()
                .filter(|&&(who, st, _)| who == m && st == s)
                .map(|&(_, _, c)| c)
                .collect()
        };
        // store 0: member 0 got its first three chunks; member 1 its own share 8..16 from the
        // front, then member 0's rest 3..8 from the back
        assert_eq!(ran(0, 0), vec![0, 1, 2], "{log:?}");
        assert_eq!(
            ran(1, 0),
            vec![8, 9, 10, 11, 12, 13, 14, 15, 7, 6, 5, 4, 3],
            "{log:?}"
        );
        // store 1 (5 chunks, shares 0..2 and 2..5): member 1 went on to it during the stall and
        // took all of it, so member 0 found nothing left
        assert_eq!(ran(1, 1), vec![2, 3, 4, 1, 0], "{log:?}");
        assert!(ran(0, 1).is_empty(), "{log:?}");
        // every chunk once
        for (s, &n) in stores.iter().enumerate() {
            let mut all: Vec<usize> = ran(0, s).into_iter().chain(ran(1, s)).collect();
            all.sort_unstable();
            assert_eq!(all, (0..n).collect::<Vec<_>>(), "store {s}: {log:?}");
        }
    }
}
