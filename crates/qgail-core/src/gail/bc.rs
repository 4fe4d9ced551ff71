//! Behaviour-cloning warm start ([`BcConfig`]): before Algorithm 1's first iteration the
//! policy is fitted to the expert's pairs by maximum likelihood,
//!
//! ```text
//! L_BC(θ) = −(1/B) Σ_{(s,a) ∈ minibatch} log π_θ(a | s)
//! ```
//!
//! (cross-entropy for the softmax policy of eq 6, Gaussian log-density for eq 7). BC alone
//! suffers from compounding error — small mistakes lead to states the expert never visited
//! (appendix A) — so it is only a starting point: GAIL's discriminator then judges whole
//! trajectories. docs/results/history/study.md lists what it measurably does per task, alone
//! and followed by Algorithm 1.
//!
//! Every policy group gets a fresh Adam at its own learning rate × `lr_scale`, with the
//! training run's clipping; the training optimizers' moments are left untouched.

use candle_core::{DType, Device, Tensor};
use rand::seq::SliceRandom;
use serde::{Deserialize, Serialize};

use super::build::group_optimizers;
use super::config::{BcConfig, GailConfig};
use super::pairs::Pairs;
use crate::envs::Space;
use crate::nn::GroupOptimizer;
use crate::policy::{dist_for_inference, Policy};
use crate::rng::Rng;

/// What the warm start did, recorded in `summary.json`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct BcStats {
    /// Passes over the expert pairs.
    pub epochs: usize,
    /// Adam steps taken.
    pub steps: usize,
    /// −mean log π(a_E|s_E) over all expert pairs before and after the warm start.
    pub nll_before: f64,
    pub nll_after: f64,
    /// Fraction of expert pairs whose action is the policy's most likely one (discrete
    /// actions only).
    pub accuracy_after: Option<f64>,
    /// Mean true return of the warm-started policy before any GAIL iteration (evaluated
    /// like the final policy, `final_eval_episodes` episodes).
    pub eval_return: Option<f64>,
    /// Their mean final QFI (sensor only).
    pub eval_qfi: Option<f64>,
}

/// The expert's non-absorbing pairs as `(obs [n, obs_dim], actions)` in the form
/// [`crate::policy::ActionDist::log_prob`] expects: indices for discrete actions (the
/// one-hot's hot entry), the raw vectors for continuous ones.
pub fn expert_tensors(
    expert: &Pairs,
    space: &Space,
    dev: &Device,
) -> candle_core::Result<(Tensor, Tensor)> {
    let (od, ad) = (expert.obs_dim, expert.act_dim);
    let keep: Vec<usize> = (0..expert.len())
        .filter(|&i| expert.absorbing[i] < 0.5)
        .collect();
    let obs: Vec<f32> = keep
        .iter()
        .flat_map(|&i| expert.obs[i * od..(i + 1) * od].iter().copied())
        .collect();
    let obs = Tensor::from_vec(obs, (keep.len(), od), dev)?;
    let acts = match space {
        Space::Discrete { .. } => {
            let idx: Vec<u32> = keep
                .iter()
                .map(|&i| {
                    let row = &expert.act[i * ad..(i + 1) * ad];
                    (0..ad).fold(0, |b, j| if row[j] > row[b] { j } else { b }) as u32
                })
                .collect();
            Tensor::from_vec(idx, keep.len(), dev)?
        }
        Space::Box { .. } => {
            let v: Vec<f32> = keep
                .iter()
                .flat_map(|&i| expert.act[i * ad..(i + 1) * ad].iter().copied())
                .collect();
            Tensor::from_vec(v, (keep.len(), ad), dev)?
        }
    };
    Ok((obs, acts))
}

/// −mean log π(a|s) and, for discrete actions, the fraction of argmax matches.
fn fit(
    policy: &dyn Policy,
    obs: &Tensor,
    acts: &Tensor,
    discrete: bool,
) -> candle_core::Result<(f64, Option<f64>)> {
    let dist = dist_for_inference(policy, obs)?;
    let nll = dist
        .log_prob(acts)?
        .mean_all()?
        .neg()?
        .to_dtype(DType::F64)?
        .to_scalar::<f64>()?;
    let acc = if discrete {
        let greedy = dist.mode()?;
        let hits = greedy
            .iter()
            .zip(acts.to_vec1::<u32>()?)
            .filter(|(g, a)| matches!(g, crate::envs::Action::Discrete(i) if *i as u32 == *a))
            .count();
        Some(hits as f64 / greedy.len().max(1) as f64)
    } else {
        None
    };
    Ok((nll, acc))
}

