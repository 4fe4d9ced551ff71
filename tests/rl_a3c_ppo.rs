//! A3C+PPO integration tests on a tiny deterministic continuous task (fast), independent
//! of the quantum sensor.

use qgail::envs::{Action, Env, EnvError, Space, Step, StepInfo};
use qgail::nn::Activation;
use qgail::rl::a3c_ppo::{evaluate, train, A3cPpoConfig, A3cPpoError};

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

fn envs(n: usize) -> Vec<Box<dyn Env>> {
    (0..n)
        .map(|_| Box::new(Reach { x: 0.0, t: 0 }) as Box<dyn Env>)
        .collect()
}

fn small_config() -> A3cPpoConfig {
    A3cPpoConfig {
        workers: 4,
        steps_per_worker: 20,
        iterations: 60,
        gamma: 0.9,
        gae_lambda: 1.0,
        clip: 0.2,
        epochs: 10,
        entropy_coef: 1e-3,
        value_coef: 0.5,
        normalize_advantages: true,
        policy_hidden: vec![32],
        value_hidden: vec![32],
        activation: Activation::Relu,
        policy_lr: 3e-3,
        value_lr: 3e-3,
        log_std_init: -0.5,
        log_std_final: None,
        max_grad_norm: 0.5,
        eval_every: 5,
        seed: 1,
    }
}

#[test]
fn a3c_ppo_learns_to_reach_and_is_reproducible() {
    let cfg = small_config();
    let mut eval_env = Reach { x: 0.0, t: 0 };
    let (untrained_return, ..) = {
        let p = qgail::rl::a3c_ppo::GaussianPolicy::new(
            2,
            &[32],
            1,
            Activation::Relu,
            -0.5,
            &mut qgail::rng::rng(0),
        )
        .unwrap();
        evaluate(&p, &mut eval_env, 0, 100).unwrap()
    };
    let out = train(&cfg, envs(4), &mut eval_env, |_| {}).unwrap();
    assert_eq!(out.env_steps, 4 * 20 * 60);
    assert_eq!(out.log.len(), 60);
    let (ret, final_x, steps) = evaluate(&out.policy, &mut eval_env, 0, 100).unwrap();
    assert_eq!(steps, 20);
    assert_eq!(final_x, out.best_eval_final_qfi);
    assert_eq!(ret, out.best_eval_return);
    // Untrained: x stays near 0, return ≈ −20. Optimal: −(0.81+0.64+…+0) ≈ −2.85.
    assert!(untrained_return < -15.0, "untrained {untrained_return}");
    assert!(
        final_x > 0.8 && ret > -6.0,
        "final x {final_x}, return {ret}"
    );
    let row = out.log.last().unwrap();
    for v in [
        row.policy_loss,
        row.value_loss,
        row.entropy,
        row.approx_kl,
        row.clip_fraction,
        row.explained_variance,
    ] {
        assert!(v.is_finite(), "{row:?}");
    }

    let again = train(&cfg, envs(4), &mut Reach { x: 0.0, t: 0 }, |_| {}).unwrap();
    let strip = |log: &[qgail::rl::a3c_ppo::A3cPpoLogRow]| -> Vec<String> {
        log.iter()
            .map(|r| {
                format!(
                    "{} {} {} {} {}",
                    r.policy_loss, r.value_loss, r.approx_kl, r.episodic_return, r.eval_return
                )
            })
            .collect()
    };
    assert!(
        strip(&out.log) == strip(&again.log),
        "a second run with the same seed differs"
    );
}

#[test]
fn a3c_ppo_rejects_discrete_actions_and_worker_mismatch() {
    let mut cfg = small_config();
    cfg.iterations = 1;
    let err = train(&cfg, envs(3), &mut Reach { x: 0.0, t: 0 }, |_| {})
        .err()
        .unwrap();
    assert!(
        err.to_string()
            .contains("4 workers configured but 3 environments"),
        "{err}"
    );
    let cart: Vec<Box<dyn Env>> = (0..4)
        .map(|_| qgail::envs::make("CartPole-v1").unwrap())
        .collect();
    let err = train(&cfg, cart, &mut Reach { x: 0.0, t: 0 }, |_| {})
        .err()
        .unwrap();
    assert!(matches!(err, A3cPpoError::Space { .. }), "{err}");
}

#[test]
fn annealed_log_std_follows_its_schedule() {
    let mut cfg = small_config();
    cfg.iterations = 3;
    cfg.eval_every = 1;
    cfg.log_std_final = Some(-2.0);
    let out = train(&cfg, envs(4), &mut Reach { x: 0.0, t: 0 }, |_| {}).unwrap();
    let stds: Vec<f64> = out.log.iter().map(|r| r.std_mean).collect();
    for (got, want) in stds.iter().zip([-0.5f64, -1.25, -2.0]) {
        assert!((got - want.exp()).abs() < 1e-6, "{stds:?}");
    }
}
