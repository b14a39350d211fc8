//! Long calls that Ctrl-C interrupts: the work runs with the GIL released
//! on a scoped worker thread while the calling thread (which holds the
//! right to run signal handlers) waits on a channel and polls
//! `Python::check_signals` every [`POLL`]. A pending signal sets the
//! worker's cancellation flag, waits for it to stop and raises the
//! handler's exception (KeyboardInterrupt for Ctrl-C). The call returns as
//! soon as the work is done. [`run_with_progress`] also reports the
//! work's fraction done to a Python callable.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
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
    run_with_progress(py, None, move |cancel, _| work(cancel))
}

/// The fraction done of a long call, written by its worker (the bits of an
/// f64 in [0, 1]) and read by the waiting thread.
pub struct Fraction(AtomicU64);

impl Fraction {
    /// Records `f` (clamped to [0, 1]; NaN is ignored).
    pub fn set(&self, f: f64) {
        if !f.is_nan() {
            self.0.store(f.clamp(0.0, 1.0).to_bits(), Ordering::Relaxed);
        }
    }

    fn get(&self) -> f64 {
        f64::from_bits(self.0.load(Ordering::Relaxed))
    }
}

/// [`run`] with progress: `work(cancel, fraction)` records its fraction
/// done, and the waiting thread calls `progress(fraction)` (a Python
/// callable, with the GIL) every [`POLL`] when it has changed and once at
/// the end. An exception raised by `progress` cancels the work, as a
/// signal does, and is returned.
pub fn run_with_progress<R, F>(py: Python<'_>, progress: Option<Py<PyAny>>, work: F) -> PyResult<R>
where
    R: Send,
    F: FnOnce(&Arc<AtomicBool>, &Fraction) -> R + Send,
{
    let cancel = Arc::new(AtomicBool::new(false));
    let fraction = Fraction(AtomicU64::new(0.0f64.to_bits()));
    let mut signal: Option<PyErr> = None;
    let mut shown = f64::NAN;
    let mut report = |signal: &mut Option<PyErr>, cancel: &AtomicBool| {
        let Some(cb) = &progress else { return };
        let f = fraction.get();
        if signal.is_some() || f == shown {
            return;
        }
        shown = f;
        if let Err(e) = Python::attach(|py| cb.call1(py, (f,)).map(drop)) {
            *signal = Some(e);
            cancel.store(true, Ordering::Relaxed);
        }
    };
    let out = py.detach(|| {
        std::thread::scope(|s| {
            let (tx, rx) = mpsc::sync_channel(1);
            let cancel = &cancel;
            let fraction = &fraction;
            let handle = s.spawn(move || {
                // A send fails only if the receiver is gone (never here).
                let _ = tx.send(work(cancel, fraction));
            });
            loop {
                match rx.recv_timeout(POLL) {
                    Ok(r) => {
                        let _ = handle.join();
                        report(&mut signal, cancel);
                        return Some(r);
                    }
                    Err(mpsc::RecvTimeoutError::Timeout) => {
                        if signal.is_none()
                            && let Err(e) = Python::attach(|py| py.check_signals())
                        {
                            signal = Some(e);
                            cancel.store(true, Ordering::Relaxed);
                        }
                        report(&mut signal, cancel);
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
