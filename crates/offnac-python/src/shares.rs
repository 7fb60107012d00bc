//! One vector step's work split into fixed shares: the calling thread and a rayon pool.
//!
//! A vector step is a fork and a join of a few hundred microseconds, repeated for ever. Two
//! things make such a step slow in one process where two processes stepping alone are not
//! (measured; `docs/python.md` has the figures):
//!
//! - a thread that goes to sleep waiting for the other one must be woken by the kernel, and
//!   waking a sleeping thread costs tens of microseconds (on the two-core virtual machine
//!   measured, about 45 us at the fork and again at the join, against a share of about 130 us
//!   with 32 sub-environments);
//! - a sub-environment stepped by whichever thread steals it moves its simulator's memory
//!   between the cores' caches, and its allocations between the threads' malloc arenas.
//!
//! So share 0 runs on the calling thread, which is awake already, share k >= 1 always on pool
//! thread k - 1 (a broadcast, not work stealing), and the calling thread, once its own share
//! is done, waits for the others without sleeping for as long as its share took: the shares
//! are equal, so the others are due by then. It yields the core while it waits, so that on a
//! loaded machine it takes nothing from a thread that needs the core; after that bound it
//! blocks as rayon does.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Mutex, PoisonError};
use std::time::{Duration, Instant};

use rayon::ThreadPool;

/// The shortest time the calling thread waits without sleeping, for very small shares.
const MIN_AWAKE_WAIT: Duration = Duration::from_micros(50);

/// Carries out `work` on `items` and their `commands` (of equal length) in
/// `pool.current_num_threads() + 1` contiguous shares of equal size (the last one shorter):
/// share 0 on the calling thread, share k on pool thread k - 1. Returns the first error in the
/// order of the shares; every share runs to its end or its own first error.
pub(crate) fn for_each_share<T, C, E, W>(
    pool: &ThreadPool,
    items: &mut [T],
    commands: &[C],
    work: W,
) -> Result<(), E>
where
    T: Send,
    C: Sync,
    E: Send,
    W: Fn(&mut [T], &[C]) -> Result<(), E> + Sync,
{
    debug_assert_eq!(items.len(), commands.len());
    let share = items.len().div_ceil(pool.current_num_threads() + 1).max(1);
    let mut shares = items.chunks_mut(share).zip(commands.chunks(share));
    let Some((own_items, own_commands)) = shares.next() else {
        return Ok(());
    };
    // A broadcast closure is shared by all pool threads, so each share sits behind its own
    // lock, which only its thread ever takes (uncontended); the result stays with the share.
    let others: Vec<Mutex<Share<'_, T, C, E>>> = shares
        .map(|(items, commands)| {
            Mutex::new(Share {
                items,
                commands,
                result: Ok(()),
            })
        })
        .collect();
    let finished = AtomicUsize::new(0);
    let own = pool.in_place_scope(|scope| {
        scope.spawn_broadcast(|_, context| {
            if let Some(share) = others.get(context.index()) {
                let mut share = share.lock().unwrap_or_else(PoisonError::into_inner);
                let Share {
                    items,
                    commands,
                    result,
                } = &mut *share;
                *result = work(items, commands);
            }
            finished.fetch_add(1, Ordering::Release);
        });
        let begin = Instant::now();
        let own = work(own_items, own_commands);
        let threads = pool.current_num_threads();
        wait_awake(
            || finished.load(Ordering::Acquire) == threads,
            begin.elapsed().max(MIN_AWAKE_WAIT),
        );
        own
        // The scope's end blocks until every broadcast job has finished, whatever
        // `wait_awake` saw.
    });
    own?;
    others.into_iter().try_for_each(|share| {
        share
            .into_inner()
            .unwrap_or_else(PoisonError::into_inner)
            .result
    })
}

/// The items and commands of one pool thread's share, and what its work returned.
struct Share<'a, T, C, E> {
    items: &'a mut [T],
    commands: &'a [C],
    result: Result<(), E>,
}

/// Waits until `done()` or until `limit` has passed, without sleeping: a short busy wait, then
/// a yield of the core to any other thread that is ready to run, again and again.
fn wait_awake(done: impl Fn() -> bool, limit: Duration) {
    let begin = Instant::now();
    while !done() && begin.elapsed() < limit {
        for _ in 0..64 {
            std::hint::spin_loop();
        }
        std::thread::yield_now();
    }
}
