//! The discriminator D(s, a) = σ(MLP(Cat(s, a))) (eq 10) and the expert reward built from it.
//!
//! Convention of the paper (eq 9, 22): D is trained to output 1 on the *policy's* pairs and
//! 0 on the expert's, i.e. it maximises E_π[log D] + E_E[log(1 − D)]. With z the MLP's logit
//! (D = σ(z)) the binary cross-entropy it minimises is
//!
//! ```text
//! L(z) = mean_π softplus(−z) + mean_E softplus(z)
//! ```
//!
//! and the reward e_t is one of the variants of [`super::reward`].
//!
//! Discrete actions enter D one-hot; continuous actions as they are ([`Pairs`]). With
//! `absorbing = true` the input gets one more column, the absorbing-state flag (see
//! [`Pairs::push_absorbing`] and `algorithm.rs`).

use candle_core::{DType, Device, Result, Tensor};
use rand::Rng as _;
use rand_distr::{Distribution, StandardNormal};

use super::build;
use super::config::{DiscConfig, RewardKind};
use super::pairs::Pairs;
use super::reward::{reward_from_logit, softplus_t};
use crate::nn::{Adam, Mlp};
use crate::rl::{NonFinite, RlError};
use crate::rng::Rng;

/// What one discriminator update reports (metrics.csv columns).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DiscStats {
    /// BCE loss of the last step.
    pub loss: f64,
    /// Mean D on the expert's pairs (→ 0 when D wins).
    pub d_expert: f64,
    /// Mean D on the policy's pairs (→ 1 when D wins).
    pub d_policy: f64,
    /// Mean gradient norm of D's parameters over the iteration's steps (before clipping).
    pub grad_norm: f64,
    /// The largest of those norms.
    pub grad_norm_max: f64,
}

/// D(s, a) with its optimizer and input normalisation.
pub struct Discriminator {
    net: Mlp,
    pub opt: Adam,
    obs_dim: usize,
    act_dim: usize,
    absorbing: bool,
    obs_mean: Vec<f32>,
    obs_std: Vec<f32>,
    reward: RewardKind,
    logit_clip: f64,
    updates_per_iter: usize,
    batch_size: usize,
    input_noise: f64,
    dev: Device,
}

impl Discriminator {
    /// Build D for the given pair encoding; observation normalisation statistics come from
    /// the expert's (non-absorbing) pairs when `cfg.normalize_obs`.
    pub fn new(
        cfg: &DiscConfig,
        expert: &Pairs,
        rng: &mut Rng,
        dev: &Device,
    ) -> anyhow::Result<Self> {
        let (obs_dim, act_dim) = (expert.obs_dim, expert.act_dim);
        let in_dim = obs_dim + act_dim + usize::from(cfg.absorbing);
        // Output scale 0.1: D starts near ½.
        let net = build::mlp(in_dim, &cfg.hidden, 1, cfg.activation, 0.1, rng, dev)?;
        let opt = Adam::new(
            "disc",
            net.vars(),
            build::adam(cfg.lr, 0.0, 0.0, cfg.weight_decay),
        )?;
        let (mut obs_mean, mut obs_std) = (vec![0f32; obs_dim], vec![1f32; obs_dim]);
        if cfg.normalize_obs {
            (obs_mean, obs_std) = expert.obs_stats();
            if let Some(j) =
                (0..obs_dim).find(|&j| !(obs_mean[j].is_finite() && obs_std[j].is_finite()))
            {
                anyhow::bail!(crate::failure::BadInput(format!(
                    "the expert observations' column {j} has mean {} and standard deviation {}: an extreme value in the expert file overflows D's normalisation",
                    obs_mean[j],
                    obs_std[j]
                )));
            }
        }
        Ok(Self {
            net,
            opt,
            obs_dim,
            act_dim,
            absorbing: cfg.absorbing,
            obs_mean,
            obs_std,
            reward: cfg.reward,
            logit_clip: cfg.logit_clip,
            updates_per_iter: cfg.updates_per_iter,
            batch_size: cfg.batch_size,
            input_noise: cfg.input_noise,
            dev: dev.clone(),
        })
    }

    /// The network (for checkpoints and parameter counts).
    pub fn net(&self) -> &Mlp {
        &self.net
    }

