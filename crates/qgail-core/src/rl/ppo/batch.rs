//! A rollout turned into PPO's training data: advantages and returns by GAE (eq 16).

use super::gae::gae;
use super::rollout::{Rollout, RolloutActions};

/// What [`super::update`] trains on (time-major: element `t * num_envs + i`).
#[derive(Clone, Debug)]
pub struct Batch {
    pub num_envs: usize,
    pub obs_dim: usize,
    pub observations: Vec<f32>,
    pub actions: RolloutActions,
    /// log π_old(a_t|s_t).
    pub log_probs: Vec<f32>,
    /// Â_t of eq 16.
    pub advantages: Vec<f32>,
    /// R_t = Â_t + V(s_t), the value target of eq 17.
    pub returns: Vec<f32>,
    /// V(s_t) at collection time.
    pub values: Vec<f32>,
}

impl Batch {
    /// GAE over `rollout` with whatever rewards it now holds (the environment's, or GAIL's
    /// e_t). With `absorbing_value = Some(V_abs)` a terminated step bootstraps from the
    /// absorbing state's value instead of 0 (DAC, Kostrikov et al. 2019); truncated steps
    /// bootstrap from their final observation's value either way.
    pub fn from_rollout(
        rollout: &Rollout,
        gamma: f64,
        gae_lambda: f64,
        absorbing_value: Option<f32>,
    ) -> Self {
        let mut next_values = rollout.next_values.clone();
        if let Some(v_abs) = absorbing_value {
            for (nv, &t) in next_values.iter_mut().zip(&rollout.terminated) {
                if t {
                    *nv = v_abs;
                }
            }
        }
        let (advantages, returns) = gae(
            &rollout.rewards,
            &rollout.values,
            &next_values,
            &rollout.dones(),
            rollout.num_envs,
            gamma,
            gae_lambda,
        );
        Self {
            num_envs: rollout.num_envs,
            obs_dim: rollout.obs_dim,
            observations: rollout.observations.clone(),
            actions: rollout.actions.clone(),
            log_probs: rollout.log_probs.clone(),
            advantages,
            returns,
            values: rollout.values.clone(),
        }
    }

    pub fn len(&self) -> usize {
        self.log_probs.len()
    }

    pub fn is_empty(&self) -> bool {
        self.log_probs.is_empty()
    }

    /// 1 − Var[R − V] / Var[R] of the collection-time values (1 is perfect, ≤ 0 useless;
    /// NaN when the returns do not vary).
    pub fn explained_variance(&self) -> f64 {
        let var = |x: &[f64]| {
            let m = x.iter().sum::<f64>() / x.len().max(1) as f64;
            x.iter().map(|a| (a - m).powi(2)).sum::<f64>() / x.len().max(1) as f64
        };
        let r: Vec<f64> = self.returns.iter().map(|&r| r as f64).collect();
        let d: Vec<f64> = r
            .iter()
            .zip(&self.values)
            .map(|(r, &v)| r - v as f64)
            .collect();
        let var_r = var(&r);
        if var_r == 0.0 {
            return f64::NAN;
        }
        1.0 - var(&d) / var_r
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two copies, three steps. Copy 0 terminates at t = 0 and is truncated at t = 2; copy 1
    /// runs on and is bootstrapped at the end of the rollout.
    fn rollout() -> Rollout {
        Rollout {
            num_steps: 3,
            num_envs: 2,
            obs_dim: 1,
            observations: vec![0.0; 6],
            actions: RolloutActions::Discrete(vec![0; 6]),
            rewards: vec![1.0, 2.0, 1.0, 2.0, 1.0, 2.0],
            terminated: vec![true, false, false, false, false, false],
            truncated: vec![false, false, false, false, true, false],
            values: vec![0.5, 1.0, 1.5, 2.0, 2.5, 3.0],
            // t=0: copy 0 terminal → 0; copy 1 → V(s_1) of copy 1 = 2.0
            // t=1: V(s_2) = 2.5, 3.0; t=2: copy 0 truncated → V(final obs) = 7, copy 1 → V(s_3) = 4
            next_values: vec![0.0, 2.0, 2.5, 3.0, 7.0, 4.0],
            log_probs: vec![0.0; 6],
            infos: vec![Default::default(); 6],
            episodes: vec![],
        }
    }

    #[test]
    fn gae_with_termination_truncation_and_absorbing_state_by_hand() {
        // γ = 0.5, λ = 0.5 (γλ = 0.25).
        // Copy 0: t=2 truncated: δ = 1 + 0.5·7 − 2.5 = 2.0            → Â = 2.0
        //         t=1:           δ = 1 + 0.5·2.5 − 1.5 = 0.75, + 0.25·2 → Â = 1.25
        //         t=0 terminal:  δ = 1 + 0.5·0 − 0.5 = 0.5 (no carry)  → Â = 0.5
        // Copy 1: t=2:           δ = 2 + 0.5·4 − 3 = 1.0               → Â = 1.0
        //         t=1:           δ = 2 + 0.5·3 − 2 = 1.5, + 0.25·1     → Â = 1.75
        //         t=0:           δ = 2 + 0.5·2 − 1 = 2.0, + 0.25·1.75  → Â = 2.4375
        let b = Batch::from_rollout(&rollout(), 0.5, 0.5, None);
        let want = [0.5f32, 2.4375, 1.25, 1.75, 2.0, 1.0];
        assert_eq!(b.advantages, want);
        let ret: Vec<f32> = want.iter().zip(&b.values).map(|(a, v)| a + v).collect();
        assert_eq!(b.returns, ret);
        // With absorbing states (V_abs = 4) only the terminated step changes:
        // δ = 1 + 0.5·4 − 0.5 = 2.5; the truncated step still bootstraps from V(final) = 7.
        let b = Batch::from_rollout(&rollout(), 0.5, 0.5, Some(4.0));
        assert_eq!(b.advantages, [2.5f32, 2.4375, 1.25, 1.75, 2.0, 1.0]);
    }

    #[test]
    fn explained_variance_is_one_for_perfect_values() {
        let mut b = Batch::from_rollout(&rollout(), 0.5, 0.5, None);
        b.values = b.returns.clone();
        assert_eq!(b.explained_variance(), 1.0);
        b.returns = vec![1.0; 6];
        assert!(b.explained_variance().is_nan());
    }
}
