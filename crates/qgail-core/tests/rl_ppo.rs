//! The one PPO: the clipped loss (eq 11–12) and its gradient on a hand-computed minibatch,
//! the update's statistics and first Adam step on it, and short end-to-end runs through the
//! collect → GAE → update pipeline that every algorithm uses.

use candle_core::{Device, Result as CResult, Tensor, Var};
use qgail_core::nn::{Activation, AdamConfig, GroupOptimizer};
use qgail_core::policy::{ActionDist, MlpInit, ParamGroup, Policy};
use qgail_core::rl::critic::Critic;
use qgail_core::rl::ppo::loss::{ppo_loss, Minibatch};
use qgail_core::rl::ppo::{
    self, AdvNorm, Batch, Learner, PpoConfig, PpoTrainConfig, Rollout, RolloutActions,
    RolloutCollector,
};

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

fn update_cfg() -> PpoConfig {
    PpoConfig {
        epochs: 1,
        minibatch_size: 3,
        clip_coef: 0.2,
        vf_coef: 0.0,
        norm_adv: AdvNorm::Off,
        ..PpoConfig::default()
    }
}

fn linear_critic(obs_dim: usize) -> Critic {
    Critic::new(
        obs_dim,
        &[],
        Activation::Identity,
        MlpInit::Orthogonal,
        &mut qgail_core::rng::rng(0),
        &Device::Cpu,
    )
    .unwrap()
}

/// π = (½, ½) collected as π_old = (0.4, 0.5, 0.6) for actions (0, 1, 0), advantages (1, −1, 2).
/// Ratios r = π/π_old: 1.25 (A = 1, clipped to 1.2 → no gradient), 1 (A = −1), 0.8333 (A = 2,
/// inside the clip range). J^CLIP = mean(1.2, −1, 1.6667) = 0.62222; loss = −J.
/// ∂loss/∂logits = −⅓ Σ_unclipped A r (e_a − π) = −⅓ ([0.5, −0.5] + [0.8333, −0.8333]).
fn hand_minibatch(dev: &Device) -> CResult<Minibatch> {
    Ok(Minibatch {
        obs: Tensor::zeros((3, 1), candle_core::DType::F32, dev)?,
        actions: Tensor::new(&[0u32, 1, 0], dev)?,
        old_log_probs: Tensor::new(&[0.4f32.ln(), 0.5f32.ln(), 0.6f32.ln()], dev)?,
        advantages: Tensor::new(&[1.0f32, -1.0, 2.0], dev)?,
        returns: Tensor::zeros(3, candle_core::DType::F32, dev)?,
        old_values: Tensor::zeros(3, candle_core::DType::F32, dev)?,
    })
}

const HAND_LOSS: f64 = -(1.2 - 1.0 + 2.0 * 0.5 / 0.6) / 3.0;
const HAND_GRAD0: f64 = -(0.5 + 2.0 * (0.5 / 0.6) * 0.5) / 3.0;

#[test]
fn clipped_loss_and_gradient_match_hand_computation() -> anyhow::Result<()> {
    let dev = Device::Cpu;
    let policy = StateFree {
        logits: Var::new(&[0.0f32, 0.0], &dev)?,
    };
    let critic = linear_critic(1);
    let loss = ppo_loss(
        &policy,
        &critic,
        &hand_minibatch(&dev)?,
        &update_cfg(),
        0.2,
        true,
    )?;
    assert!(
        (loss.policy_loss - HAND_LOSS).abs() < 1e-5,
        "{}",
        loss.policy_loss
    );
    assert_eq!(loss.clipped, 1);
    let r = [1.25f64, 1.0, 0.5 / 0.6];
    let kl: f64 = r.iter().map(|r| (r - 1.0) - r.ln()).sum();
    assert!((loss.kl_sum - kl).abs() < 1e-5);
    let grads = loss.total.backward()?;
    let g = grads
        .get(policy.logits.as_tensor())
        .unwrap()
        .to_vec1::<f32>()?;
    assert!(
        (g[0] as f64 - HAND_GRAD0).abs() < 1e-5 && (g[1] as f64 + HAND_GRAD0).abs() < 1e-5,
        "{g:?}"
    );
    Ok(())
}

