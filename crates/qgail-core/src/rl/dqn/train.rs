//! DQN's training loop (steps 1–5 of the module docs of [`super`]) and its pieces.

use std::time::Instant;

use candle_core::{Device, Tensor, D};
use rand::Rng as _;
use serde::Serialize;

use super::{DqnConfig, QNetwork};
use crate::envs::{Action, Env, EnvError, Space};
use crate::nn::{Adam, AdamConfig};
use crate::rl::episodes::{mean_return, run_episodes, EpisodeOptions};
use crate::rl::replay::ReplayBuffer;
use crate::rl::{NonFinite, RlError};
use crate::rng::{stream, Rng};

/// The TD target `y = r + γ (1 − terminated) max_a' Q(s', a'; θ⁻)` (eq A.2–A.3), from
/// `rewards`, `terminated` (1 or 0) and `next_q_max` (all `[B]`).
pub fn td_target(
    rewards: &Tensor,
    terminated: &Tensor,
    next_q_max: &Tensor,
    gamma: f64,
) -> candle_core::Result<Tensor> {
    let not_done = terminated.affine(-1.0, 1.0)?;
    rewards + (next_q_max * not_done)?.affine(gamma, 0.0)?
}

/// Mean Huber (smooth-L1, δ = 1) loss of `pred − target`: ½d² for |d| ≤ 1, |d| − ½ beyond.
pub fn huber_loss(pred: &Tensor, target: &Tensor) -> candle_core::Result<Tensor> {
    let abs = (pred - target)?.abs()?;
    let quad = abs.clamp(0.0, 1.0)?;
    let per = ((quad.sqr()? * 0.5)? + (abs - &quad)?)?;
    per.mean_all()
}

/// One row of the training log, written at every evaluation.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DqnLogRow {
    pub step: usize,
    pub episodes: usize,
    pub epsilon: f64,
    /// Mean Huber loss over the gradient steps since the previous row.
    pub loss: f64,
    /// Mean Q(s, a) of the trained minibatches since the previous row.
    pub q_mean: f64,
    /// Mean undiscounted return of the training episodes finished since the previous row.
    pub train_return: f64,
    /// Mean return of the greedy evaluation episodes.
    pub eval_return: f64,
    pub steps_per_second: f64,
    /// Seconds since training started.
    pub wall_seconds: f64,
}

/// The result of [`train`].
pub struct DqnOutcome {
    /// The Q network with the best evaluation return (the final one if `eval_every = 0`).
    pub q_net: QNetwork,
    /// Evaluation return of `q_net` (NaN without evaluation).
    pub best_eval_return: f64,
    pub env_steps: usize,
    pub episodes: usize,
    pub gradient_steps: usize,
    pub wall_seconds: f64,
    pub log: Vec<DqnLogRow>,
}

