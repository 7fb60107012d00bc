//! The sub-environments of the vector form in fixed shares, each stepped by its own thread.
//!
//! A vector step is a fork and a join of a few hundred microseconds, repeated for ever with a
//! few tens of microseconds of Python in between. What made such a step slow in one process
//! where two processes stepping alone are not (`docs/python.md` has the measurements): a
//! thread that has gone to sleep must be woken by the kernel, which on the two-core virtual
//! machine measured took about 45 us, at the fork and again at the join, against about 130 us
//! of work per thread with 32 sub-environments; and a rayon pool's idle thread yields only
//! about 30 times before it sleeps, which the Python between two steps outlasts. A reason
//! besides, not measured on its own: a sub-environment stepped by whichever thread steals it
//! moves its simulator's memory between the cores' caches, and its allocations between the
//! threads' malloc arenas.
//!
//! So the items are cut once into contiguous shares: share 0 is stepped by the calling
//! thread, which is awake already, and share k >= 1 is owned and stepped by worker thread k for
//! the life of the value. Whoever waits (a worker for the next step, the caller for the
//! workers' ends) stays awake for a bounded time, spinning briefly and yielding the core to
//! any other thread that is ready; after the bound it sleeps (parks), and is woken as usual.
//!
//! On a machine whose other jobs hold the cores, a worker may not run for milliseconds after
//! it was woken, and a caller that waited for it stepped slower on two threads than on one
//! (0.66x, measured). So a share is claimed, once per step, by whichever thread comes first:
//! the caller, done with its own share, claims and steps every share whose worker has not yet
//! begun it, and waits only for the workers that are already stepping theirs. A step is then
//! never later than the calling thread stepping everything alone, plus the rest of a share a
//! worker began. Which thread steps a share changes nothing in the outputs: every item is
//! stepped with its own command by the same work, and the items never move between shares.

use std::any::Any;
use std::panic::{AssertUnwindSafe, catch_unwind, resume_unwind};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard, PoisonError};
use std::thread::{self, JoinHandle, Thread};
use std::time::{Duration, Instant};

/// How long a worker stays awake for the next step: several times the Python side of a vector
/// step (about 20-30 us), so that stepping in a loop does not sleep, and short enough that a
/// worker of an idle vector environment soon takes no CPU at all. A worker that slept is woken
/// at the next step's start and usually begins its share long before the caller has stepped
/// its own; when it does not, the caller steps that share itself (see the module docs).
const WORKER_AWAKE_WAIT: Duration = Duration::from_micros(200);

/// The shortest time the caller stays awake for the workers' ends (for very small shares;
/// otherwise as long as its own share took, since the shares are equal).
const MIN_CALLER_AWAKE_WAIT: Duration = Duration::from_micros(50);

/// `T`s cut into fixed shares, share k >= 1 owned by its own thread, stepped together with one
/// command `C` each by the work `W`.
pub(crate) struct Shares<T, C, E, W> {
    own: Vec<T>,
    workers: Vec<Worker<T, C, E>>,
    work: Arc<W>,
    len: usize,
    /// Number of steps posted so far; a worker's `finished` reaches it at the step's end.
    epoch: u64,
}

