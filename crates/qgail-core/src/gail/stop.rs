//! Stopping a training run from outside it, between two iterations: a front end's callback
//! that asks to stop early, or Ctrl-C.
//!
//! A [`StopFlag`] is shared between the run and whoever may stop it (any thread). The run
//! looks at it after every iteration, once that iteration's metrics row is written:
//! - [`StopKind::Early`]: the run saves a checkpoint, evaluates the policy it has and writes
//!   its summary with `stopped_early` set. Stopping on what a run shows is not part of the
//!   reporting protocol (a reported run never stops on its return); the checkpoint lets the
//!   run be resumed to its full length.
//! - [`StopKind::Interrupt`]: the run saves a checkpoint and ends with [`Interrupted`] at
//!   once, without the final evaluation; resuming continues it exactly.

use std::sync::atomic::{AtomicU8, Ordering};
use std::sync::Arc;

/// How a run is asked to stop (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StopKind {
    Early,
    Interrupt,
}

/// A request to stop a run, shared by clones (see the module docs).
#[derive(Clone, Debug, Default)]
pub struct StopFlag(Arc<AtomicU8>);

const NONE: u8 = 0;
const EARLY: u8 = 1;
const INTERRUPT: u8 = 2;

impl StopFlag {
    pub fn new() -> Self {
        Self::default()
    }

    /// Ask the run to stop after its current iteration. An interrupt is never downgraded
    /// to an early stop by a later request.
    pub fn request(&self, kind: StopKind) {
        let v = match kind {
            StopKind::Early => EARLY,
            StopKind::Interrupt => INTERRUPT,
        };
        self.0.fetch_max(v, Ordering::SeqCst);
    }

    /// The stop asked for so far, if any.
    pub fn requested(&self) -> Option<StopKind> {
        match self.0.load(Ordering::SeqCst) {
            NONE => None,
            EARLY => Some(StopKind::Early),
            _ => Some(StopKind::Interrupt),
        }
    }
}

/// The error a run ends with when it was interrupted: its checkpoint is at `iteration`.
#[derive(Debug, thiserror::Error)]
#[error("training interrupted after iteration {iteration}; its checkpoint is saved, resume the run directory to continue it exactly")]
pub struct Interrupted {
    pub iteration: usize,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clones_share_the_request_and_an_interrupt_wins() {
        let flag = StopFlag::new();
        let other = flag.clone();
        assert_eq!(flag.requested(), None);
        other.request(StopKind::Early);
        assert_eq!(flag.requested(), Some(StopKind::Early));
        other.request(StopKind::Interrupt);
        flag.request(StopKind::Early);
        assert_eq!(flag.requested(), Some(StopKind::Interrupt));
    }
}