/// Train a DQN on a copy made by `make_env` (discrete actions, box observations); greedy
/// evaluations ([`run_episodes`]) run on fresh copies with seed `seed + 1_000_000`.
/// `on_log` sees each log row as it is made.
pub fn train(
    cfg: &DqnConfig,
    make_env: &dyn Fn() -> Result<Box<dyn Env>, EnvError>,
    mut on_log: impl FnMut(&DqnLogRow),
) -> Result<DqnOutcome, RlError> {
    cfg.validate()?;
    let mut env = make_env()?;
    let Space::Discrete { n: n_actions } = env.action_space() else {
        return Err(RlError::config(
            "env",
            format!(
                "DQN needs a discrete action space, {} has continuous actions",
                env.id()
            ),
        ));
    };
    let obs_dim = env.observation_space().dim();
    let dev = Device::Cpu;
    let mut init_rng = stream(cfg.seed, 0);
    let mut explore_rng = stream(cfg.seed, 1);
    let mut sample_rng = stream(cfg.seed, 2);
    let eval_seed = cfg.seed.wrapping_add(1_000_000);

    let q_net = QNetwork::new(obs_dim, &cfg.hidden, n_actions, &mut init_rng)?;
    let target_net = q_net.clone_detached()?;
    let clip = (cfg.max_grad_norm > 0.0).then_some(cfg.max_grad_norm);
    let mut opt = Adam::new(
        "q",
        q_net.vars(),
        AdamConfig::new(cfg.learning_rate).with_max_grad_norm(clip),
    )
    .map_err(|e| RlError::config("learning_rate", e.to_string()))?;
    let mut buffer = ReplayBuffer::new(cfg.buffer_size, obs_dim)
        .map_err(|reason| RlError::config("buffer_size", reason))?;

    let start = Instant::now();
    let mut best: Option<(f64, QNetwork)> = None;
    let mut log = Vec::new();
    let (mut episodes, mut grad_steps) = (0usize, 0usize);
    let (mut loss_sum, mut q_sum, mut loss_n) = (0.0, 0.0, 0usize);
    let (mut ret_sum, mut ret_n, mut ep_return) = (0.0, 0usize, 0.0);
    let mut obs = env.reset(Some(cfg.seed))?;

    for step in 0..cfg.total_timesteps {
        // 1. ε-greedy action.
        let epsilon = cfg.exploration.epsilon(step, cfg.total_timesteps, episodes);
        let action = if explore_rng.random::<f64>() < epsilon {
            explore_rng.random_range(0..n_actions)
        } else {
            q_net.greedy_action(&obs)?
        };
        let out = env.step(&Action::Discrete(action))?;

        // 2. Store the transition; bootstrap through truncation, not through termination.
        buffer.push(&obs, action, out.reward, &out.observation, out.terminated);
        ep_return += out.reward;
        if out.terminated || out.truncated {
            episodes += 1;
            ret_sum += ep_return;
            ret_n += 1;
            ep_return = 0.0;
            obs = env.reset(None)?;
        } else {
            obs = out.observation;
        }

        let n = step + 1;
        // 3. Gradient steps on replayed minibatches.
        if n > cfg.learning_starts && n.is_multiple_of(cfg.train_freq) {
            for _ in 0..cfg.gradient_steps {
                let b = buffer.sample(cfg.batch_size, &mut sample_rng);
                let bs = b.size;
                let obs_t = Tensor::from_vec(b.obs, (bs, obs_dim), &dev)?;
                let next_t = Tensor::from_vec(b.next_obs, (bs, obs_dim), &dev)?;
                let act_t = Tensor::from_vec(b.actions, (bs, 1), &dev)?;
                let rew_t = Tensor::from_vec(b.rewards, bs, &dev)?;
                let term_t = Tensor::from_vec(b.terminated, bs, &dev)?;
                let next_q_max = target_net.forward(&next_t)?.max(D::Minus1)?.detach();
                let y = td_target(&rew_t, &term_t, &next_q_max, cfg.gamma)?;
                let q_sa = q_net.forward(&obs_t)?.gather(&act_t, 1)?.squeeze(1)?;
                let loss = huber_loss(&q_sa, &y)?;
                let grads = loss.backward()?;
                let norm = crate::nn::optim::grad_norm(&grads, &q_net.vars())?;
                let l = loss.to_scalar::<f32>()?;
                if !(l.is_finite() && norm.is_finite()) {
                    return Err(RlError::Diverged {
                        iteration: n,
                        site: if l.is_finite() {
                            NonFinite::QGradient
                        } else {
                            NonFinite::QLoss
                        },
                        hint: "lower learning_rate or max_grad_norm".into(),
                    });
                }
                opt.step(&grads)?;
                grad_steps += 1;
                loss_sum += l as f64;
                q_sum += q_sa.mean_all()?.to_scalar::<f32>()? as f64;
                loss_n += 1;
            }
        }
        // 4. Target network.
        if n.is_multiple_of(cfg.target_update_interval) {
            target_net.soft_update_from(&q_net, cfg.tau)?;
        }
        // 5. Evaluation and logging.
        let last = n == cfg.total_timesteps;
        if cfg.eval_every > 0 && (n.is_multiple_of(cfg.eval_every) || last) {
            let eps = run_episodes(
                make_env,
                &q_net,
                &EpisodeOptions::evaluation(cfg.eval_episodes, eval_seed),
            )?;
            let eval_return = mean_return(&eps);
            if best.as_ref().is_none_or(|(r, _)| eval_return > *r) {
                best = Some((eval_return, q_net.clone_detached()?));
            }
            let mean = |s: f64, k: usize| if k > 0 { s / k as f64 } else { f64::NAN };
            let row = DqnLogRow {
                step: n,
                episodes,
                epsilon,
                loss: mean(loss_sum, loss_n),
                q_mean: mean(q_sum, loss_n),
                train_return: mean(ret_sum, ret_n),
                eval_return,
                steps_per_second: n as f64 / start.elapsed().as_secs_f64(),
                wall_seconds: start.elapsed().as_secs_f64(),
            };
            on_log(&row);
            log.push(row);
            (loss_sum, q_sum, loss_n, ret_sum, ret_n) = (0.0, 0.0, 0, 0.0, 0);
        }
    }
    let (best_eval_return, q_net) = match best {
        Some((r, net)) => (r, net),
        None => (f64::NAN, q_net),
    };
    Ok(DqnOutcome {
        q_net,
        best_eval_return,
        env_steps: cfg.total_timesteps,
        episodes,
        gradient_steps: grad_steps,
        wall_seconds: start.elapsed().as_secs_f64(),
        log,
    })
}

