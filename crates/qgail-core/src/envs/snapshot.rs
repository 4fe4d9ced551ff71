//! Snapshots: an environment's exact position inside an episode (its state, step counter
//! and RNG), so a checkpoint resumes a run exactly where it stopped instead of starting new
//! episodes (a resumed run writes the same metrics as an uninterrupted one).

use serde::{Deserialize, Serialize};

use super::{EnvError, EpisodeClock};
use crate::rng::{Rng, RngState};

/// Everything an environment's next steps depend on. The layout of `state` and `extra` is
/// the environment's own; `id` guards against restoring into another task.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EnvSnapshot {
    pub id: String,
    /// The internal state in full precision (empty before the first reset).
    pub state: Vec<f64>,
    /// Steps taken in the current episode.
    pub elapsed: usize,
    /// An episode has been started by `reset`.
    pub started: bool,
    /// The current episode has ended (terminated or truncated).
    pub finished: bool,
    /// The environment's RNG, if it has one.
    pub rng: Option<RngState>,
    /// Further numbers the environment needs (e.g. the sensor's last QFI).
    pub extra: Vec<f64>,
    /// The state of an environment that serialises itself (a Python environment's pickle,
    /// in hex); empty for qgail's own environments.
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub opaque: String,
}

impl EnvSnapshot {
    /// Check `id` and the state length; the error names the environment.
    pub fn check(&self, id: &str, state_len: &[usize]) -> Result<(), EnvError> {
        let bad = |reason: String| EnvError::InvalidState {
            env: id.to_string(),
            reason,
        };
        if self.id != id {
            return Err(bad(format!("the snapshot is of `{}`", self.id)));
        }
        if !state_len.contains(&self.state.len()) {
            return Err(bad(format!(
                "the snapshot's state has {} components, expected {:?}",
                self.state.len(),
                state_len
            )));
        }
        if let Some(i) = self.state.iter().position(|x| !x.is_finite()) {
            return Err(bad(format!("snapshot state component {i} is not finite")));
        }
        Ok(())
    }
}

/// The snapshot of a classic-control environment (state array, clock, RNG).
pub(crate) fn classic(id: &str, state: &[f64], clock: &EpisodeClock, rng: &Rng) -> EnvSnapshot {
    EnvSnapshot {
        id: id.to_string(),
        state: state.to_vec(),
        elapsed: clock.elapsed,
        started: clock.started,
        finished: clock.finished,
        rng: Some(RngState::of(rng)),
        extra: Vec::new(),
        opaque: String::new(),
    }
}

/// Restore what [`classic`] saved into `state`, `clock` and `rng`.
pub(crate) fn restore_classic(
    s: &EnvSnapshot,
    id: &str,
    state: &mut [f64],
    clock: &mut EpisodeClock,
    rng: &mut Rng,
) -> Result<(), EnvError> {
    s.check(id, &[state.len()])?;
    let Some(r) = &s.rng else {
        return Err(EnvError::InvalidState {
            env: id.to_string(),
            reason: "the snapshot has no RNG state".into(),
        });
    };
    *rng = r.to_rng().map_err(|reason| EnvError::InvalidState {
        env: id.to_string(),
        reason,
    })?;
    state.copy_from_slice(&s.state);
    clock.elapsed = s.elapsed;
    clock.started = s.started;
    clock.finished = s.finished;
    Ok(())
}

#[cfg(test)]
mod tests {
    use crate::envs::{Action, Env};

    /// Step every registered environment a while, snapshot it, step both the original and
    /// a restored fresh copy with the same actions: identical steps, resets included.
    #[test]
    fn restored_environments_continue_identically() {
        for id in crate::tasks::ids() {
            let mut env = crate::tasks::make(id).unwrap();
            let action = |t: usize| match env_action_space(id) {
                None => Action::Discrete(t % 2),
                Some(d) => Action::Continuous(vec![(t as f64 * 0.7).sin(); d]),
            };
            env.reset(Some(5)).unwrap();
            let advance = |env: &mut Box<dyn Env>, t: usize| {
                let s = env.step(&action(t)).unwrap();
                if s.terminated || s.truncated {
                    env.reset(None).unwrap();
                }
                s
            };
            for t in 0..37 {
                advance(&mut env, t);
            }
            let snap = env.snapshot().unwrap();
            let text = serde_json::to_string(&snap).unwrap();
            let mut copy = crate::tasks::make(id).unwrap();
            copy.restore(&serde_json::from_str(&text).unwrap()).unwrap();
            for t in 37..700 {
                assert_eq!(advance(&mut env, t), advance(&mut copy, t), "{id} step {t}");
            }
            let mut other = crate::tasks::make(if id == "CartPole-v1" {
                "Acrobot-v1"
            } else {
                "CartPole-v1"
            })
            .unwrap();
            assert!(
                other.restore(&snap).is_err(),
                "{id} restored into another task"
            );
        }
    }

    fn env_action_space(id: &str) -> Option<usize> {
        match crate::tasks::make(id).unwrap().action_space() {
            crate::envs::Space::Discrete { .. } => None,
            crate::envs::Space::Box { low, .. } => Some(low.len()),
        }
    }
}
