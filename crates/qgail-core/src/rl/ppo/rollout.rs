//! Rollout buffer and collection over the vectorised environment.
//!
//! [`RolloutCollector::collect`] steps a [`VecEnv`] `num_steps` times with actions sampled
//! from any [`Policy`], keeping log π_old(a_t|s_t) (eq 11's denominator) of each sampled
//! action from the same distribution, then evaluates in one batch the values V(s_t) and the
//! bootstrap values V(s_{t+1}) that GAE (eq 16) needs.
//!
//! Layout is time-major: element `t * num_envs + i` is step `t` of copy `i`.
//! The environment rewards are stored in [`Rollout::rewards`]; GAIL overwrites them with
//! the discriminator reward before building the [`super::Batch`].
//!
//! The collector keeps each copy's episode running across calls; its
//! [`RolloutCollector::snapshot`] (environments, current observations, sampling RNG, step
//! count) lets a checkpoint resume the very same episodes.

use candle_core::{DType, Device, Tensor};
use serde::{Deserialize, Serialize};

use crate::envs::vec_env::{EpisodeStats, VecEnvSnapshot};
use crate::envs::{Action, StepInfo, VecEnv};
use crate::policy::{dist_for_inference, Policy};
use crate::rl::critic::Critic;
use crate::rl::RlError;
use crate::rng::{Rng, RngState};

/// The actions of a rollout, in the layout [`crate::policy::ActionDist::log_prob`] takes.
#[derive(Clone, Debug, PartialEq)]
pub enum RolloutActions {
    /// One index per step.
    Discrete(Vec<u32>),
    /// `dim` components per step, row-major.
    Continuous { dim: usize, data: Vec<f32> },
}

impl RolloutActions {
    /// Environment actions in this layout (all discrete or all continuous, as a policy's
    /// distribution samples them).
    pub fn from_actions(actions: &[Action]) -> Self {
        match actions.first() {
            Some(Action::Continuous(v)) => Self::Continuous {
                dim: v.len(),
                data: actions
                    .iter()
                    .flat_map(|a| match a {
                        Action::Continuous(v) => v.iter().map(|&x| x as f32).collect(),
                        Action::Discrete(i) => vec![*i as f32],
                    })
                    .collect(),
            },
            _ => Self::Discrete(
                actions
                    .iter()
                    .map(|a| match a {
                        Action::Discrete(i) => *i as u32,
                        Action::Continuous(_) => 0,
                    })
                    .collect(),
            ),
        }
    }

    /// Append `other`, which must be of the same kind and width (one distribution's samples).
    pub fn extend(&mut self, other: Self) {
        match (self, other) {
            (Self::Discrete(a), Self::Discrete(b)) => a.extend(b),
            (Self::Continuous { data: a, .. }, Self::Continuous { data: b, .. }) => a.extend(b),
            _ => unreachable!("one distribution samples one kind of action"),
        }
    }

    /// The actions as a tensor: `[B]` u32 or `[B, dim]` f32.
    pub fn to_tensor(&self, device: &Device) -> candle_core::Result<Tensor> {
        match self {
            Self::Discrete(a) => Tensor::from_slice(a, a.len(), device),
            Self::Continuous { dim, data } => {
                Tensor::from_slice(data, (data.len() / dim, *dim), device)
            }
        }
    }

    /// Rows `idx` only.
    pub fn select(&self, idx: &[usize]) -> Self {
        match self {
            Self::Discrete(a) => Self::Discrete(idx.iter().map(|&k| a[k]).collect()),
            Self::Continuous { dim, data } => Self::Continuous {
                dim: *dim,
                data: idx
                    .iter()
                    .flat_map(|&k| data[k * dim..(k + 1) * dim].iter().copied())
                    .collect(),
            },
        }
    }

    /// Step `k` as an environment action.
    pub fn action(&self, k: usize) -> Action {
        match self {
            Self::Discrete(a) => Action::Discrete(a[k] as usize),
            Self::Continuous { dim, data } => Action::Continuous(
                data[k * dim..(k + 1) * dim]
                    .iter()
                    .map(|&x| x as f64)
                    .collect(),
            ),
        }
    }
}

