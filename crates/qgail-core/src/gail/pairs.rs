//! State–action pairs as the discriminator sees them (eq 10's input Cat(s, a)): the policy's
//! from a rollout, the expert's from demonstrations, and the absorbing pairs that follow true
//! terminations when absorbing states are on.

use crate::envs::{Action, Space};
use crate::rl::ppo::Rollout;

/// State–action pairs in D's input encoding (row-major).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Pairs {
    pub obs_dim: usize,
    pub act_dim: usize,
    /// `[len, obs_dim]`.
    pub obs: Vec<f32>,
    /// `[len, act_dim]`: one-hot for discrete actions.
    pub act: Vec<f32>,
    /// 1 for an absorbing-state pair, 0 otherwise.
    pub absorbing: Vec<f32>,
}

impl Pairs {
    pub fn new(obs_dim: usize, act_dim: usize) -> Self {
        Self {
            obs_dim,
            act_dim,
            ..Default::default()
        }
    }

    pub fn len(&self) -> usize {
        self.absorbing.len()
    }

    pub fn is_empty(&self) -> bool {
        self.absorbing.is_empty()
    }

    /// Append an ordinary pair; `action` is encoded for `space`.
    pub fn push(&mut self, obs: &[f64], action: &Action, space: &Space) {
        debug_assert_eq!(obs.len(), self.obs_dim);
        self.obs.extend(obs.iter().map(|&x| x as f32));
        encode_action(action, space, &mut self.act);
        self.absorbing.push(0.0);
    }

    /// Append the absorbing-state pair (zero observation and action, flag 1) that follows a
    /// true termination.
    pub fn push_absorbing(&mut self) {
        self.obs.extend(std::iter::repeat_n(0.0, self.obs_dim));
        self.act.extend(std::iter::repeat_n(0.0, self.act_dim));
        self.absorbing.push(1.0);
    }

    /// The rollout's pairs in time-major order; with `absorbing`, an absorbing pair after
    /// every step that truly terminated (not after a time-limit truncation).
    pub fn from_rollout(rollout: &Rollout, space: &Space, absorbing: bool) -> Self {
        let mut p = Self::new(rollout.obs_dim, space.dim());
        for k in 0..rollout.len() {
            p.push_f32(rollout.observation(k), &rollout.actions.action(k), space);
            if absorbing && rollout.terminated[k] {
                p.push_absorbing();
            }
        }
        p
    }

    /// [`Pairs::push`] for an f32 observation.
    fn push_f32(&mut self, obs: &[f32], action: &Action, space: &Space) {
        self.obs.extend_from_slice(obs);
        encode_action(action, space, &mut self.act);
        self.absorbing.push(0.0);
    }

    /// Number of absorbing pairs.
    pub fn num_absorbing(&self) -> usize {
        self.absorbing.iter().filter(|&&f| f > 0.5).count()
    }

    /// Mean and standard deviation of each observation column over the non-absorbing pairs
    /// (a standard deviation below 1e-6 is replaced by 1): D's input normalisation.
    pub fn obs_stats(&self) -> (Vec<f32>, Vec<f32>) {
        let d = self.obs_dim;
        let (mut sum, mut sq, mut n) = (vec![0f64; d], vec![0f64; d], 0f64);
        for i in (0..self.len()).filter(|&i| self.absorbing[i] <= 0.5) {
            n += 1.0;
            for j in 0..d {
                let v = self.obs[i * d + j] as f64;
                sum[j] += v;
                sq[j] += v * v;
            }
        }
        let n = n.max(1.0);
        let mean: Vec<f64> = sum.iter().map(|s| s / n).collect();
        let std = sq.iter().zip(&mean).map(|(s, m)| {
            let s = (s / n - m * m).max(0.0).sqrt();
            if s < 1e-6 {
                1.0
            } else {
                s as f32
            }
        });
        (mean.iter().map(|&m| m as f32).collect(), std.collect())
    }
}

/// Append the encoding of `action` (one-hot for a discrete space) to `out`.
pub fn encode_action(action: &Action, space: &Space, out: &mut Vec<f32>) {
    match (action, space) {
        (Action::Discrete(a), Space::Discrete { n }) => {
            out.extend((0..*n).map(|i| if i == *a { 1.0 } else { 0.0 }));
        }
        (Action::Continuous(v), _) => out.extend(v.iter().map(|&x| x as f32)),
        (Action::Discrete(a), Space::Box { .. }) => out.push(*a as f32),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rl::ppo::RolloutActions;

    #[test]
    fn rollout_pairs_are_one_hot_with_absorbing_pairs_after_terminations() {
        let r = Rollout {
            num_steps: 2,
            num_envs: 1,
            obs_dim: 1,
            observations: vec![0.5, -0.5],
            actions: RolloutActions::Discrete(vec![1, 0]),
            rewards: vec![0.0; 2],
            terminated: vec![true, false],
            truncated: vec![false, true],
            values: vec![0.0; 2],
            next_values: vec![0.0; 2],
            log_probs: vec![0.0; 2],
            infos: vec![Default::default(); 2],
            episodes: vec![],
        };
        let space = Space::Discrete { n: 2 };
        let p = Pairs::from_rollout(&r, &space, true);
        assert_eq!(
            p.len(),
            3,
            "one absorbing pair after the termination, none after truncation"
        );
        assert_eq!(p.obs, vec![0.5, 0.0, -0.5]);
        assert_eq!(p.act, vec![0.0, 1.0, 0.0, 0.0, 1.0, 0.0]);
        assert_eq!(p.absorbing, vec![0.0, 1.0, 0.0]);
        assert_eq!(Pairs::from_rollout(&r, &space, false).len(), 2);
    }
}
