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
//! (tens of microseconds on a virtual machine) for the next. [`team`] instead gives member `t`
//! of `T` the same contiguous share of every store in every step (the first half of each store
//! to member 0 when `T = 2`, and so on); member 0 always runs on the calling thread, which
//! waits for the other shares by spinning. Since stores and particles are both in spatial
//! (Morton) order, a member's contacts mostly touch its own particles, so its data can stay in
//! its core's cache from step to step. One member (one thread) runs the pass inline without
//! touching the pool.
//!
//! A share is split at chunk boundaries only, so the chunking, and with it every result, is
//! the same for any team size.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Mutex;

/// Items per chunk of the step passes. Small enough that a store of a few thousand contacts
/// splits evenly between the members; each chunk costs one accumulator of a few words.
pub const STEP_CHUNK: usize = 256;

/// Number of [`STEP_CHUNK`] chunks covering `n` items.
#[inline]
pub fn step_chunks(n: usize) -> usize {
    n.div_ceil(STEP_CHUNK)
}

/// Work that can be cut between team members at chunk boundaries.
pub trait Share: Sized + Send {
    /// Cut off the share of the first `left` of `members` members: each store gives them
    /// `chunks * left / members` of its chunks (rounded down), the rest go to the others.
    fn split(self, left: usize, members: usize) -> (Self, Self);
}

/// Where to cut a store of `len` items for the first `left` of `members` members: the item
/// index and the chunk index of the cut.
#[inline]
pub fn cut(len: usize, left: usize, members: usize) -> (usize, usize) {
    let chunks = step_chunks(len) * left / members;
    ((chunks * STEP_CHUNK).min(len), chunks)
}

/// Run `work` on `members` members: `run` once per member, on its share; member 0 on the
/// calling thread. With one member `run` gets all of `work`, inline.
///
/// Each split is a [`rayon::join`] whose right half (the other members' shares) is *claimed*
/// by whoever starts it first: normally another worker, which steals it at once when
/// [`on_pool`](crate::reduce::on_pool) keeps it awake; or the calling thread itself once its
/// own share is done, if nobody has. The calling thread waits for a claimed right half by
/// spinning, not by rayon's idle loop, which would put it to sleep after a few dozen
/// microseconds and cost a wake-up (tens of microseconds on a virtual machine) in every pass.
pub fn team<S: Share>(work: S, members: usize, run: &(impl Fn(S) + Sync)) {
    if members <= 1 {
        run(work);
        return;
    }
    let left = members / 2;
    let (a, b) = work.split(left, members);
    let right = Mutex::new(Some(b));
    let done = AtomicBool::new(false);
    let claim = || right.lock().unwrap_or_else(|e| e.into_inner()).take();
    rayon::join(
        || {
            team(a, left, run);
            match claim() {
                Some(b) => team(b, members - left, run),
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
                team(b, members - left, run);
            }
        },
    );
}

/// Team size for the passes of a step: one member per thread of the current pool.
#[inline]
pub fn members() -> usize {
    rayon::current_num_threads().max(1)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A store of `len` items tagged by the member that processed them.
    struct Tags<'a>(&'a mut [usize], usize);

    impl Share for Tags<'_> {
        fn split(self, left: usize, members: usize) -> (Self, Self) {
            let (at, _) = cut(self.0.len(), left, members);
            let (a, b) = self.0.split_at_mut(at);
            (Tags(a, self.1), Tags(b, self.1 + left))
        }
    }

    /// Member 0 runs on the calling thread, in every pass, whoever else joins.
    #[test]
    fn member_zero_runs_on_the_caller() {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        pool.install(|| {
            crate::reduce::on_pool(|| {
                let caller = rayon::current_thread_index();
                for _ in 0..200 {
                    let mut items = vec![usize::MAX; 4 * STEP_CHUNK];
                    let first = std::sync::Mutex::new(None);
                    team(Tags(&mut items, 0), 2, &|t: Tags| {
                        if t.1 == 0 {
                            *first.lock().unwrap() = Some(rayon::current_thread_index());
                        }
                    });
                    assert_eq!(first.into_inner().unwrap(), Some(caller));
                }
            })
        });
    }

    /// Every item is processed once, shares are contiguous, start at chunk boundaries
    /// and are as even as whole chunks allow.
    #[test]
    fn shares_cover_everything_once_at_chunk_boundaries() {
        for members in 1..=5 {
            for len in [0, 1, 255, 256, 257, 1405, 5253, 10_000] {
                let mut owner = vec![usize::MAX; len];
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(members)
                    .build()
                    .unwrap();
                pool.install(|| {
                    team(Tags(&mut owner, 0), members, &|t: Tags| {
                        for x in t.0.iter_mut() {
                            assert_eq!(*x, usize::MAX, "an item processed twice");
                            *x = t.1;
                        }
                    })
                });
                assert!(owner.iter().all(|&o| o < members), "len {len}");
                // contiguous and ordered by member
                assert!(owner.windows(2).all(|w| w[0] <= w[1]));
                // shares start on chunk boundaries
                for k in 1..len {
                    if owner[k] != owner[k - 1] {
                        assert_eq!(k % STEP_CHUNK, 0, "len {len} members {members}");
                    }
                }
                // evenness: at most one chunk per split level between two shares
                let chunks = step_chunks(len);
                if chunks >= members {
                    for m in 0..members {
                        let n = owner.iter().filter(|&&o| o == m).count();
                        let per = chunks as f64 / members as f64;
                        assert!(
                            (n.div_ceil(STEP_CHUNK) as f64 - per).abs() <= 2.0,
                            "len {len} members {members} member {m}: {n}"
                        );
                    }
                }
            }
        }
    }
}
