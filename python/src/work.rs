//! Long calls: run on a worker thread with the design stack, the GIL released, and stopped
//! by Ctrl-C.
//!
//! Python handles a signal only on its main thread, between bytecodes; a call that holds the
//! thread in Rust for minutes would make Ctrl-C wait for it. So the work runs on its own
//! thread while the calling thread wakes every 50 ms, takes the GIL just long enough to ask
//! Python whether a signal came (`check_signals`), and, when one did, raises a flag the work
//! reads between candidates, waits for it to stop, and raises `KeyboardInterrupt`.

use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, RecvTimeoutError};
use std::time::Duration;

/// How often the waiting thread looks for a signal.
const SIGNAL_POLL: Duration = Duration::from_millis(50);

/// Runs `work` on a worker thread of the design stack's size without the GIL; `work` gets a
/// flag that Ctrl-C raises. The signal's own exception (`KeyboardInterrupt`) is returned once
/// the work has stopped, whatever the work returned.
pub fn interruptible<T, W>(py: Python<'_>, work: W) -> PyResult<T>
where
    T: Send,
    W: FnOnce(Arc<AtomicBool>) -> T + Send,
{
    let cancel = Arc::new(AtomicBool::new(false));
    let (sender, receiver) = mpsc::channel();
    std::thread::scope(|scope| {
        let flag = Arc::clone(&cancel);
        std::thread::Builder::new()
            .name("backstep".to_owned())
            .stack_size(backstep_design::limits::DESIGN_STACK_BYTES)
            .spawn_scoped(scope, move || {
                // The receiver outlives the thread; a send fails only if the caller stopped
                // waiting, and then nobody wants the value.
                let _ = sender.send(work(flag));
            })
            .map_err(|e| PyRuntimeError::new_err(format!("cannot start a worker thread: {e}")))?;
        // The receiver is not `Sync`, so each wait takes it and hands it back.
        let mut receiver = receiver;
        loop {
            let (received, back) = py.detach(move || {
                let received = receiver.recv_timeout(SIGNAL_POLL);
                (received, receiver)
            });
            receiver = back;
            match received {
                Ok(value) => return Ok(value),
                Err(RecvTimeoutError::Timeout) => {
                    if let Err(signal) = py.check_signals() {
                        cancel.store(true, Ordering::Relaxed);
                        // Wait for the work to reach its next check and stop.
                        let _ = py.detach(move || receiver.recv());
                        return Err(signal);
                    }
                }
                Err(RecvTimeoutError::Disconnected) => {
                    return Err(PyRuntimeError::new_err(
                        "internal error: the worker thread panicked; please report this with its input",
                    ));
                }
            }
        }
    })
}

/// Runs quick work (a design, a batch) the same way; it has no use for the flag.
pub fn detached<T, W>(py: Python<'_>, work: W) -> PyResult<T>
where
    T: Send,
    W: FnOnce() -> T + Send,
{
    interruptible(py, |_| work())
}