/// Fit `policy` to `expert` for `cfg.bc.epochs` passes (see the module docs).
pub fn pretrain(
    policy: &dyn Policy,
    cfg: &GailConfig,
    expert: &Pairs,
    space: &Space,
    rng: &mut Rng,
    dev: &Device,
) -> anyhow::Result<BcStats> {
    let BcConfig {
        epochs,
        batch_size,
        lr_scale,
        ..
    } = cfg.bc;
    let (obs, acts) = expert_tensors(expert, space, dev)?;
    let n = obs.dim(0)?;
    if n == 0 {
        anyhow::bail!(crate::failure::BadInput(format!(
            "bc.epochs = {epochs}: the expert file has no pairs to clone"
        )));
    }
    let discrete = matches!(space, Space::Discrete { .. });
    let mut opt = GroupOptimizer::new(group_optimizers(cfg, policy, lr_scale))?;
    let (nll_before, _) = fit(policy, &obs, &acts, discrete)?;
    let mut idx: Vec<u32> = (0..n as u32).collect();
    let mut steps = 0;
    for _ in 0..epochs {
        idx.shuffle(rng);
        for mb in idx.chunks(batch_size) {
            let mb = Tensor::from_slice(mb, mb.len(), dev)?;
            let dist = policy.dist(&obs.index_select(&mb, 0)?)?;
            let loss = dist
                .log_prob(&acts.index_select(&mb, 0)?)?
                .mean_all()?
                .neg()?;
            opt.backward_step(&loss)?;
            steps += 1;
        }
    }
    let (nll_after, accuracy_after) = fit(policy, &obs, &acts, discrete)?;
    if !nll_after.is_finite() {
        // Typed as a divergence ([`crate::failure::Failure::Diverged`]).
        return Err(anyhow::Error::new(crate::rl::RlError::NonFinite {
            site: crate::rl::NonFinite::PolicyLoss,
        })
        .context(format!(
            "behaviour cloning diverged (−log-likelihood {nll_after}); lower bc.lr_scale"
        )));
    }
    Ok(BcStats {
        epochs,
        steps,
        nll_before,
        nll_after,
        accuracy_after,
        eval_return: None,
        eval_qfi: None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::envs::Action;
    use crate::gail::build::build_policy;

    /// 400 CartPole-like observations labelled by the rule "push right iff θ + θ̇ > 0", plus
    /// two absorbing pairs that must be skipped.
    fn rule_expert() -> Pairs {
        let mut rng = crate::rng::rng(3);
        let mut p = Pairs::new(4, 2);
        let space = Space::Discrete { n: 2 };
        for _ in 0..400 {
            let o: Vec<f64> = (0..4)
                .map(|_| rand::Rng::random_range(&mut rng, -1.0..1.0))
                .collect();
            let a = Action::Discrete(usize::from(o[2] + o[3] > 0.0));
            p.push(&o, &a, &space);
        }
        p.push_absorbing();
        p.push_absorbing();
        p
    }

    #[test]
    fn expert_tensors_decode_one_hot_and_skip_absorbing_pairs() {
        let p = rule_expert();
        let (obs, acts) = expert_tensors(&p, &Space::Discrete { n: 2 }, &Device::Cpu).unwrap();
        assert_eq!(obs.dims(), &[400, 4]);
        let a = acts.to_vec1::<u32>().unwrap();
        let o = obs.to_vec2::<f32>().unwrap();
        for (row, &ai) in o.iter().zip(&a) {
            assert_eq!(ai, u32::from(row[2] + row[3] > 0.0));
        }
        let mut c = Pairs::new(1, 2);
        let space = Space::Box {
            low: vec![-1.0; 2],
            high: vec![1.0; 2],
        };
        c.push(&[0.5], &Action::Continuous(vec![0.25, -0.75]), &space);
        let (_, acts) = expert_tensors(&c, &space, &Device::Cpu).unwrap();
        assert_eq!(acts.to_vec2::<f32>().unwrap(), vec![vec![0.25, -0.75]]);
    }

    #[test]
    fn cloning_fits_a_simple_rule_with_the_quantum_policy() {
        let mut cfg = GailConfig::default(); // CartPole QC policy, 4 qubits, ZZZZ readout
        cfg.bc.epochs = 30;
        cfg.bc.batch_size = 50;
        let space = Space::Discrete { n: 2 };
        let dev = Device::Cpu;
        let policy = build_policy(&cfg, 4, &space, &mut crate::rng::rng(1), &dev).unwrap();
        let expert = rule_expert();
        let s = pretrain(
            policy.as_ref(),
            &cfg,
            &expert,
            &space,
            &mut crate::rng::rng(2),
            &dev,
        )
        .unwrap();
        assert_eq!(s.steps, 30 * 8);
        assert!(s.nll_after < 0.8 * s.nll_before, "{s:?}");
        assert!(s.accuracy_after.unwrap() > 0.8, "{s:?}");
    }
}
