//! DQN integration tests on a tiny deterministic chain MDP (fast), independent of the
//! classic-control environments.

use qgail_core::envs::{Action, Env, EnvError, Space, Step, StepInfo};
use qgail_core::rl::dqn::{train, DqnConfig, Exploration};
use qgail_core::rl::episodes::{mean_return, run_episodes, EpisodeOptions};

/// States 0..len on a line, start at 0; action 1 moves right, 0 moves left (floor 0).
/// Reward −1 per step, termination on reaching `len − 1`, truncation after 30 steps.
/// The optimal return is −(len − 1).
struct Chain {
    len: usize,
    pos: usize,
    t: usize,
    continuous: bool,
}

impl Chain {
    fn new(len: usize) -> Self {
        Self {
            len,
            pos: 0,
            t: 0,
            continuous: false,
        }
    }
    fn obs(&self) -> Vec<f64> {
        (0..self.len)
            .map(|i| if i == self.pos { 1.0 } else { 0.0 })
            .collect()
    }
}

impl Env for Chain {
    fn id(&self) -> &str {
        "Chain"
    }
    fn observation_space(&self) -> Space {
        Space::Box {
            low: vec![0.0; self.len],
            high: vec![1.0; self.len],
        }
    }
    fn action_space(&self) -> Space {
        if self.continuous {
            Space::Box {
                low: vec![-1.0],
                high: vec![1.0],
            }
        } else {
            Space::Discrete { n: 2 }
        }
    }
    fn reset(&mut self, _seed: Option<u64>) -> Result<Vec<f64>, EnvError> {
        self.pos = 0;
        self.t = 0;
        Ok(self.obs())
    }
    fn step(&mut self, action: &Action) -> Result<Step, EnvError> {
        match action {
            Action::Discrete(1) => self.pos += 1,
            Action::Discrete(0) => self.pos = self.pos.saturating_sub(1),
            other => {
                return Err(EnvError::InvalidAction {
                    env: "Chain".into(),
                    reason: format!("{other:?}"),
                })
            }
        }
        self.t += 1;
        let terminated = self.pos == self.len - 1;
        Ok(Step {
            observation: self.obs(),
            reward: -1.0,
            terminated,
            truncated: !terminated && self.t >= 30,
            info: StepInfo::default(),
        })
    }
}

fn small_config() -> DqnConfig {
    DqnConfig {
        total_timesteps: 3_000,
        hidden: vec![32],
        learning_rate: 1e-2,
        buffer_size: 2_000,
        learning_starts: 200,
        batch_size: 32,
        gamma: 0.9,
        train_freq: 2,
        gradient_steps: 1,
        target_update_interval: 100,
        tau: 1.0,
        exploration: Exploration::Linear {
            start: 1.0,
            end: 0.05,
            fraction: 0.3,
        },
        max_grad_norm: 10.0,
        eval_every: 500,
        eval_episodes: 2,
        seed: 3,
    }
}

fn chain(len: usize, continuous: bool) -> impl Fn() -> Result<Box<dyn Env>, EnvError> {
    move || {
        let mut c = Chain::new(len);
        c.continuous = continuous;
        Ok(Box::new(c) as Box<dyn Env>)
    }
}

#[test]
fn dqn_solves_the_chain_and_is_reproducible() {
    let cfg = small_config();
    let out = train(&cfg, &chain(6, false), |_| {}).unwrap();
    assert_eq!(out.env_steps, 3_000);
    assert_eq!(out.gradient_steps, (3_000 - 200) / 2);
    assert_eq!(out.log.len(), 6);
    assert_eq!(out.best_eval_return, -5.0);
    let eps = run_episodes(
        &chain(6, false),
        &out.q_net,
        &EpisodeOptions::evaluation(3, 0),
    )
    .unwrap();
    assert_eq!(mean_return(&eps), -5.0);
    // Q(s0, right) ≈ −(1 + γ + … + γ⁴) = −4.0951 for the optimal policy with γ = 0.9.
    let q = out.q_net.q_values(&Chain::new(6).obs()).unwrap();
    assert!((q[1] as f64 + 4.0951).abs() < 0.5, "Q(s0) = {q:?}");

    let again = train(&cfg, &chain(6, false), |_| {}).unwrap();
    assert_eq!(
        out.log.iter().map(|r| r.loss).collect::<Vec<_>>(),
        again.log.iter().map(|r| r.loss).collect::<Vec<_>>()
    );
}

#[test]
fn dqn_rejects_continuous_actions_and_bad_config() {
    let err = train(&small_config(), &chain(4, true), |_| {})
        .err()
        .unwrap();
    assert!(err.to_string().contains("discrete action space"), "{err}");

    let mut cfg = small_config();
    cfg.tau = 0.0;
    let err = train(&cfg, &chain(4, false), |_| {}).err().unwrap();
    assert!(err.to_string().contains("`tau`"), "{err}");
}

#[test]
fn a_huge_learning_rate_stops_with_the_step_and_the_cause() {
    let mut cfg = small_config();
    cfg.learning_rate = 1e30;
    cfg.max_grad_norm = 0.0;
    let err = train(&cfg, &chain(6, false), |_| {})
        .err()
        .unwrap()
        .to_string();
    assert!(err.starts_with("training diverged at iteration"), "{err}");
    assert!(err.contains("learning_rate"), "{err}");
}