/// `num_steps × num_envs` transitions.
#[derive(Clone, Debug)]
pub struct Rollout {
    pub num_steps: usize,
    pub num_envs: usize,
    pub obs_dim: usize,
    /// s_t, row-major `[T·N, obs_dim]`.
    pub observations: Vec<f32>,
    pub actions: RolloutActions,
    /// Environment rewards (replace them for GAIL).
    pub rewards: Vec<f32>,
    pub terminated: Vec<bool>,
    pub truncated: Vec<bool>,
    /// V(s_t) under the critic at collection time.
    pub values: Vec<f32>,
    /// V(s_{t+1}) for bootstrapping: 0 after termination, V(final observation) after
    /// truncation, the next state's value otherwise.
    pub next_values: Vec<f32>,
    /// log π_old(a_t|s_t).
    pub log_probs: Vec<f32>,
    pub infos: Vec<StepInfo>,
    /// Episodes that ended during this rollout.
    pub episodes: Vec<EpisodeStats>,
}

impl Rollout {
    pub fn len(&self) -> usize {
        self.rewards.len()
    }
    pub fn is_empty(&self) -> bool {
        self.rewards.is_empty()
    }
    /// The episode ended at step k (terminated or truncated).
    pub fn dones(&self) -> Vec<bool> {
        self.terminated
            .iter()
            .zip(&self.truncated)
            .map(|(a, b)| *a || *b)
            .collect()
    }
    /// s_t for all steps as `[T·N, obs_dim]`.
    pub fn observations_tensor(&self, device: &Device) -> candle_core::Result<Tensor> {
        Tensor::from_slice(&self.observations, (self.len(), self.obs_dim), device)
    }
    /// Observation of step `k`.
    pub fn observation(&self, k: usize) -> &[f32] {
        &self.observations[k * self.obs_dim..(k + 1) * self.obs_dim]
    }
}

/// Where a [`RolloutCollector`] stands: everything its next rollout depends on.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CollectorSnapshot {
    pub envs: VecEnvSnapshot,
    pub observations: Vec<f64>,
    pub rng: RngState,
    pub env_steps: u64,
}

/// Collects rollouts from a [`VecEnv`], keeping each copy's episode running across calls.
pub struct RolloutCollector {
    venv: VecEnv,
    obs: Vec<f64>,
    rng: Rng,
    device: Device,
    env_steps: u64,
}

impl RolloutCollector {
    /// Reset `venv` with `seed`; actions are sampled from `rng`.
    pub fn new(mut venv: VecEnv, seed: u64, rng: Rng, device: &Device) -> Result<Self, RlError> {
        let obs = venv.reset(seed)?;
        Ok(Self {
            venv,
            obs,
            rng,
            device: device.clone(),
            env_steps: 0,
        })
    }

    /// The environments, current observations, sampling RNG and step count.
    pub fn snapshot(&self) -> Result<CollectorSnapshot, RlError> {
        Ok(CollectorSnapshot {
            envs: self.venv.snapshot()?,
            observations: self.obs.clone(),
            rng: RngState::of(&self.rng),
            env_steps: self.env_steps,
        })
    }

    /// Continue from a [`RolloutCollector::snapshot`] of a collector over the same task.
    pub fn restore(&mut self, s: &CollectorSnapshot) -> Result<(), RlError> {
        if s.observations.len() != self.obs.len() {
            return Err(RlError::config(
                "checkpoint",
                format!(
                    "the saved rollout state has {} observation values, the run needs {}",
                    s.observations.len(),
                    self.obs.len()
                ),
            ));
        }
        self.venv.restore(&s.envs)?;
        self.obs.clone_from(&s.observations);
        self.rng = s
            .rng
            .to_rng()
            .map_err(|e| RlError::config("checkpoint", e))?;
        self.env_steps = s.env_steps;
        Ok(())
    }

    pub fn venv(&self) -> &VecEnv {
        &self.venv
    }

    /// Environment steps taken so far (all copies).
    pub fn env_steps(&self) -> u64 {
        self.env_steps
    }