    /// Input matrix `[len, in_dim]`: normalised observation, action encoding, absorbing flag.
    pub fn features(&self, pairs: &Pairs) -> Result<Tensor> {
        self.features_of(pairs, 0..pairs.len())
    }

    /// The rows `rows` of [`Discriminator::features`], in that order (each row the same
    /// arithmetic, so the same bits, as in the whole matrix).
    fn features_of(
        &self,
        pairs: &Pairs,
        rows: impl ExactSizeIterator<Item = usize>,
    ) -> Result<Tensor> {
        if pairs.obs_dim != self.obs_dim || pairs.act_dim != self.act_dim {
            candle_core::bail!(
                "pairs have obs/act dims {}/{}, the discriminator expects {}/{}",
                pairs.obs_dim,
                pairs.act_dim,
                self.obs_dim,
                self.act_dim
            );
        }
        let width = self.obs_dim + self.act_dim + usize::from(self.absorbing);
        let n = rows.len();
        let mut x = Vec::with_capacity(n * width);
        for i in rows {
            let absorbing = pairs.absorbing[i] > 0.5;
            for j in 0..self.obs_dim {
                let v = pairs.obs[i * self.obs_dim + j];
                x.push(if absorbing {
                    0.0
                } else {
                    (v - self.obs_mean[j]) / self.obs_std[j]
                });
            }
            x.extend_from_slice(&pairs.act[i * self.act_dim..(i + 1) * self.act_dim]);
            if self.absorbing {
                x.push(pairs.absorbing[i]);
            }
        }
        Tensor::from_vec(x, (n, width), &self.dev)
    }

    /// Logits z = logit D for a feature matrix, shape `[N]`.
    pub fn logits(&self, x: &Tensor) -> Result<Tensor> {
        self.net.forward(x)?.squeeze(1)
    }

    /// BCE loss (eq 22 negated) and the mean D on each side.
    pub fn loss(&self, policy_x: &Tensor, expert_x: &Tensor) -> Result<(Tensor, f64, f64)> {
        let zp = self.logits(policy_x)?;
        let ze = self.logits(expert_x)?;
        let loss = (softplus_t(&zp.neg()?)?.mean_all()? + softplus_t(&ze)?.mean_all()?)?;
        let mean_d = |z: &Tensor| -> Result<f64> {
            candle_nn::ops::sigmoid(&z.detach())?
                .mean_all()?
                .to_dtype(DType::F64)?
                .to_scalar::<f64>()
        };
        Ok((loss, mean_d(&zp)?, mean_d(&ze)?))
    }

    /// `updates_per_iter` Adam steps on minibatches of `batch_size` pairs drawn (with
    /// replacement) from each side (Algorithm 1, line 3). A non-finite loss or gradient stops
    /// before the step ([`RlError::NonFinite`]).
    pub fn update(
        &mut self,
        policy: &Pairs,
        expert: &Pairs,
        rng: &mut Rng,
    ) -> std::result::Result<DiscStats, RlError> {
        let mut stats = DiscStats::default();
        let mut norm_sum = 0.0;
        for _ in 0..self.updates_per_iter {
            // Only the sampled rows' features are formed (the expert has tens of thousands).
            let pi = sample_idx(policy.len(), self.batch_size, rng);
            let ei = sample_idx(expert.len(), self.batch_size, rng);
            let pb = self.with_noise(self.features_of(policy, pi.into_iter())?, rng)?;
            let eb = self.with_noise(self.features_of(expert, ei.into_iter())?, rng)?;
            let (loss, d_policy, d_expert) = self.loss(&pb, &eb)?;
            let loss_value = loss.to_dtype(DType::F64)?.to_scalar::<f64>()?;
            if !loss_value.is_finite() {
                return Err(RlError::NonFinite {
                    site: NonFinite::DiscriminatorLoss,
                });
            }
            let grads = loss.backward()?;
            if !crate::nn::optim::grad_norm(&grads, self.opt.vars())?.is_finite() {
                return Err(RlError::NonFinite {
                    site: NonFinite::DiscriminatorGradient,
                });
            }
            let grad_norm = self.opt.step(&grads)?.grad_norm;
            norm_sum += grad_norm;
            stats = DiscStats {
                loss: loss_value,
                d_expert,
                d_policy,
                grad_norm: norm_sum,
                grad_norm_max: stats.grad_norm_max.max(grad_norm),
            };
        }
        stats.grad_norm = norm_sum / self.updates_per_iter.max(1) as f64;
        Ok(stats)
    }

