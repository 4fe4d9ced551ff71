//! Quantum resource accounting of a noisy run: the circuit executions and shots its noisy
//! circuit ops spent, training and evaluation apart, and the call counter every op call's
//! seed comes from (so a resumed run draws the same shots as an uninterrupted one).
//!
//! Training calls are numbered 0, 1, 2, … over the whole run; the calls of an evaluation
//! ([`Ledger::evaluating`]) are numbered afresh from 0 in a space of their own
//! (2⁶³ + k), so an evaluation's shots depend on its own episodes alone and a reopened run
//! replays its final evaluation exactly (`qgail eval --run`).
//!
//! What counts: one *circuit execution* is one circuit bound to one input row and run once
//! (each parameter-shifted copy is its own execution); its *shots* are `shots` per
//! measurement basis (qubit-wise commuting group of the observables' terms), 0 for exact
//! expectations. The exact density-matrix gradient ([`super::adjoint`]) is a simulator
//! shortcut no device can run: its backward sweep adds no executions, and counts apart
//! (`shortcut_circuits`) the executions the parameter-shift rule would have run for the
//! same gradient, so a study can charge a shortcut run what a device would have spent
//! ([`Spent::device_circuits`]).

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

use serde::{Deserialize, Serialize};

/// The counters as numbers (a checkpoint stores them; `summary.json` reports them).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Spent {
    /// Circuit executions while training (rollouts, the PPO update's forward and gradient).
    pub train_circuits: u64,
    /// Shots while training.
    pub train_shots: u64,
    /// Circuit executions of the evaluations (periodic and final).
    pub eval_circuits: u64,
    /// Shots of the evaluations.
    pub eval_shots: u64,
    /// Noisy-op calls so far: the index of the next call's seed.
    pub calls: u64,
    /// Executions the parameter-shift rule would have run for the gradients the exact
    /// density-matrix sweep computed instead (0 for a parameter-shift run, whose shifted
    /// circuits are in `train_circuits`).
    #[serde(default)]
    pub shortcut_circuits: u64,
}

impl Spent {
    /// Every execution a device would have run so far: training (with the executions the
    /// density-matrix shortcut replaced) and evaluations.
    pub fn device_circuits(&self) -> u64 {
        self.train_circuits + self.shortcut_circuits + self.eval_circuits
    }
}

/// Shared counters of one policy's noisy circuit (see the module docs).
#[derive(Debug, Default)]
pub struct Ledger {
    evaluating: AtomicBool,
    train_circuits: AtomicU64,
    train_shots: AtomicU64,
    eval_circuits: AtomicU64,
    eval_shots: AtomicU64,
    calls: AtomicU64,
    eval_calls: AtomicU64,
    shortcut_circuits: AtomicU64,
}

/// The first index of the evaluation calls' seeds.
const EVAL_CALLS: u64 = 1 << 63;

impl Ledger {
    pub fn new() -> Self {
        Self::default()
    }

    /// The index of this call's seed (0, 1, 2, … in call order; during an evaluation
    /// 2⁶³ + 0, 1, 2, … from its start).
    pub fn next_call(&self) -> u64 {
        if self.evaluating.load(Ordering::Relaxed) {
            EVAL_CALLS + self.eval_calls.fetch_add(1, Ordering::Relaxed)
        } else {
            self.calls.fetch_add(1, Ordering::Relaxed)
        }
    }

    /// Add `circuits` executions and `shots` shots to the current phase.
    pub fn add(&self, circuits: u64, shots: u64) {
        let (c, s) = if self.evaluating.load(Ordering::Relaxed) {
            (&self.eval_circuits, &self.eval_shots)
        } else {
            (&self.train_circuits, &self.train_shots)
        };
        c.fetch_add(circuits, Ordering::Relaxed);
        s.fetch_add(shots, Ordering::Relaxed);
    }

    /// Add `circuits` executions the parameter-shift rule would have run for a gradient the
    /// density-matrix sweep computed (module docs).
    pub fn add_shortcut(&self, circuits: u64) {
        self.shortcut_circuits
            .fetch_add(circuits, Ordering::Relaxed);
    }

    /// Run `f` with everything it spends counted as evaluation; the outermost call starts
    /// the evaluation seeds from 0.
    pub fn evaluating<T>(&self, f: impl FnOnce() -> T) -> T {
        if !self.evaluating.load(Ordering::Relaxed) {
            self.eval_calls.store(0, Ordering::Relaxed);
        }
        struct Restore<'a>(&'a AtomicBool, bool);
        impl Drop for Restore<'_> {
            fn drop(&mut self) {
                self.0.store(self.1, Ordering::Relaxed);
            }
        }
        let _r = Restore(
            &self.evaluating,
            self.evaluating.swap(true, Ordering::Relaxed),
        );
        f()
    }

    pub fn spent(&self) -> Spent {
        Spent {
            train_circuits: self.train_circuits.load(Ordering::Relaxed),
            train_shots: self.train_shots.load(Ordering::Relaxed),
            eval_circuits: self.eval_circuits.load(Ordering::Relaxed),
            eval_shots: self.eval_shots.load(Ordering::Relaxed),
            calls: self.calls.load(Ordering::Relaxed),
            shortcut_circuits: self.shortcut_circuits.load(Ordering::Relaxed),
        }
    }

    /// Continue from `s` (a resumed run).
    pub fn restore(&self, s: &Spent) {
        self.train_circuits
            .store(s.train_circuits, Ordering::Relaxed);
        self.train_shots.store(s.train_shots, Ordering::Relaxed);
        self.eval_circuits.store(s.eval_circuits, Ordering::Relaxed);
        self.eval_shots.store(s.eval_shots, Ordering::Relaxed);
        self.calls.store(s.calls, Ordering::Relaxed);
        self.shortcut_circuits
            .store(s.shortcut_circuits, Ordering::Relaxed);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn phases_are_counted_apart_and_restored() {
        let l = Ledger::new();
        l.add(3, 300);
        l.evaluating(|| l.add(2, 20));
        l.add(1, 0);
        l.add_shortcut(5);
        assert_eq!(l.next_call(), 0);
        // Evaluation calls restart at each evaluation and leave the training count alone.
        for _ in 0..2 {
            let idx: Vec<u64> = l.evaluating(|| (0..3).map(|_| l.next_call()).collect());
            assert_eq!(idx, [EVAL_CALLS, EVAL_CALLS + 1, EVAL_CALLS + 2]);
        }
        let s = l.spent();
        assert_eq!(
            (
                s.train_circuits,
                s.train_shots,
                s.eval_circuits,
                s.eval_shots
            ),
            (4, 300, 2, 20)
        );
        assert_eq!((s.shortcut_circuits, s.device_circuits()), (5, 11));
        let m = Ledger::new();
        m.restore(&s);
        assert_eq!(m.spent(), s);
        assert_eq!(m.next_call(), 1);
    }
}
