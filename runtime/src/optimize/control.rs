//! A handle shared between a running [`Planner`](super::Planner) and its caller: a cancellation
//! token (Ctrl-C, a GUI's stop button) and the progress the caller may display.
//!
//! Everything is atomics, so a signal handler or a progress thread reads and writes it without
//! locks while the planner's workers run.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};

/// Cancellation and progress of one planning call. `Default` is "not cancelled, nothing yet".
#[derive(Debug)]
pub struct Control {
    /// Shared, so that a signal handler can set it ([`cancel_flag`](Self::cancel_flag)).
    cancelled: Arc<AtomicBool>,
    /// f64 bits of the best exact ρ(φ_s) seen on any iterate of any start (NaN: none yet).
    best_strict: AtomicU64,
    starts_done: AtomicUsize,
    starts_begun: AtomicUsize,
    iterations: AtomicUsize,
    /// Someone shows [`best_strict`](Self::best_strict): Boolean mode then measures the exact
    /// value of every iterate, not only the sign.
    watched: AtomicBool,
}

impl Default for Control {
    fn default() -> Self {
        Self {
            cancelled: Arc::new(AtomicBool::new(false)),
            best_strict: AtomicU64::new(f64::NAN.to_bits()),
            starts_done: AtomicUsize::new(0),
            starts_begun: AtomicUsize::new(0),
            iterations: AtomicUsize::new(0),
            watched: AtomicBool::new(false),
        }
    }
}

impl Control {
    /// Not cancelled, no progress yet (the same as `Default`).
    pub fn new() -> Self {
        Self::default()
    }

    /// Asks the planner to stop: every start ends at its current iterate, and the call returns
    /// the best plan so far with status [`Interrupted`](super::Status::Interrupted).
    pub fn cancel(&self) {
        self.cancelled.store(true, Ordering::Relaxed);
    }
    /// The flag [`cancel`](Self::cancel) sets: setting it to `true` cancels, as `cancel` does.
    /// For a signal handler that may only store to an atomic (no thread to call `cancel` from).
    pub fn cancel_flag(&self) -> Arc<AtomicBool> {
        Arc::clone(&self.cancelled)
    }
    /// Whether [`cancel`](Self::cancel) was called.
    pub fn is_cancelled(&self) -> bool {
        self.cancelled.load(Ordering::Relaxed)
    }

    /// Asks for [`best_strict`](Self::best_strict) to follow every iterate from now on. Until
    /// then a Boolean run records only the iterates that certify: the certificate test needs
    /// the sign alone, and stops at the first conjunct that is not positive.
    pub fn watch(&self) {
        self.watched.store(true, Ordering::Relaxed);
    }
    pub(crate) fn is_watched(&self) -> bool {
        self.watched.load(Ordering::Relaxed)
    }

    /// The best exact ρ(φ_s) measured so far, if any.
    pub fn best_strict(&self) -> Option<f64> {
        let v = f64::from_bits(self.best_strict.load(Ordering::Relaxed));
        (!v.is_nan()).then_some(v)
    }
    /// Starts finished and started so far (retries included).
    pub fn starts(&self) -> (usize, usize) {
        (
            self.starts_done.load(Ordering::Relaxed),
            self.starts_begun.load(Ordering::Relaxed),
        )
    }
    /// SQP iterations over all starts so far.
    pub fn iterations(&self) -> usize {
        self.iterations.load(Ordering::Relaxed)
    }

    pub(crate) fn record_strict(&self, v: f64) {
        if v.is_nan() {
            return;
        }
        let mut cur = self.best_strict.load(Ordering::Relaxed);
        loop {
            let c = f64::from_bits(cur);
            if !c.is_nan() && c >= v {
                return;
            }
            match self
                .best_strict
                .compare_exchange_weak(cur, v.to_bits(), Ordering::Relaxed, Ordering::Relaxed)
            {
                Ok(_) => return,
                Err(now) => cur = now,
            }
        }
    }
    pub(crate) fn start_begun(&self) {
        self.starts_begun.fetch_add(1, Ordering::Relaxed);
    }
    pub(crate) fn start_done(&self) {
        self.starts_done.fetch_add(1, Ordering::Relaxed);
    }
    pub(crate) fn iteration(&self) {
        self.iterations.fetch_add(1, Ordering::Relaxed);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn best_strict_keeps_the_maximum() {
        let c = Control::new();
        assert_eq!(c.best_strict(), None);
        c.record_strict(-0.5);
        c.record_strict(0.2);
        c.record_strict(0.1);
        c.record_strict(f64::NAN);
        assert_eq!(c.best_strict(), Some(0.2));
        assert!(!c.is_cancelled());
        c.cancel();
        assert!(c.is_cancelled());
    }
}