#[test]
fn the_update_reports_the_hand_values_and_steps_against_the_gradient() -> anyhow::Result<()> {
    // The same minibatch as a one-copy Batch: one epoch, one minibatch of all three samples.
    let dev = Device::Cpu;
    let policy = StateFree {
        logits: Var::new(&[0.0f32, 0.0], &dev)?,
    };
    let critic = linear_critic(1);
    let batch = Batch {
        num_envs: 1,
        obs_dim: 1,
        observations: vec![0.0; 3],
        actions: RolloutActions::Discrete(vec![0, 1, 0]),
        log_probs: vec![0.4f32.ln(), 0.5f32.ln(), 0.6f32.ln()],
        advantages: vec![1.0, -1.0, 2.0],
        returns: vec![0.0; 3],
        values: vec![0.0; 3],
    };
    let lr = 0.01;
    let mut optimizer = GroupOptimizer::new(vec![
        (policy.param_groups().remove(0), AdamConfig::new(lr)),
        (critic.param_group(), AdamConfig::new(lr)),
    ])?;
    let mut learner = Learner {
        policy: &policy,
        critic: &critic,
        optimizer: &mut optimizer,
    };
    let stats = ppo::update(
        &mut learner,
        &batch,
        &update_cfg(),
        0.2,
        true,
        &mut qgail_core::rng::rng(0),
    )?;
    assert!((stats.policy_loss - HAND_LOSS).abs() < 1e-5);
    assert!((stats.clip_fraction - 1.0 / 3.0).abs() < 1e-12);
    assert_eq!((stats.epochs, stats.minibatches), (1, 1));
    let g = stats.group("logits").unwrap();
    assert!(
        (g.mean - HAND_GRAD0.abs() * 2f64.sqrt()).abs() < 1e-5,
        "{g:?}"
    );
    assert_eq!(g.steps.len(), 1);
    // Adam's first step moves every coordinate by lr against the sign of its gradient.
    let l = policy.logits.as_tensor().to_vec1::<f32>()?;
    assert!(
        (l[0] as f64 - lr).abs() < 1e-6 && (l[1] as f64 + lr).abs() < 1e-6,
        "{l:?}"
    );
    // Held policy (bc.hold_iterations): only the value network learns.
    let before = policy.logits.as_tensor().to_vec1::<f32>()?;
    let mut learner = Learner {
        policy: &policy,
        critic: &critic,
        optimizer: &mut optimizer,
    };
    ppo::update(
        &mut learner,
        &batch,
        &update_cfg(),
        0.2,
        false,
        &mut qgail_core::rng::rng(0),
    )?;
    assert_eq!(policy.logits.as_tensor().to_vec1::<f32>()?, before);
    Ok(())
}

#[test]
fn a_non_finite_advantage_stops_the_update_before_any_step() -> anyhow::Result<()> {
    let dev = Device::Cpu;
    let policy = StateFree {
        logits: Var::new(&[0.0f32, 0.0], &dev)?,
    };
    let critic = linear_critic(1);
    let batch = Batch {
        num_envs: 1,
        obs_dim: 1,
        observations: vec![0.0; 2],
        actions: RolloutActions::Discrete(vec![0, 1]),
        log_probs: vec![0.5f32.ln(); 2],
        advantages: vec![f32::NAN, 1.0],
        returns: vec![0.0; 2],
        values: vec![0.0; 2],
    };
    let mut optimizer = GroupOptimizer::new(vec![(
        policy.param_groups().remove(0),
        AdamConfig::new(0.1),
    )])?;
    let mut learner = Learner {
        policy: &policy,
        critic: &critic,
        optimizer: &mut optimizer,
    };
    let e = ppo::update(
        &mut learner,
        &batch,
        &update_cfg(),
        0.2,
        true,
        &mut qgail_core::rng::rng(0),
    )
    .unwrap_err();
    // A NaN advantage comes from the critic's estimates: named as such, before any step.
    assert_eq!(
        e.to_string(),
        "non-finite value estimate (advantages from the critic)"
    );
    assert_eq!(policy.logits.as_tensor().to_vec1::<f32>()?, [0.0, 0.0]);
    let e = e.at_iteration(7, "lower the learning rate");
    assert_eq!(e.to_string(), "training diverged at iteration 7: non-finite value estimate (advantages from the critic); likely causes: lower the learning rate");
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
    let critic = Critic::new(
        4,
        &[16],
        Activation::Tanh,
        MlpInit::Orthogonal,
        &mut qgail_core::rng::rng(1),
        &dev,
    )?;
    let venv = qgail_core::tasks::make_vec("CartPole-v1", 4)?;
    let mut collector = RolloutCollector::new(venv, 3, qgail_core::rng::rng(3), &dev)?;
    let mut opt = GroupOptimizer::new(vec![
        (policy.param_groups().remove(0), AdamConfig::new(0.05)),
        (
            critic.param_group(),
            AdamConfig::new(1e-3).with_max_grad_norm(Some(0.5)),
        ),
    ])?;
    let cfg = PpoConfig {
        epochs: 4,
        minibatch_size: 64,
        vf_coef: 0.5,
        norm_adv: AdvNorm::Minibatch,
        ..update_cfg()
    };
    let mut rng = qgail_core::rng::rng(4);
    let mut last = None;
    for _ in 0..10 {
        let mut rollout = collector.collect(&policy, &critic, 32)?;
        let acts = rollout.actions.clone();
        for (k, r) in rollout.rewards.iter_mut().enumerate() {
            *r = if acts.action(k) == qgail_core::envs::Action::Discrete(1) {
                1.0
            } else {
                0.0
            };
        }
        let batch = Batch::from_rollout(&rollout, 0.9, 0.95, None);
        let mut learner = Learner {
            policy: &policy,
            critic: &critic,
            optimizer: &mut opt,
        };
        last = Some(ppo::update(
            &mut learner,
            &batch,
            &cfg,
            0.2,
            true,
            &mut rng,
        )?);
    }
    let stats = last.unwrap();
    assert_eq!(stats.grad_norms.len(), 2);
    assert!(stats
        .grad_norms
        .iter()
        .all(|g| g.max >= g.mean && g.steps.len() == stats.minibatches));
    assert_eq!(collector.env_steps(), 10 * 32 * 4);
    let l = policy.logits.as_tensor().to_vec1::<f32>()?;
    assert!(l[1] - l[0] > 0.5, "{l:?}");
    Ok(())
}

