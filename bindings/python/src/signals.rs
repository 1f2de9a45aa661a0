//! Long native calls under Ctrl-C: the work runs on a thread of its own
//! and the calling thread, which alone receives signals, watches for them.

use crate::errors::{class, raise};
use pyo3::prelude::*;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// Runs `work` on a thread of its own while the calling thread, the GIL
/// released, looks for signals every 20 ms: Ctrl-C raises at once, sets
/// `stop` (the engine's interrupt, asked between iterations and phases) and
/// leaves the worker to end on its own. Signals reach Python only on the
/// main thread, so the watching is done there and not in the engine.
pub fn watching_signals<T: Send + 'static>(
    py: Python<'_>,
    stop: Option<Arc<AtomicBool>>,
    work: impl FnOnce() -> T + Send + 'static,
) -> PyResult<T> {
    // The worker's result, None until it is done; a panic in the worker
    // leaves `Gone` so that the wait ends.
    enum Slot<T> {
        Pending,
        Done(T),
        Gone,
    }
    struct Mark<T>(Arc<(std::sync::Mutex<Slot<T>>, std::sync::Condvar)>);
    impl<T> Drop for Mark<T> {
        fn drop(&mut self) {
            if let Ok(mut s) = self.0 .0.lock() {
                if matches!(*s, Slot::Pending) {
                    *s = Slot::Gone;
                }
            }
            self.0 .1.notify_all();
        }
    }
    let shared = Arc::new((std::sync::Mutex::new(Slot::Pending), std::sync::Condvar::new()));
    let mark = Mark(Arc::clone(&shared));
    std::thread::Builder::new()
        .name("colinear-adjust".into())
        .spawn(move || {
            let v = work();
            if let Ok(mut s) = mark.0 .0.lock() {
                *s = Slot::Done(v);
            }
        })
        .map_err(|e| raise::<class::InternalError>(py, format!("cannot start a thread: {e}"), &[]))?;
    loop {
        let waited = {
            let shared = Arc::clone(&shared);
            py.detach(move || {
                let (lock, cv) = &*shared;
                let Ok(guard) = lock.lock() else {
                    return Some(Slot::Gone);
                };
                let Ok((mut guard, _)) = cv.wait_timeout_while(guard, std::time::Duration::from_millis(20), |s| {
                    matches!(s, Slot::Pending)
                }) else {
                    return Some(Slot::Gone);
                };
                match std::mem::replace(&mut *guard, Slot::Pending) {
                    Slot::Pending => None,
                    done => Some(done),
                }
            })
        };
        match waited {
            Some(Slot::Done(v)) => return Ok(v),
            Some(_) => {
                return Err(raise::<class::InternalError>(
                    py,
                    "the adjustment's thread ended without a result (a panic in the core)".into(),
                    &[],
                ))
            }
            None => {
                if let Err(e) = py.check_signals() {
                    if let Some(s) = &stop {
                        s.store(true, Ordering::Relaxed);
                    }
                    return Err(e);
                }
            }
        }
    }
}