    /// `x` + N(0, `input_noise`²) in every entry (instance noise); `x` itself, drawing
    /// nothing from `rng`, when it is off.
    fn with_noise(&self, x: Tensor, rng: &mut Rng) -> Result<Tensor> {
        if self.input_noise == 0.0 {
            return Ok(x);
        }
        let sigma = self.input_noise;
        let n: Vec<f32> = (0..x.elem_count())
            .map(|_| {
                let z: f64 = StandardNormal.sample(rng);
                (sigma * z) as f32
            })
            .collect();
        let noise = Tensor::from_vec(n, x.shape(), &self.dev)?;
        x + noise
    }

    /// Expert reward e_t for each pair.
    pub fn reward(&self, pairs: &Pairs) -> Result<Vec<f32>> {
        if pairs.is_empty() {
            return Ok(Vec::new());
        }
        let z = self
            .logits(&self.features(pairs)?)?
            .to_dtype(DType::F64)?
            .to_vec1::<f64>()?;
        let c = self.logit_clip;
        Ok(z.into_iter()
            .map(|z| {
                let z = if c > 0.0 { z.clamp(-c, c) } else { z };
                reward_from_logit(self.reward, z) as f32
            })
            .collect())
    }

    /// Reward of the absorbing state (only meaningful with `absorbing = true`).
    pub fn absorbing_reward(&self) -> Result<f32> {
        let mut p = Pairs::new(self.obs_dim, self.act_dim);
        p.push_absorbing();
        Ok(self.reward(&p)?[0])
    }

    /// Normalisation statistics (saved in checkpoints so evaluation of rewards is reproducible).
    pub fn obs_stats(&self) -> (&[f32], &[f32]) {
        (&self.obs_mean, &self.obs_std)
    }

    /// Restore normalisation statistics from a checkpoint.
    pub fn set_obs_stats(&mut self, mean: Vec<f32>, std: Vec<f32>) {
        self.obs_mean = mean;
        self.obs_std = std;
    }
}

