//! Independent jobs run on every core: the backends schedule a design's functions this way.
//!
//! A job must hold no token or span (`Send`): the proc-macro bridge serves the macro's own
//! thread only. The results come back in the jobs' order, whatever thread ran each, so the
//! output does not depend on the machine.

use crate::limits::DESIGN_STACK_BYTES;
use std::cell::Cell;
use std::num::NonZeroUsize;
use std::sync::{Mutex, PoisonError};

thread_local! {
    /// The threads [`with_threads`] asks for on this thread, in place of the machine's cores.
    static THREADS: Cell<Option<usize>> = const { Cell::new(None) };
}

/// Runs `work` with every schedule job it reaches on this thread using at most `threads`
/// threads (1: the calling thread alone), whatever the machine's cores: how the determinism
/// test runs the backends as machines of other sizes would. The setting is restored after,
/// even if `work` panics.
pub fn with_threads<R>(threads: usize, work: impl FnOnce() -> R) -> R {
    struct Restore(Option<usize>);
    impl Drop for Restore {
        fn drop(&mut self) {
            THREADS.with(|t| t.set(self.0));
        }
    }
    let _restore = Restore(THREADS.with(|t| t.replace(Some(threads.max(1)))));
    work()
}

/// `work` applied to every job, in the jobs' order. The jobs are taken first to last, so the
/// largest should come first. The calling thread works too, with as many others as the
/// machine has cores (at most one per job), each on the design's stack; one that cannot be
/// spawned leaves its share to the rest. A panic in a job, a bug, is the caller's panic.
pub(crate) fn in_parallel<J: Send, R: Send>(jobs: Vec<J>, work: impl Fn(J) -> R + Sync) -> Vec<R> {
    let count = jobs.len();
    // Reversed, so that popping takes the first job first.
    let queue = Mutex::new(jobs.into_iter().enumerate().rev().collect::<Vec<_>>());
    let take = || queue.lock().unwrap_or_else(PoisonError::into_inner).pop();
    let drain = || {
        let mut done = Vec::new();
        while let Some((index, job)) = take() {
            done.push((index, work(job)));
        }
        done
    };
    let cores = || std::thread::available_parallelism().map_or(1, NonZeroUsize::get);
    let threads = THREADS.with(Cell::get).unwrap_or_else(cores).min(count);
    let mut done = std::thread::scope(|scope| {
        let others: Vec<_> = (1..threads)
            .filter_map(|_| {
                std::thread::Builder::new()
                    .name("backstep-schedule".into())
                    .stack_size(DESIGN_STACK_BYTES)
                    .spawn_scoped(scope, drain)
                    .ok()
            })
            .collect();
        let mut done = drain();
        for other in others {
            match other.join() {
                Ok(theirs) => done.extend(theirs),
                Err(panic) => std::panic::resume_unwind(panic),
            }
        }
        done
    });
    done.sort_by_key(|(index, _)| *index);
    debug_assert_eq!(done.len(), count, "every job ran once");
    done.into_iter().map(|(_, result)| result).collect()
}
