//! PPO pieces: the clipped loss (eq 11–12) and its gradient on a toy batch, and a short
//! end-to-end training run through the reusable collect → GAE → update pipeline.

use candle_core::{Device, Result as CResult, Tensor, Var};
use qgail::nn::{Activation, AdamConfig, GroupOptimizer};
use qgail::policy::{ActionDist, ParamGroup, Policy};
use qgail::rl::critic::Critic;
use qgail::rl::ppo::{self, ppo_loss, Batch, PpoConfig, UpdateConfig};
use qgail::rl::rollout::RolloutCollector;

/// π(a|s) = softmax(logits), the same for every state.
struct StateFree {
    logits: Var,
}

impl Policy for StateFree {
    fn dist(&self, obs: &Tensor) -> CResult<ActionDist> {
        let b = obs.dim(0)?;
        Ok(ActionDist::Categorical {
            logits: self
                .logits
                .as_tensor()
                .unsqueeze(0)?
                .broadcast_as((b, 2))?
                .contiguous()?,
        })
    }
    fn param_groups(&self) -> Vec<ParamGroup> {
        vec![ParamGroup::new("logits", vec![self.logits.clone()])]
    }
}

fn update_cfg() -> UpdateConfig {
    UpdateConfig {
        num_epochs: 1,
        minibatch_size: 3,
        clip_coef: 0.2,
        clip_vloss: false,
        ent_coef: 0.0,
        vf_coef: 0.0,
        norm_adv: false,
        target_kl: None,
    }
}

#[test]
fn clipped_loss_and_gradient_match_hand_computation() -> anyhow::Result<()> {
    let dev = Device::Cpu;
    // π = (½, ½). Ratios r = π/π_old: 0.5/0.4 = 1.25 (A = 1, clipped to 1.2 → no gradient),
    // 0.5/0.5 = 1 (A = −1), 0.5/0.6 = 0.8333 (A = 2, inside the clip range).
    // J^CLIP = mean(1.2, −1, 1.6667) = 0.62222; loss = −J.
    // ∂loss/∂logits = −⅓ Σ_unclipped A r (e_a − π) = −⅓ ([0.5, −0.5] + [0.8333, −0.8333]).
    let policy = StateFree {
        logits: Var::new(&[0.0f32, 0.0], &dev)?,
    };
    let critic = Critic::new(1, &[], Activation::Identity, &mut qgail::rng::rng(0), &dev)?;
    let obs = Tensor::zeros((3, 1), candle_core::DType::F32, &dev)?;
    let actions = Tensor::new(&[0u32, 1, 0], &dev)?;
    let old_lp = Tensor::new(&[0.4f32.ln(), 0.5f32.ln(), 0.6f32.ln()], &dev)?;
    let adv = Tensor::new(&[1.0f32, -1.0, 2.0], &dev)?;
    let ret = Tensor::zeros(3, candle_core::DType::F32, &dev)?;
    let (total, pl, _, _, ratio) = ppo_loss(
        &policy,
        &critic,
        &obs,
        &actions,
        &old_lp,
        &adv,
        &ret,
        &ret,
        0.2,
        &update_cfg(),
    )?;
    let r = ratio.to_vec1::<f32>()?;
    assert!((r[0] - 1.25).abs() < 1e-5 && (r[2] - 0.5 / 0.6).abs() < 1e-5);
    let want = -(1.2 - 1.0 + 2.0 * 0.5 / 0.6) / 3.0;
    assert!((pl.to_scalar::<f32>()? as f64 - want).abs() < 1e-5, "{pl}");
    let grads = total.backward()?;
    let g = grads
        .get(policy.logits.as_tensor())
        .unwrap()
        .to_vec1::<f32>()?;
    let g0 = -(0.5 + 2.0 * (0.5 / 0.6) * 0.5) / 3.0;
    assert!(
        (g[0] as f64 - g0).abs() < 1e-5 && (g[1] as f64 + g0).abs() < 1e-5,
        "{g:?}"
    );
    Ok(())
}

#[test]
fn value_loss_is_the_mean_squared_error_of_eq17() -> anyhow::Result<()> {
    let dev = Device::Cpu;
    let policy = StateFree {
        logits: Var::new(&[0.0f32, 0.0], &dev)?,
    };
    let critic = Critic::new(1, &[], Activation::Identity, &mut qgail::rng::rng(0), &dev)?;
    let obs = Tensor::new(&[[1.0f32], [2.0]], &dev)?;
    let v = critic.values(&obs)?.to_vec1::<f32>()?;
    let ret = Tensor::new(&[1.0f32, -1.0], &dev)?;
    let z = Tensor::zeros(2, candle_core::DType::F32, &dev)?;
    let acts = Tensor::new(&[0u32, 1], &dev)?;
    let lp = Tensor::new(&[0.5f32.ln(), 0.5f32.ln()], &dev)?;
    let (_, _, vl, _, _) = ppo_loss(
        &policy,
        &critic,
        &obs,
        &acts,
        &lp,
        &z,
        &ret,
        &z,
        0.2,
        &update_cfg(),
    )?;
    let want = ((v[0] - 1.0).powi(2) + (v[1] + 1.0).powi(2)) / 2.0;
    assert!((vl.to_scalar::<f32>()? - want).abs() < 1e-5);
    Ok(())
}