impl<T, C, E, W> Shares<T, C, E, W>
where
    T: Send + 'static,
    C: Copy + Send + 'static,
    E: Send + 'static,
    W: Fn(&mut T, &C) -> Result<(), E> + Send + Sync + 'static,
{
    /// `items` in `threads` shares of equal size (the last ones shorter, fewer shares when
    /// there are fewer items than threads): share 0 for the calling thread, one thread each
    /// for the others.
    pub(crate) fn new(mut items: Vec<T>, threads: usize, work: W) -> std::io::Result<Self> {
        let len = items.len();
        let share = len.div_ceil(threads.max(1)).max(1);
        let mut tails = Vec::new();
        while items.len() > share {
            let at = share * ((items.len() - 1) / share);
            tails.push(items.split_off(at));
        }
        tails.reverse();
        let work = Arc::new(work);
        let workers = tails
            .into_iter()
            .enumerate()
            .map(|(k, items)| Worker::spawn(k + 1, items, Arc::clone(&work)))
            .collect::<std::io::Result<Vec<_>>>()?;
        Ok(Self {
            own: items,
            workers,
            work,
            len,
            epoch: 0,
        })
    }

    /// Carries out `commands[i]` on item i, every share on its own thread. Returns the first
    /// error in the order of the items' shares; every share runs to its end or its own first
    /// error.
    pub(crate) fn step(&mut self, commands: &[C]) -> Result<(), E> {
        debug_assert_eq!(commands.len(), self.len());
        self.epoch += 1;
        let (own_commands, mut rest) = commands.split_at(self.own.len());
        let caller = thread::current();
        for worker in &self.workers {
            let mut share = worker.mailbox.lock();
            let (mine, others) = rest.split_at(share.items.len());
            rest = others;
            share.commands.clear();
            share.commands.extend_from_slice(mine);
            share.caller = Some(caller.clone());
            drop(share);
            worker.mailbox.posted.store(self.epoch, Ordering::Release);
            worker.thread.unpark();
        }
        let begin = Instant::now();
        let own = step_share(&mut self.own, own_commands, &*self.work);
        let epoch = self.epoch;
        // The shares whose workers have not begun them yet are stepped here, at once: a worker
        // that has not started by now is not getting a core.
        for worker in &self.workers {
            if worker.mailbox.claim(epoch) {
                let mut share = worker.mailbox.lock();
                let Share {
                    items,
                    commands,
                    result,
                    ..
                } = &mut *share;
                *result = catch_unwind(AssertUnwindSafe(|| {
                    step_share(items, commands, &*self.work)
                }));
                drop(share);
                worker.mailbox.finished.store(epoch, Ordering::Release);
            }
        }
        let finished = || {
            self.workers
                .iter()
                .all(|w| w.mailbox.finished.load(Ordering::Acquire) == epoch)
        };
        wait_awake(finished, begin.elapsed().max(MIN_CALLER_AWAKE_WAIT));
        while !finished() {
            // Woken by the last worker's unpark (or spuriously: the loop checks again).
            thread::park();
        }
        own?;
        for worker in &self.workers {
            let result = std::mem::replace(&mut worker.mailbox.lock().result, Ok(Ok(())));
            match result {
                Ok(result) => result?,
                Err(panic) => resume_unwind(panic),
            }
        }
        Ok(())
    }

    /// Number of items.
    pub(crate) fn len(&self) -> usize {
        self.len
    }

    /// `f` of every item, in order (between steps, so no share is locked by its thread).
    pub(crate) fn map<R>(&self, mut f: impl FnMut(&T) -> R) -> Vec<R> {
        let mut out: Vec<R> = self.own.iter().map(&mut f).collect();
        for worker in &self.workers {
            out.extend(worker.mailbox.lock().items.iter().map(&mut f));
        }
        out
    }

    /// `f` of item `index`, or None when there is no such item.
    pub(crate) fn with<R>(&self, index: usize, f: impl FnOnce(&T) -> R) -> Option<R> {
        if let Some(item) = self.own.get(index) {
            return Some(f(item));
        }
        let mut index = index - self.own.len();
        for worker in &self.workers {
            let share = worker.mailbox.lock();
            if let Some(item) = share.items.get(index) {
                return Some(f(item));
            }
            index -= share.items.len();
        }
        None
    }
}

impl<T, C, E, W> Drop for Shares<T, C, E, W> {
    fn drop(&mut self) {
        for worker in &self.workers {
            worker.mailbox.stop.store(true, Ordering::Release);
            worker.thread.unpark();
        }
        for worker in &mut self.workers {
            if let Some(handle) = worker.handle.take() {
                // A worker's panics are caught in its loop and handed to `step`.
                let _ = handle.join();
            }
        }
    }
}

/// One worker thread and what it shares with the caller.
struct Worker<T, C, E> {
    mailbox: Arc<Mailbox<T, C, E>>,
    thread: Thread,
    handle: Option<JoinHandle<()>>,
}