    /// Step every copy `num_steps` times with actions sampled from `policy`.
    pub fn collect(
        &mut self,
        policy: &dyn Policy,
        critic: &Critic,
        num_steps: usize,
    ) -> Result<Rollout, RlError> {
        let n = self.venv.num_envs();
        let d = self.venv.obs_dim();
        let total = num_steps * n;
        let mut observations = Vec::with_capacity(total * d);
        let mut all_actions: Option<RolloutActions> = None;
        let mut rewards = Vec::with_capacity(total);
        let mut terminated = Vec::with_capacity(total);
        let mut truncated = Vec::with_capacity(total);
        let mut infos = Vec::with_capacity(total);
        let mut log_probs = Vec::with_capacity(total);
        let mut episodes = Vec::new();
        // (step index k, final observation) of truncated episodes, for their bootstrap value.
        let mut finals: Vec<(usize, Vec<f64>)> = Vec::new();
        for t in 0..num_steps {
            if let Some(bad) = self.obs.iter().position(|x| !x.is_finite()) {
                return Err(RlError::Env(crate::envs::EnvError::InvalidState {
                    env: self.venv.id().to_string(),
                    reason: format!("observation component {} is {}", bad % d, self.obs[bad]),
                }));
            }
            let obs_f32: Vec<f32> = self.obs.iter().map(|&x| x as f32).collect();
            let obs_t = Tensor::from_slice(&obs_f32, (n, d), &self.device)?;
            let dist = dist_for_inference(policy, &obs_t)?;
            let actions = dist.sample(&mut self.rng)?;
            let taken = RolloutActions::from_actions(&actions);
            let lp = dist.log_prob(&taken.to_tensor(&self.device)?)?;
            log_probs.extend(lp.to_dtype(DType::F32)?.to_vec1::<f32>()?);
            match &mut all_actions {
                Some(a) => a.extend(taken),
                None => all_actions = Some(taken),
            }
            observations.extend(obs_f32);
            let step = self.venv.step(&actions)?;
            for i in 0..n {
                if step.truncated[i] && !step.terminated[i] {
                    if let Some(fin) = &step.final_observations[i] {
                        finals.push((t * n + i, fin.clone()));
                    }
                }
            }
            rewards.extend(step.rewards.iter().map(|&r| r as f32));
            terminated.extend(&step.terminated);
            truncated.extend(&step.truncated);
            infos.extend(step.infos);
            episodes.extend(step.episodes);
            self.obs = step.observations;
        }
        self.env_steps += total as u64;
        let actions = all_actions.unwrap_or(RolloutActions::Discrete(Vec::new()));

        // Batched evaluation of V(s_t), V(s_T) and the truncation bootstraps.
        let obs_all = Tensor::from_slice(&observations, (total, d), &self.device)?;
        let values = critic.values(&obs_all)?.detach().to_vec1::<f32>()?;
        let last_obs: Vec<f32> = self.obs.iter().map(|&x| x as f32).collect();
        let last_values = critic
            .values(&Tensor::from_slice(&last_obs, (n, d), &self.device)?)?
            .to_vec1::<f32>()?;
        let mut next_values = vec![0f32; total];
        for k in 0..total {
            let (t, i) = (k / n, k % n);
            next_values[k] = if terminated[k] || truncated[k] {
                0.0
            } else if t + 1 < num_steps {
                values[k + n]
            } else {
                last_values[i]
            };
        }
        if !finals.is_empty() {
            let flat: Vec<f32> = finals
                .iter()
                .flat_map(|(_, o)| o.iter().map(|&x| x as f32))
                .collect();
            let v = critic
                .values(&Tensor::from_slice(&flat, (finals.len(), d), &self.device)?)?
                .to_vec1::<f32>()?;
            for ((k, _), v) in finals.iter().zip(v) {
                next_values[*k] = v;
            }
        }
        Ok(Rollout {
            num_steps,
            num_envs: n,
            obs_dim: d,
            observations,
            actions,
            rewards,
            terminated,
            truncated,
            values,
            next_values,
            log_probs,
            infos,
            episodes,
        })
    }
}
