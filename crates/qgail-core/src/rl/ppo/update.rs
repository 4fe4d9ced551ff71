//! The one PPO update: `epochs` passes over minibatches of a [`Batch`], one backward pass and
//! one optimizer step (every parameter group with its own Adam and clipping) per minibatch.
//!
//! Conventions (the same for every algorithm built on it):
//! - minibatches as [`Minibatches`] says, advantages standardised as [`AdvNorm`] says;
//! - `approx_kl` is the mean of (r − 1) − log r over the samples of the *last* epoch run (the
//!   KL between the collecting policy and the updated one); with `target_kl > 0` the epochs
//!   stop after the first epoch whose mean exceeds it;
//! - `clip_fraction` is the fraction of samples of *all* epochs whose ratio left
//!   [1 − ε, 1 + ε]; the losses and the entropy are means over all minibatches;
//! - the gradient norm of every group is logged per minibatch step, before clipping
//!   ([`GroupNorms`]: mean, maximum and every step, the quantity of figures D2–D3);
//! - a non-finite loss or gradient stops the update before the optimizer step, so the
//!   parameters never become NaN ([`RlError::NonFinite`]).

use candle_core::{Device, Tensor};
use rand::seq::SliceRandom;
use serde::Serialize;

use super::batch::Batch;
use super::config::{AdvNorm, Minibatches, PpoConfig};
use super::loss::{ppo_loss, Minibatch};
use crate::nn::GroupOptimizer;
use crate::policy::Policy;
use crate::rl::critic::Critic;
use crate::rl::{NonFinite, RlError};
use crate::rng::Rng;

/// What PPO trains: the policy, the value network, and one optimizer over the policy's
/// groups and the value network's group.
pub struct Learner<'a> {
    pub policy: &'a dyn Policy,
    pub critic: &'a Critic,
    pub optimizer: &'a mut GroupOptimizer,
}

/// A parameter group's gradient norms (before clipping) over one update's minibatch steps.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct GroupNorms {
    pub name: String,
    pub mean: f64,
    pub max: f64,
    /// One value per minibatch step, in order.
    pub steps: Vec<f64>,
}

/// What one call to [`update`] measured.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct UpdateStats {
    pub policy_loss: f64,
    pub value_loss: f64,
    pub entropy: f64,
    pub approx_kl: f64,
    pub clip_fraction: f64,
    pub explained_variance: f64,
    pub grad_norms: Vec<GroupNorms>,
    pub minibatches: usize,
    /// Epochs run (fewer than `epochs` if `target_kl` stopped them).
    pub epochs: usize,
}

impl UpdateStats {
    /// The norms of group `name`, if it was stepped.
    pub fn group(&self, name: &str) -> Option<&GroupNorms> {
        self.grad_norms.iter().find(|g| g.name == name)
    }
}

/// Standardise `x` in place (sample standard deviation, + 1e-8); one value is left as it is.
fn standardise(x: &mut [f32]) {
    if x.len() < 2 {
        return;
    }
    let n = x.len() as f64;
    let m = x.iter().map(|&a| a as f64).sum::<f64>() / n;
    let var = x.iter().map(|&a| (a as f64 - m).powi(2)).sum::<f64>() / (n - 1.0);
    let s = var.sqrt() + 1e-8;
    x.iter_mut().for_each(|a| *a = ((*a as f64 - m) / s) as f32);
}

/// The index sets of one epoch's minibatches.
fn minibatches(batch: &Batch, cfg: &PpoConfig, rng: &mut Rng) -> Vec<Vec<usize>> {
    let n = batch.len();
    match cfg.minibatches {
        Minibatches::Shuffled => {
            let mut order: Vec<usize> = (0..n).collect();
            order.shuffle(rng);
            order
                .chunks(cfg.minibatch_size.min(n).max(1))
                .map(<[usize]>::to_vec)
                .collect()
        }
        Minibatches::PerEnv => {
            let e = batch.num_envs;
            let mut copies: Vec<usize> = (0..e).collect();
            copies.shuffle(rng);
            copies
                .into_iter()
                .map(|i| (i..n).step_by(e).collect())
                .collect()
        }
    }
}