/// Seeded helper for tests and callers that need an ε-greedy draw outside [`train`].
pub fn epsilon_greedy(q_values: &[f32], epsilon: f64, rng: &mut Rng) -> usize {
    if rng.random::<f64>() < epsilon {
        rng.random_range(0..q_values.len())
    } else {
        argmax(q_values)
    }
}

/// Index of the largest entry (the first one on ties).
pub fn argmax(x: &[f32]) -> usize {
    let mut best = 0;
    for (i, v) in x.iter().enumerate() {
        if *v > x[best] {
            best = i;
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::Var;
    #[test]
    fn td_target_matches_hand_computation() -> candle_core::Result<()> {
        // y = r + γ (1 − d) max Q': 1 + 0.9·2 = 2.8; −1 + 0 (terminated); 0.5 + 0.9·(−3) = −2.2.
        let dev = Device::Cpu;
        let r = Tensor::new(&[1.0f32, -1.0, 0.5], &dev)?;
        let d = Tensor::new(&[0.0f32, 1.0, 0.0], &dev)?;
        let next_q =
            Tensor::new(&[[2.0f32, -1.0], [5.0, 7.0], [-3.0, -4.0]], &dev)?.max(D::Minus1)?;
        let y = td_target(&r, &d, &next_q, 0.9)?.to_vec1::<f32>()?;
        for (got, want) in y.iter().zip([2.8f32, -1.0, -2.2]) {
            assert!((got - want).abs() < 1e-6, "{got} vs {want}");
        }
        Ok(())
    }

    #[test]
    fn huber_is_quadratic_then_linear() -> candle_core::Result<()> {
        let dev = Device::Cpu;
        let p = Var::new(&[0.5f32, 3.0, -2.0], &dev)?;
        let t = Tensor::new(&[0.0f32, 0.0, 0.0], &dev)?;
        let l = huber_loss(p.as_tensor(), &t)?;
        // (0.125 + 2.5 + 1.5) / 3
        assert!((l.to_scalar::<f32>()? - 4.125 / 3.0).abs() < 1e-6);
        let g = l.backward()?.get(p.as_tensor()).unwrap().to_vec1::<f32>()?;
        for (got, want) in g.iter().zip([0.5f32 / 3.0, 1.0 / 3.0, -1.0 / 3.0]) {
            assert!((got - want).abs() < 1e-6);
        }
        Ok(())
    }

    #[test]
    fn epsilon_greedy_is_seeded_and_greedy_at_zero() {
        let q = [0.1f32, 0.7, -0.3];
        let mut rng = crate::rng::rng(0);
        assert!((0..100).all(|_| epsilon_greedy(&q, 0.0, &mut rng) == 1));
        let a: Vec<usize> = (0..50).map(|_| epsilon_greedy(&q, 1.0, &mut rng)).collect();
        let mut rng2 = crate::rng::rng(0);
        let _: Vec<usize> = (0..100)
            .map(|_| epsilon_greedy(&q, 0.0, &mut rng2))
            .collect();
        let b: Vec<usize> = (0..50)
            .map(|_| epsilon_greedy(&q, 1.0, &mut rng2))
            .collect();
        assert_eq!(a, b);
        assert!(a.contains(&0) && a.contains(&2));
    }
}
