//! Work that Ctrl-C can stop.
//!
//! Python runs its signal handlers only on the main thread, between bytecodes, and only while
//! it holds the GIL; a flight flown with the GIL released would never see a `KeyboardInterrupt`.
//! [`run_interruptible`] therefore runs the work on a helper thread while the calling thread
//! wakes every [`POLL`] to take the GIL and call `check_signals`. When a handler raises, it sets
//! the shared abort flag, which the flights poll ([`StopOnAbort`]: every
//! `closed_loop::STOP_CHECK_PERIODS` control periods, and between the flights of a batch),
//! waits for the work to wind down and returns the handler's exception.

use std::sync::atomic::{AtomicBool, Ordering};
use std::thread;
use std::time::Duration;

use pyo3::prelude::*;
use quadctl_core::closed_loop::{Recorder, Sample};

use crate::errors::internal_error;

/// How often the calling thread checks for signals while the work runs.
pub const POLL: Duration = Duration::from_millis(50);

/// A recorder that keeps nothing and stops the flight once `abort` is set.
pub struct StopOnAbort<'a>(pub &'a AtomicBool);

impl Recorder for StopOnAbort<'_> {
    #[inline]
    fn record(&mut self, _sample: &Sample<'_>) {}

    #[inline]
    fn keep_going(&self) -> bool {
        !self.0.load(Ordering::Relaxed)
    }
}

/// Run `work` with the GIL released, checking for signals every [`POLL`]; on a signal whose
/// handler raises, set `abort`, wait for `work` to return, and return the exception.
pub fn run_interruptible<T: Send>(
    py: Python<'_>,
    abort: &AtomicBool,
    work: impl FnOnce() -> T + Send,
) -> PyResult<T> {
    // Set by the worker just before it wakes the caller: `is_finished` may still be false
    // then, and waiting on it could cost one more poll period.
    let done = AtomicBool::new(false);
    thread::scope(|scope| {
        let caller = thread::current();
        let done = &done;
        let worker = scope.spawn(move || {
            let out = work();
            done.store(true, Ordering::Release);
            caller.unpark();
            out
        });
        let mut raised = None;
        while !done.load(Ordering::Acquire) {
            // A spurious wake-up only means an early check.
            py.detach(|| thread::park_timeout(POLL));
            if raised.is_none() && !done.load(Ordering::Acquire) {
                if let Err(e) = py.check_signals() {
                    abort.store(true, Ordering::Relaxed);
                    raised = Some(e);
                }
            }
        }
        let out = py.detach(|| worker.join());
        match raised {
            Some(e) => Err(e),
            None => out.map_err(|_| internal_error("internal error: a worker thread panicked")),
        }
    })
}