fn minibatch(
    batch: &Batch,
    adv: &[f32],
    idx: &[usize],
    cfg: &PpoConfig,
    dev: &Device,
) -> candle_core::Result<Minibatch> {
    let d = batch.obs_dim;
    let b = idx.len();
    let obs: Vec<f32> = idx
        .iter()
        .flat_map(|&k| batch.observations[k * d..(k + 1) * d].iter().copied())
        .collect();
    let pick = |v: &[f32]| idx.iter().map(|&k| v[k]).collect::<Vec<f32>>();
    let mut a = pick(adv);
    if cfg.norm_adv == AdvNorm::Minibatch {
        standardise(&mut a);
    }
    Ok(Minibatch {
        obs: Tensor::from_vec(obs, (b, d), dev)?,
        actions: batch.actions.select(idx).to_tensor(dev)?,
        old_log_probs: Tensor::from_vec(pick(&batch.log_probs), b, dev)?,
        advantages: Tensor::from_vec(a, b, dev)?,
        returns: Tensor::from_vec(pick(&batch.returns), b, dev)?,
        old_values: Tensor::from_vec(pick(&batch.values), b, dev)?,
    })
}

/// `cfg.epochs` passes over `batch` (see the module docs). `clip_coef` is the current ε
/// (possibly annealed); with `train_policy = false` only the value network learns.
pub fn update(
    learner: &mut Learner<'_>,
    batch: &Batch,
    cfg: &PpoConfig,
    clip_coef: f64,
    train_policy: bool,
    rng: &mut Rng,
) -> Result<UpdateStats, RlError> {
    let dev = Device::Cpu;
    // Advantages and returns are built from the critic's estimates: a non-finite one means the
    // value network diverged, which would otherwise surface as a non-finite *policy* loss.
    if !(batch
        .values
        .iter()
        .chain(&batch.advantages)
        .all(|v| v.is_finite()))
    {
        return Err(RlError::NonFinite {
            site: NonFinite::ValueEstimate,
        });
    }
    let mut adv = batch.advantages.clone();
    if cfg.norm_adv == AdvNorm::Batch {
        standardise(&mut adv);
    }
    let mut stats = UpdateStats {
        explained_variance: batch.explained_variance(),
        ..Default::default()
    };
    let (mut sums, mut clipped, mut seen) = ([0f64; 3], 0usize, 0usize);
    for epoch in 0..cfg.epochs {
        let (mut kl_sum, mut count) = (0f64, 0usize);
        for idx in minibatches(batch, cfg, rng) {
            let mb = minibatch(batch, &adv, &idx, cfg, &dev)?;
            let loss = ppo_loss(
                learner.policy,
                learner.critic,
                &mb,
                cfg,
                clip_coef,
                train_policy,
            )?;
            for (site, v) in [
                (NonFinite::PolicyLoss, loss.policy_loss),
                (NonFinite::ValueLoss, loss.value_loss),
                (NonFinite::Entropy, loss.entropy),
            ] {
                if !v.is_finite() {
                    return Err(RlError::NonFinite { site });
                }
            }
            let grads = loss.total.backward()?;
            if let Some(group) = learner.optimizer.non_finite_group(&grads)? {
                return Err(RlError::NonFinite {
                    site: NonFinite::Gradient { group },
                });
            }
            let group_stats = learner.optimizer.step(&grads)?;
            if stats.grad_norms.is_empty() {
                stats.grad_norms = group_stats
                    .iter()
                    .map(|g| GroupNorms {
                        name: g.name.clone(),
                        ..Default::default()
                    })
                    .collect();
            }
            for (acc, g) in stats.grad_norms.iter_mut().zip(&group_stats) {
                acc.steps.push(g.grad_norm);
            }
            for (s, x) in sums
                .iter_mut()
                .zip([loss.policy_loss, loss.value_loss, loss.entropy])
            {
                *s += x;
            }
            kl_sum += loss.kl_sum;
            clipped += loss.clipped;
            count += idx.len();
            stats.minibatches += 1;
        }
        seen += count;
        stats.epochs = epoch + 1;
        stats.approx_kl = kl_sum / count.max(1) as f64;
        if cfg.target_kl > 0.0 && stats.approx_kl > cfg.target_kl {
            break;
        }
    }
    let m = stats.minibatches.max(1) as f64;
    stats.policy_loss = sums[0] / m;
    stats.value_loss = sums[1] / m;
    stats.entropy = sums[2] / m;
    stats.clip_fraction = clipped as f64 / seen.max(1) as f64;
    for g in &mut stats.grad_norms {
        g.mean = g.steps.iter().sum::<f64>() / g.steps.len().max(1) as f64;
        g.max = g.steps.iter().copied().fold(0.0, f64::max);
    }
    Ok(stats)
}
