//! A3C+PPO integration tests on a tiny deterministic continuous task (fast), independent
//! of the quantum sensor.

use qgail_core::envs::{Action, Env, EnvError, Space, Step, StepInfo};
use qgail_core::nn::Activation;
use qgail_core::rl::a3c_ppo::{train, A3cPpoConfig, A3cPpoLogRow};
use qgail_core::rl::episodes::{run_episodes, EpisodeOptions};
use qgail_core::rl::ppo::{AdvNorm, Minibatches, PpoConfig};

/// x₀ = 0, x ← x + 0.1·clip(a, −1, 1), reward −(x − 1)², 20 steps then truncation. Like the
/// sensor it is deterministic and reports a figure of merit at every step (here `x`, in the
/// `qfi` slot). The best policy pushes right for 10 steps, then holds: final x = 1.
struct Reach {
    x: f64,
    t: usize,
}

impl Env for Reach {
    fn id(&self) -> &str {
        "Reach"
    }
    fn observation_space(&self) -> Space {
        Space::Box {
            low: vec![-2.0, 0.0],
            high: vec![2.0, 1.0],
        }
    }
    fn action_space(&self) -> Space {
        Space::Box {
            low: vec![-1.0],
            high: vec![1.0],
        }
    }
    fn reset(&mut self, _seed: Option<u64>) -> Result<Vec<f64>, EnvError> {
        (self.x, self.t) = (0.0, 0);
        Ok(vec![0.0, 0.0])
    }
    fn step(&mut self, action: &Action) -> Result<Step, EnvError> {
        let Action::Continuous(a) = action else {
            return Err(EnvError::InvalidAction {
                env: "Reach".into(),
                reason: "continuous".into(),
            });
        };
        self.x += 0.1 * a[0].clamp(-1.0, 1.0);
        self.t += 1;
        Ok(Step {
            observation: vec![self.x, self.t as f64 / 20.0],
            reward: -(self.x - 1.0).powi(2),
            terminated: false,
            truncated: self.t == 20,
            info: StepInfo { qfi: Some(self.x) },
        })
    }
}

fn reach() -> Result<Box<dyn Env>, EnvError> {
    Ok(Box::new(Reach { x: 0.0, t: 0 }))
}

fn small_config() -> A3cPpoConfig {
    A3cPpoConfig {
        workers: 4,
        steps_per_worker: 20,
        iterations: 60,
        ppo: PpoConfig {
            gamma: 0.9,
            gae_lambda: 1.0,
            clip_coef: 0.2,
            epochs: 10,
            minibatches: Minibatches::PerEnv,
            ent_coef: 1e-3,
            vf_coef: 0.5,
            norm_adv: AdvNorm::Batch,
            ..PpoConfig::default()
        },
        policy_hidden: vec![32],
        value_hidden: vec![32],
        activation: Activation::Relu,
        policy_lr: 3e-3,
        value_lr: 3e-3,
        log_std_init: -0.5,
        anneal_log_std: false,
        log_std_final: -0.5,
        max_grad_norm: 0.5,
        eval_every: 5,
        seed: 1,
    }
}

/// One deterministic episode of `policy`: (return, final x).
fn episode(policy: &dyn qgail_core::policy::Policy) -> (f64, f64) {
    let ep = run_episodes(&reach, policy, &EpisodeOptions::evaluation(1, 0))
        .unwrap()
        .remove(0);
    assert_eq!(ep.len(), 20);
    (ep.total_reward(), ep.final_qfi().unwrap())
}

fn run(cfg: &A3cPpoConfig) -> (qgail_core::rl::a3c_ppo::A3cPpoOutcome, Vec<A3cPpoLogRow>) {
    let mut log = Vec::new();
    let out = train(cfg, &reach, |r| log.push(r.clone())).unwrap();
    (out, log)
}

#[test]
fn a3c_ppo_learns_to_reach_and_is_reproducible() {
    let cfg = small_config();
    let untrained = qgail_core::policy::MlpPolicy::new(
        2,
        &reach().unwrap().action_space(),
        &qgail_core::policy::MlpPolicyConfig {
            hidden: vec![32],
            activation: Activation::Relu,
            init_log_std: -0.5,
            init: qgail_core::policy::MlpInit::Orthogonal,
        },
        &mut qgail_core::rng::rng(0),
        &candle_core::Device::Cpu,
    )
    .unwrap();
    let (untrained_return, _) = episode(&untrained);
    let (out, log) = run(&cfg);
    assert_eq!(out.env_steps, 4 * 20 * 60);
    assert_eq!(log.len(), 60);
    let (ret, final_x) = episode(&out.policy);
    assert_eq!(final_x, out.best_eval_final_qfi);
    assert_eq!(ret, out.best_eval_return);
    // Untrained: x stays near 0, return ≈ −20. Optimal: −(0.81+0.64+…+0) ≈ −2.85.
    assert!(untrained_return < -15.0, "untrained {untrained_return}");
    assert!(
        final_x > 0.8 && ret > -6.0,
        "final x {final_x}, return {ret}"
    );
    let row = log.last().unwrap();
    assert!(
        row.clip_fraction > 0.0 && row.clip_fraction < 1.0,
        "{row:?}"
    );
    assert!(
        row.explained_variance > 0.5,
        "the critic has learnt the return: {row:?}"
    );

    let (_, again) = run(&cfg);
    let untimed = |log: &[A3cPpoLogRow]| -> Vec<String> {
        log.iter()
            .map(|r| {
                format!(
                    "{:?}",
                    A3cPpoLogRow {
                        steps_per_second: 0.0,
                        wall_seconds: 0.0,
                        ..r.clone()
                    }
                )
            })
            .collect()
    };
    assert!(
        untimed(&log) == untimed(&again),
        "a second run with the same seed differs"
    );
}

#[test]
fn a3c_ppo_rejects_discrete_actions() {
    let mut cfg = small_config();
    cfg.iterations = 1;
    let cart = || qgail_core::envs::make("CartPole-v1");
    let err = train(&cfg, &cart, |_| {}).err().unwrap().to_string();
    assert!(err.contains("continuous (box) action space"), "{err}");
}

#[test]
fn annealed_log_std_follows_its_schedule() {
    let mut cfg = small_config();
    cfg.iterations = 3;
    cfg.eval_every = 1;
    cfg.anneal_log_std = true;
    cfg.log_std_final = -2.0;
    let (_, log) = run(&cfg);
    let stds: Vec<f64> = log.iter().map(|r| r.std_mean).collect();
    for (got, want) in stds.iter().zip([-0.5f64, -1.25, -2.0]) {
        assert!((got - want.exp()).abs() < 1e-6, "{stds:?}");
    }
}