impl<T, C, E> Worker<T, C, E>
where
    T: Send + 'static,
    C: Copy + Send + 'static,
    E: Send + 'static,
{
    fn spawn<W>(index: usize, items: Vec<T>, work: Arc<W>) -> std::io::Result<Self>
    where
        W: Fn(&mut T, &C) -> Result<(), E> + Send + Sync + 'static,
    {
        let mailbox = Arc::new(Mailbox {
            share: Mutex::new(Share {
                commands: Vec::with_capacity(items.len()),
                items,
                result: Ok(Ok(())),
                caller: None,
            }),
            posted: AtomicU64::new(0),
            claimed: AtomicU64::new(0),
            finished: AtomicU64::new(0),
            stop: AtomicBool::new(false),
        });
        let handle = thread::Builder::new()
            .name(format!("offnac-vector-{index}"))
            .spawn({
                let mailbox = Arc::clone(&mailbox);
                move || mailbox.serve(&*work)
            })?;
        Ok(Self {
            mailbox,
            thread: handle.thread().clone(),
            handle: Some(handle),
        })
    }
}

/// A worker's share and the step counters by which it and the caller hand it over.
struct Mailbox<T, C, E> {
    share: Mutex<Share<T, C, E>>,
    /// The last step posted by the caller (its commands are in `share`).
    posted: AtomicU64,
    /// The last step whose share a thread has claimed: the worker, or the caller when the
    /// worker had not begun it by the time the caller's own share was done.
    claimed: AtomicU64,
    /// The last step whose share is finished (its result is in `share`).
    finished: AtomicU64,
    stop: AtomicBool,
}

/// A worker's items, the commands of the posted step and what its work gave.
struct Share<T, C, E> {
    items: Vec<T>,
    commands: Vec<C>,
    result: Result<Result<(), E>, Box<dyn Any + Send>>,
    /// The thread to wake at the step's end.
    caller: Option<Thread>,
}

impl<T, C, E> Mailbox<T, C, E> {
    /// The share, also after a panic (which `serve` catches before it could poison the lock).
    fn lock(&self) -> MutexGuard<'_, Share<T, C, E>> {
        self.share.lock().unwrap_or_else(PoisonError::into_inner)
    }

    /// Claims the share of step `epoch` for the calling thread; false when another thread has
    /// claimed it. Steps are posted one after the other, each after the last one finished, so
    /// the share of step `epoch` is unclaimed exactly while `claimed` is `epoch - 1`.
    fn claim(&self, epoch: u64) -> bool {
        self.claimed
            .compare_exchange(epoch - 1, epoch, Ordering::AcqRel, Ordering::Acquire)
            .is_ok()
    }

    /// The worker's loop: wait for a step, carry it out unless the caller has claimed it, tell
    /// the caller; until `stop`.
    fn serve<W>(&self, work: &W)
    where
        W: Fn(&mut T, &C) -> Result<(), E>,
    {
        let mut seen = 0;
        loop {
            let ready =
                || self.stop.load(Ordering::Acquire) || self.posted.load(Ordering::Acquire) > seen;
            wait_awake(ready, WORKER_AWAKE_WAIT);
            while !ready() {
                thread::park();
            }
            if self.stop.load(Ordering::Acquire) {
                return;
            }
            seen = self.posted.load(Ordering::Acquire);
            if !self.claim(seen) {
                // The caller stepped this share itself; wait for the next step.
                continue;
            }
            let mut share = self.lock();
            let Share {
                items,
                commands,
                result,
                caller,
            } = &mut *share;
            *result = catch_unwind(AssertUnwindSafe(|| step_share(items, commands, work)));
            let caller = caller.take();
            drop(share);
            self.finished.store(seen, Ordering::Release);
            if let Some(caller) = caller {
                caller.unpark();
            }
        }
    }
}

fn step_share<T, C, E>(
    items: &mut [T],
    commands: &[C],
    work: &impl Fn(&mut T, &C) -> Result<(), E>,
) -> Result<(), E> {
    items
        .iter_mut()
        .zip(commands)
        .try_for_each(|(item, command)| work(item, command))
}

/// Waits until `done()` or until `limit` has passed, without sleeping: a short busy wait, then
/// a yield of the core to any other thread that is ready to run, again and again.
fn wait_awake(done: impl Fn() -> bool, limit: Duration) {
    let begin = Instant::now();
    while !done() && begin.elapsed() < limit {
        for _ in 0..64 {
            std::hint::spin_loop();
        }
        thread::yield_now();
    }
}
