//! Stopping a run from another thread.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

/// A flag that asks runs to stop, shared between the thread that runs and the one that cancels
/// (a Ctrl-C handler, a web request, a Python `KeyboardInterrupt`).
///
/// Clones share one flag. Integrators poll it every few thousand steps (fewer for large
/// bodies) or every event-driven span, so that a cancel takes effect within a few milliseconds
/// of work; the run then ends with [`Termination::Cancelled`](crate::Termination::Cancelled),
/// keeping the state it reached and the ledger so far. A run without a token is never polled
/// (and its results are the same, bit for bit, as with a token that is never set).
#[derive(Debug, Clone, Default)]
pub struct Cancel(Arc<AtomicBool>);

impl Cancel {
    /// A token that is not set.
    pub fn new() -> Self {
        Self::default()
    }

    /// Asks every run holding a clone of this token to stop.
    pub fn cancel(&self) {
        self.0.store(true, Ordering::Relaxed);
    }

    /// Whether [`cancel`](Self::cancel) has been called.
    #[inline]
    pub fn is_cancelled(&self) -> bool {
        self.0.load(Ordering::Relaxed)
    }
}

/// Steps between two looks at the token for a body of `nodes` nodes: about 2¹⁶ node-steps
/// (well under a millisecond), at most 4096 steps.
pub(crate) fn poll_interval(nodes: usize) -> u64 {
    ((1usize << 16) / nodes.max(1)).clamp(1, 4096) as u64
}