#[test]
fn train_smoke_and_config_validation() -> anyhow::Result<()> {
    let mut cfg = PpoTrainConfig::cartpole();
    cfg.total_timesteps = 3 * 256;
    cfg.eval_every = 3;
    cfg.eval_episodes = 2;
    let mut log = Vec::new();
    let make = || qgail_core::tasks::make("CartPole-v1");
    let out = ppo::train(&make, &cfg, 0, &mut |l| log.push(l.clone()))?;
    assert_eq!(log.len(), 3);
    assert_eq!(out.env_steps, 768);
    assert!(log[2].eval_return >= 8.0 && log[1].eval_return.is_nan());
    let l = &log[2].stats;
    assert!(l.approx_kl > 0.0 && l.clip_fraction > 0.0 && l.clip_fraction < 1.0);
    assert!(
        (l.entropy - 2f64.ln()).abs() < 0.1,
        "still near uniform: {}",
        l.entropy
    );
    cfg.ppo.minibatch_size = 0;
    let err = ppo::train(&make, &cfg, 0, &mut |_| {})
        .err()
        .unwrap()
        .to_string();
    assert!(err.contains("ppo.minibatch_size"), "{err}");
    Ok(())
}

#[test]
fn gaussian_policy_on_the_sensor_bootstraps_truncated_episodes() -> anyhow::Result<()> {
    // The sensor episode (50 steps) ends by truncation: the rollout must bootstrap from
    // the final observation, never from the next episode's first one.
    let dev = Device::Cpu;
    let make = || qgail_core::tasks::make("sensor-dephasing");
    let venv = qgail_core::envs::VecEnv::new(vec![make()?, make()?])?;
    let space = venv.action_space();
    let policy = qgail_core::policy::MlpPolicy::new(
        8,
        &space,
        &Default::default(),
        &mut qgail_core::rng::rng(0),
        &dev,
    )?;
    let critic = Critic::new(
        8,
        &[16],
        Activation::Tanh,
        MlpInit::Orthogonal,
        &mut qgail_core::rng::rng(1),
        &dev,
    )?;
    let mut collector = RolloutCollector::new(venv, 0, qgail_core::rng::rng(2), &dev)?;
    let r: Rollout = collector.collect(&policy, &critic, 60)?;
    assert!(matches!(
        r.actions,
        RolloutActions::Continuous { dim: 3, .. }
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

    let mut cfg = PpoTrainConfig::cartpole();
    (
        cfg.num_envs,
        cfg.num_steps,
        cfg.total_timesteps,
        cfg.eval_every,
    ) = (2, 50, 200, 2);
    cfg.eval_episodes = 1;
    cfg.stop_at_target = false;
    let mut log = Vec::new();
    let out = ppo::train(&make, &cfg, 0, &mut |l| log.push(l.clone()))?;
    assert_eq!(log.len(), 2);
    // The last evaluation is of the returned policy: one deterministic episode of seed 0 ^ 0xE7A1.
    let opts = qgail_core::rl::episodes::EpisodeOptions::evaluation(1, 0xE7A1);
    let ep = qgail_core::rl::episodes::run_episodes(&make, &out.policy, &opts)?;
    assert_eq!(log[1].eval_return, ep[0].total_reward());
    let names: Vec<&str> = log[1]
        .stats
        .grad_norms
        .iter()
        .map(|g| g.name.as_str())
        .collect();
    assert_eq!(names, ["mlp", "log_std", "value"]);
    Ok(())
}