#[test]
fn reusable_pieces_train_a_custom_policy_with_replaced_rewards() -> anyhow::Result<()> {
    // The GAIL path: any Policy, rewards replaced before GAE, update over its own groups.
    // Reward +1 for action 1 only: the state-free policy must learn to prefer action 1.
    let dev = Device::Cpu;
    let policy = StateFree {
        logits: Var::new(&[0.0f32, 0.0], &dev)?,
    };
    let critic = Critic::new(4, &[16], Activation::Tanh, &mut qgail::rng::rng(1), &dev)?;
    let venv = qgail::envs::VecEnv::make("CartPole-v1", 4)?;
    let mut collector = RolloutCollector::new(venv, 3, &dev)?;
    let mut opt = GroupOptimizer::new(vec![
        (policy.param_groups().remove(0), AdamConfig::new(0.05)),
        (
            critic.param_group(),
            AdamConfig::new(1e-3).with_max_grad_norm(Some(0.5)),
        ),
    ])?;
    let cfg = UpdateConfig {
        num_epochs: 4,
        minibatch_size: 64,
        vf_coef: 0.5,
        norm_adv: true,
        ..update_cfg()
    };
    let mut rng = qgail::rng::rng(4);
    let mut last = None;
    for _ in 0..10 {
        let mut rollout = collector.collect(&policy, &critic, 32)?;
        let acts = rollout.actions.clone();
        for (k, r) in rollout.rewards.iter_mut().enumerate() {
            *r = if acts.action(k) == qgail::envs::Action::Discrete(1) {
                1.0
            } else {
                0.0
            };
        }
        let batch = Batch::from_rollout(&rollout, 0.9, 0.95);
        last = Some(ppo::update(
            &policy, &critic, &mut opt, &batch, &cfg, 0.2, &mut rng, &dev,
        )?);
    }
    let stats = last.unwrap();
    assert_eq!(stats.grad_norms.len(), 2);
    assert!(stats.grad_norms.iter().all(|(_, n)| n.is_finite()));
    assert_eq!(collector.env_steps(), 10 * 32 * 4);
    let l = policy.logits.as_tensor().to_vec1::<f32>()?;
    assert!(l[1] - l[0] > 0.5, "{l:?}");
    Ok(())
}

#[test]
fn train_smoke_and_config_validation() -> anyhow::Result<()> {
    let mut cfg = PpoConfig::cartpole();
    cfg.total_timesteps = 3 * 256;
    cfg.eval_every = 3;
    cfg.eval_episodes = 2;
    let mut lines = 0;
    let make = || qgail::tasks::make("CartPole-v1");
    let out = ppo::train(&make, &cfg, 0, &Device::Cpu, &mut |_| lines += 1)?;
    assert_eq!(lines, 3);
    assert_eq!(out.env_steps, 768);
    assert!(out.log[2].eval_return.is_some());
    let l = &out.log[2].stats;
    assert!(l.approx_kl.is_finite() && (0.0..=1.0).contains(&l.clip_fraction) && l.entropy > 0.0);
    cfg.update.minibatch_size = 0;
    let err = ppo::train(&make, &cfg, 0, &Device::Cpu, &mut |_| {})
        .err()
        .unwrap()
        .to_string();
    assert!(err.contains("update.minibatch_size"), "{err}");
    Ok(())
}

#[test]
fn gaussian_policy_on_the_sensor_bootstraps_truncated_episodes() -> anyhow::Result<()> {
    // The sensor episode (50 steps) ends by truncation: the rollout must bootstrap from
    // the final observation, never from the next episode's first one.
    let dev = Device::Cpu;
    let make = || qgail::tasks::make("sensor-dephasing");
    let venv = qgail::envs::VecEnv::new(vec![make()?, make()?])?;
    let space = venv.action_space();
    let policy = qgail::policy::mlp::MlpPolicy::new(
        8,
        &space,
        &Default::default(),
        &mut qgail::rng::rng(0),
        &dev,
    )?;
    let critic = Critic::new(8, &[16], Activation::Tanh, &mut qgail::rng::rng(1), &dev)?;
    let mut collector = RolloutCollector::new(venv, 0, &dev)?;
    let r = collector.collect(&policy, &critic, 60)?;
    assert!(matches!(
        r.actions,
        qgail::rl::rollout::RolloutActions::Continuous { dim: 3, .. }
    ));
    let k = 49 * 2; // step 49 of copy 0: the last of its first episode
    assert!(r.truncated[k] && !r.terminated[k]);
    assert_eq!(r.episodes.len(), 2);
    assert_ne!(
        r.next_values[k],
        r.values[k + 2],
        "bootstrap from the final observation"
    );
    assert!(r.next_values[k] != 0.0);
    assert!(r.infos[k].qfi.is_some());

    let mut cfg = PpoConfig::cartpole();
    (
        cfg.num_envs,
        cfg.num_steps,
        cfg.total_timesteps,
        cfg.eval_every,
    ) = (2, 50, 200, 2);
    cfg.eval_episodes = 1;
    let out = ppo::train(&make, &cfg, 0, &dev, &mut |_| {})?;
    assert_eq!(out.log.len(), 2);
    assert!(out.log[1].eval_return.unwrap().is_finite());
    assert_eq!(
        out.log[1].stats.grad_norms.len(),
        3,
        "actor, log_std, value"
    );
    Ok(())
}
