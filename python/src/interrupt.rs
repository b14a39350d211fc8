//! Long calls that Ctrl-C interrupts: the work runs with the GIL released
//! on a scoped worker thread while the calling thread (which holds the
//! right to run signal handlers) waits on a channel and polls
//! `Python::check_signals` every [`POLL`]. A pending signal sets the
//! worker's cancellation flag, waits for it to stop and raises the
//! handler's exception (KeyboardInterrupt for Ctrl-C). The call returns as
//! soon as the work is done.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, mpsc};
use std::time::Duration;

use pyo3::prelude::*;

/// How often the waiting thread looks at pending signals.
const POLL: Duration = Duration::from_millis(20);

/// Runs `work(cancel)` on a worker thread with the GIL released. `work`
/// must return soon after `cancel` is set (its result is then discarded);
/// the signal handler's error is returned instead.
pub fn run<R, F>(py: Python<'_>, work: F) -> PyResult<R>
where
    R: Send,
    F: FnOnce(&Arc<AtomicBool>) -> R + Send,
{
    let cancel = Arc::new(AtomicBool::new(false));
    let mut signal: Option<PyErr> = None;
    let out = py.detach(|| {
        std::thread::scope(|s| {
            let (tx, rx) = mpsc::sync_channel(1);
            let cancel = &cancel;
            let handle = s.spawn(move || {
                // A send fails only if the receiver is gone (never here).
                let _ = tx.send(work(cancel));
            });
            loop {
                match rx.recv_timeout(POLL) {
                    Ok(r) => {
                        let _ = handle.join();
                        return Some(r);
                    }
                    Err(mpsc::RecvTimeoutError::Timeout) => {
                        if signal.is_none()
                            && let Err(e) = Python::attach(|py| py.check_signals())
                        {
                            signal = Some(e);
                            cancel.store(true, Ordering::Relaxed);
                        }
                    }
                    Err(mpsc::RecvTimeoutError::Disconnected) => {
                        // The worker panicked: re-raise its panic here.
                        if let Err(p) = handle.join() {
                            std::panic::resume_unwind(p);
                        }
                        return None;
                    }
                }
            }
        })
    });
    match (signal, out) {
        (Some(e), _) => Err(e),
        (None, Some(r)) => Ok(r),
        (None, None) => Err(pyo3::exceptions::PyRuntimeError::new_err(
            "the worker thread ended without a result",
        )),
    }
}

/// The error of a run that reports it was cancelled (only after a signal,
/// whose own error [`run`] returns first).
pub fn cancelled() -> PyErr {
    pyo3::exceptions::PyKeyboardInterrupt::new_err("cancelled")
}