fn sample_idx(len: usize, n: usize, rng: &mut Rng) -> Vec<usize> {
    (0..n).map(|_| rng.random_range(0..len)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::envs::{Action, Space};
    use crate::gail::reward::softplus;

    fn toy() -> (Pairs, Pairs) {
        // Expert always pushes right in state x>0, the policy always pushes left.
        let space = Space::Discrete { n: 2 };
        let (mut e, mut p) = (Pairs::new(1, 2), Pairs::new(1, 2));
        for i in 0..64 {
            let x = [i as f64 / 64.0];
            e.push(&x, &Action::Discrete(1), &space);
            p.push(&x, &Action::Discrete(0), &space);
        }
        (p, e)
    }

    #[test]
    fn bce_loss_on_toy_batch_matches_hand_value_and_training_separates() -> anyhow::Result<()> {
        let dev = Device::Cpu;
        let (p, e) = toy();
        let cfg = DiscConfig {
            hidden: vec![16],
            batch_size: 64,
            updates_per_iter: 200,
            lr: 1e-2,
            ..Default::default()
        };
        let mut d = Discriminator::new(&cfg, &e, &mut crate::rng::rng(0), &dev)?;
        let (px, ex) = (d.features(&p)?, d.features(&e)?);
        // Loss by hand from the logits.
        let zp = d.logits(&px)?.to_vec1::<f32>()?;
        let ze = d.logits(&ex)?.to_vec1::<f32>()?;
        let sp = |x: f32| softplus(x as f64);
        let want = zp.iter().map(|&z| sp(-z)).sum::<f64>() / 64.0
            + ze.iter().map(|&z| sp(z)).sum::<f64>() / 64.0;
        let (loss, _, _) = d.loss(&px, &ex)?;
        assert!((loss.to_scalar::<f32>()? as f64 - want).abs() < 1e-5);
        // Near initialisation D ≈ ½ so the loss is ≈ 2 ln 2.
        assert!((want - 2.0 * 2f64.ln()).abs() < 0.2, "{want}");
        let stats = d.update(&p, &e, &mut crate::rng::rng(1))?;
        assert!(stats.loss < 0.1, "{stats:?}");
        assert!(stats.d_policy > 0.9 && stats.d_expert < 0.1, "{stats:?}");
        // Expert-like pairs now earn more than policy pairs, under every variant.
        let re = d.reward(&e)?;
        let rp = d.reward(&p)?;
        assert!(re.iter().sum::<f32>() > rp.iter().sum::<f32>());
        // Each reward is −log D = softplus(−z) of that pair's (clipped) logit.
        let z = d.logits(&d.features(&e)?)?.to_vec1::<f32>()?;
        for (r, z) in re.iter().zip(z) {
            let want = softplus(-(z as f64).clamp(-10.0, 10.0));
            assert!((*r as f64 - want).abs() < 1e-5, "{r} vs {want}");
        }
        Ok(())
    }

    #[test]
    fn instance_noise_keeps_d_from_separating_nearby_pairs() -> anyhow::Result<()> {
        // Every expert pair has observation 0, every policy pair 0.3 (same action): without
        // noise D separates them; with noise of standard deviation 1 the two sides overlap
        // (the Bayes-optimal D on noisy inputs gives log-odds 0.3·x − 0.045, so D(0.3) − D(0)
        // ≈ 0.02) and its outputs stay near ½ on both. Observation normalisation is off so
        // the gap is 0.3 in D's input units.
        let dev = Device::Cpu;
        let space = Space::Discrete { n: 2 };
        let (mut p, mut e) = (Pairs::new(1, 2), Pairs::new(1, 2));
        for _ in 0..64 {
            e.push(&[0.0], &Action::Discrete(1), &space);
            p.push(&[0.3], &Action::Discrete(1), &space);
        }
        let gap = |input_noise: f64| -> anyhow::Result<f64> {
            let cfg = DiscConfig {
                hidden: vec![32],
                batch_size: 64,
                updates_per_iter: 600,
                lr: 1e-2,
                normalize_obs: false,
                input_noise,
                ..Default::default()
            };
            let mut d = Discriminator::new(&cfg, &e, &mut crate::rng::rng(0), &dev)?;
            d.update(&p, &e, &mut crate::rng::rng(1))?;
            let mean = |x: &Pairs| -> anyhow::Result<f64> {
                let z = d.logits(&d.features(x)?)?.to_vec1::<f32>()?;
                Ok(z.iter()
                    .map(|&z| 1.0 / (1.0 + (-z as f64).exp()))
                    .sum::<f64>()
                    / 64.0)
            };
            Ok(mean(&p)? - mean(&e)?)
        };
        let (sharp, noisy) = (gap(0.0)?, gap(1.0)?);
        assert!(sharp > 0.8, "without noise D separates: gap {sharp}");
        assert!(noisy.abs() < 0.1, "with noise D cannot: gap {noisy}");
        Ok(())
    }

    #[test]
    fn absorbing_pairs_get_their_own_column() -> anyhow::Result<()> {
        let dev = Device::Cpu;
        let (mut p, mut e) = toy();
        e.push_absorbing();
        p.push_absorbing();
        let cfg = DiscConfig {
            hidden: vec![8],
            absorbing: true,
            ..Default::default()
        };
        let d = Discriminator::new(&cfg, &e, &mut crate::rng::rng(0), &dev)?;
        let x = d.features(&p)?;
        assert_eq!(x.dims(), &[65, 4]);
        let last = x.get(64)?.to_vec1::<f32>()?;
        assert_eq!(last, vec![0.0, 0.0, 0.0, 1.0]);
        assert_eq!(p.num_absorbing(), 1);
        let mut abs = Pairs::new(1, 2);
        abs.push_absorbing();
        let z = d.logits(&d.features(&abs)?)?.to_vec1::<f32>()?[0] as f64;
        assert!((d.absorbing_reward()? as f64 - softplus(-z)).abs() < 1e-6);
        Ok(())
    }
}
