//! CartPole-v1 (Barto, Sutton & Anderson 1983) with Gymnasium 1.x dynamics.
//!
//! State `s = [x, ẋ, θ, θ̇]`, kept in f64; observations are the f32 rounding of `s`, as
//! Gymnasium returns them. With force `F = ±10 N`, `m_c = 1`, `m_p = 0.1`, `M = m_c + m_p`,
//! half-length `l = 0.5`, `g = 9.8`:
//!
//! ```text
//! temp = (F + m_p l θ̇² sin θ) / M
//! θ̈    = (g sin θ − cos θ · temp) / (l (4/3 − m_p cos² θ / M))
//! ẍ    = temp − m_p l θ̈ cos θ / M
//! ```
//!
//! followed by one explicit Euler step of `τ = 0.02 s` (positions from the *old*
//! velocities). Reward +1 on every step, the terminating one included. The episode
//! terminates when `|x| > 2.4` or `|θ| > 12°` and is truncated after 500 steps. Reset draws
//! each state component uniformly from `[-0.05, 0.05)` with our seeded ChaCha RNG.
//!
//! Gymnasium lets a finished episode be stepped further (reward 0 and a warning); we
//! return [`EnvError::EpisodeFinished`] instead.

use rand::Rng as _;

use super::{
    as_f32_obs, check_max_steps, check_state, discrete_action, Action, Env, EnvError, EpisodeClock,
    SetState, Space, Step, StepInfo,
};
use crate::rng::{rng, Rng};

const ID: &str = "CartPole-v1";
const GRAVITY: f64 = 9.8;
const MASS_CART: f64 = 1.0;
const MASS_POLE: f64 = 0.1;
const TOTAL_MASS: f64 = MASS_POLE + MASS_CART;
/// Half the pole's length.
const LENGTH: f64 = 0.5;
const POLEMASS_LENGTH: f64 = MASS_POLE * LENGTH;
const FORCE_MAG: f64 = 10.0;
/// Seconds between state updates.
const TAU: f64 = 0.02;
const X_THRESHOLD: f64 = 2.4;
/// 12 degrees, computed as Gymnasium does (`12 * 2 * pi / 360`).
const THETA_THRESHOLD: f64 = 12.0 * 2.0 * std::f64::consts::PI / 360.0;
const RESET_BOUND: f64 = 0.05;
/// Gymnasium's `max_episode_steps` for v1.
pub const MAX_EPISODE_STEPS: usize = 500;

/// The cart-pole balancing task.
#[derive(Clone, Debug)]
pub struct CartPole {
    state: [f64; 4],
    clock: EpisodeClock,
    rng: Rng,
}

impl Default for CartPole {
    fn default() -> Self {
        Self::new()
    }
}

impl CartPole {
    /// CartPole-v1 with its 500-step limit. Its RNG starts from seed 0 until `reset(Some(_))`.
    pub fn new() -> Self {
        Self {
            state: [0.0; 4],
            clock: EpisodeClock::new(MAX_EPISODE_STEPS),
            rng: rng(0),
        }
    }

    /// CartPole with another time limit (Gymnasium's `max_episode_steps`).
    pub fn with_max_episode_steps(max_steps: usize) -> Result<Self, EnvError> {
        let mut env = Self::new();
        env.clock = EpisodeClock::new(check_max_steps(ID, max_steps)?);
        Ok(env)
    }

    /// Derivatives `(ẍ, θ̈)` of the current state under force `force`.
    fn accelerations(&self, force: f64) -> (f64, f64) {
        let [_, _, theta, theta_dot] = self.state;
        let (sintheta, costheta) = (theta.sin(), theta.cos());
        let temp = (force + POLEMASS_LENGTH * (theta_dot * theta_dot) * sintheta) / TOTAL_MASS;
        let thetaacc = (GRAVITY * sintheta - costheta * temp)
            / (LENGTH * (4.0 / 3.0 - MASS_POLE * (costheta * costheta) / TOTAL_MASS));
        let xacc = temp - POLEMASS_LENGTH * thetaacc * costheta / TOTAL_MASS;
        (xacc, thetaacc)
    }

    fn observation(&self) -> Vec<f64> {
        as_f32_obs(&self.state)
    }
}

/// Gymnasium's observation space: x, ẋ, θ, θ̇ within twice the termination bounds (f32).
pub fn observation_space() -> Space {
    let high = [
        X_THRESHOLD * 2.0,
        f64::INFINITY,
        THETA_THRESHOLD * 2.0,
        f64::INFINITY,
    ];
    let high = as_f32_obs(&high);
    Space::Box {
        low: high.iter().map(|h| -h).collect(),
        high,
    }
}

impl Env for CartPole {
    fn id(&self) -> &str {
        ID
    }

    fn observation_space(&self) -> Space {
        observation_space()
    }

    fn action_space(&self) -> Space {
        Space::Discrete { n: 2 }
    }

    fn reset(&mut self, seed: Option<u64>) -> Result<Vec<f64>, EnvError> {
        if let Some(seed) = seed {
            self.rng = rng(seed);
        }
        for s in &mut self.state {
            *s = -RESET_BOUND + 2.0 * RESET_BOUND * self.rng.random::<f64>();
        }
        self.clock.restart();
        Ok(self.observation())
    }

    fn step(&mut self, action: &Action) -> Result<Step, EnvError> {
        let a = discrete_action(ID, action, 2)?;
        self.clock.check_running(ID)?;
        let force = if a == 1 { FORCE_MAG } else { -FORCE_MAG };
        let (xacc, thetaacc) = self.accelerations(force);
        let [x, x_dot, theta, theta_dot] = self.state;
        self.state = [
            x + TAU * x_dot,
            x_dot + TAU * xacc,
            theta + TAU * theta_dot,
            theta_dot + TAU * thetaacc,
        ];
        let [x, _, theta, _] = self.state;
        // Gymnasium's four comparisons, kept literally (they also treat NaN alike).
        #[allow(clippy::manual_range_contains)]
        let terminated = x < -X_THRESHOLD
            || x > X_THRESHOLD
            || theta < -THETA_THRESHOLD
            || theta > THETA_THRESHOLD;
        let truncated = self.clock.tick(terminated);
        Ok(Step {
            observation: self.observation(),
            reward: 1.0,
            terminated,
            truncated,
            info: StepInfo::default(),
        })
    }

    fn snapshot(&self) -> Result<super::EnvSnapshot, EnvError> {
        Ok(super::snapshot::classic(
            ID,
            &self.state,
            &self.clock,
            &self.rng,
        ))
    }

    fn restore(&mut self, s: &super::EnvSnapshot) -> Result<(), EnvError> {
        super::snapshot::restore_classic(s, ID, &mut self.state, &mut self.clock, &mut self.rng)
    }
}

impl SetState for CartPole {
    fn state_dim(&self) -> usize {
        4
    }

    fn state(&self) -> Vec<f64> {
        self.clock.visible_state(&self.state)
    }

    fn set_state(&mut self, state: &[f64]) -> Result<Vec<f64>, EnvError> {
        check_state(ID, state, 4)?;
        self.state.copy_from_slice(state);
        self.clock.restart();
        Ok(self.observation())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn step(env: &mut CartPole, a: usize) -> Step {
        env.step(&Action::Discrete(a)).unwrap()
    }

    #[test]
    fn one_step_matches_gymnasium() {
        // Gymnasium 1.4.0: e = gym.make("CartPole-v1"); e.reset(seed=0)
        // e.unwrapped.state = np.array([0.01, -0.02, 0.03, 0.04]); e.step(1)
        // list(e.unwrapped.state)
        let mut env = CartPole::new();
        env.set_state(&[0.01, -0.02, 0.03, 0.04]).unwrap();
        let s = step(&mut env, 1);
        let want = [
            0.009600000000000001,
            0.17467919574755525,
            0.030799999999999998,
            -0.2430687179600081,
        ];
        for (got, want) in env.state().iter().zip(want) {
            assert!((got - want).abs() < 1e-15, "{got} vs {want}");
        }
        assert_eq!(s.observation, as_f32_obs(&want));
        assert_eq!((s.reward, s.terminated, s.truncated), (1.0, false, false));
    }

    #[test]
    fn reset_is_within_bounds_and_seeded() {
        let mut env = CartPole::new();
        let mut all = Vec::new();
        for seed in 0..200 {
            let obs = env.reset(Some(seed)).unwrap();
            assert!(obs.iter().all(|x| (-0.05..0.05).contains(x)), "{obs:?}");
            all.extend(obs);
        }
        // Uniform on [-0.05, 0.05): both halves are used.
        assert!(all.iter().any(|&x| x > 0.04) && all.iter().any(|&x| x < -0.04));
        assert_eq!(env.reset(Some(3)).unwrap(), env.reset(Some(3)).unwrap());
        let a = env.reset(None).unwrap();
        assert_ne!(a, env.reset(None).unwrap());
    }

    #[test]
    fn terminates_just_past_thresholds() {
        let mut env = CartPole::new();
        // x = 2.39 moving right at 1 m/s: 2.39 + 0.02 = 2.41 > 2.4.
        env.set_state(&[2.39, 1.0, 0.0, 0.0]).unwrap();
        assert!(step(&mut env, 1).terminated);
        // Just inside: 2.38 + 0.02 = 2.40, not beyond the threshold.
        env.set_state(&[2.38, 1.0, 0.0, 0.0]).unwrap();
        assert!(!step(&mut env, 1).terminated);
        env.set_state(&[-2.39, -1.0, 0.0, 0.0]).unwrap();
        assert!(step(&mut env, 0).terminated);
        let th = THETA_THRESHOLD;
        env.set_state(&[0.0, 0.0, th - 0.001, 0.1]).unwrap();
        let s = step(&mut env, 1);
        assert!(s.terminated && s.reward == 1.0 && !s.truncated);
        env.set_state(&[0.0, 0.0, -th + 0.001, -0.1]).unwrap();
        assert!(step(&mut env, 0).terminated);
        assert!((THETA_THRESHOLD - 0.20943951023931953).abs() < 1e-16);
    }

    #[test]
    fn truncates_at_500_and_refuses_further_steps() {
        let mut env = CartPole::new();
        env.set_state(&[0.0; 4]).unwrap();
        // Pole stays balanced long enough with a simple angle controller.
        for t in 1..=MAX_EPISODE_STEPS {
            let st = env.state();
            let a = usize::from(st[2] + 0.5 * st[3] > 0.0);
            let s = step(&mut env, a);
            assert!(!s.terminated, "fell at step {t}");
            assert_eq!(s.truncated, t == MAX_EPISODE_STEPS, "step {t}");
        }
        let err = env.step(&Action::Discrete(0)).unwrap_err();
        assert_eq!(err, EnvError::EpisodeFinished { env: ID.into() });
        env.reset(Some(1)).unwrap();
        assert!(env.step(&Action::Discrete(0)).is_ok());
        let mut short = CartPole::with_max_episode_steps(3).unwrap();
        short.reset(Some(0)).unwrap();
        let flags: Vec<bool> = (0..3).map(|_| step(&mut short, 0).truncated).collect();
        assert_eq!(flags, [false, false, true]);
        assert!(CartPole::with_max_episode_steps(0).is_err());
    }

    #[test]
    fn bad_inputs_are_clear_errors() {
        let mut env = CartPole::new();
        assert_eq!(
            env.step(&Action::Discrete(0)).unwrap_err().to_string(),
            "CartPole-v1: step called before reset"
        );
        env.reset(Some(0)).unwrap();
        let e = env.step(&Action::Discrete(2)).unwrap_err().to_string();
        assert_eq!(
            e,
            "invalid action for CartPole-v1: action 2 is out of range 0..2"
        );
        assert!(env.step(&Action::Continuous(vec![0.5])).is_err());
        let e = env.set_state(&[0.0; 3]).unwrap_err().to_string();
        assert_eq!(
            e,
            "invalid state for CartPole-v1: expected 4 components, got 3"
        );
        let e = env
            .set_state(&[0.0, f64::NAN, 0.0, 0.0])
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "invalid state for CartPole-v1: component 1 is NaN (must be finite)"
        );
        // A rejected action leaves the episode usable.
        assert!(env.step(&Action::Discrete(1)).is_ok());
    }

    #[test]
    fn spaces_match_gymnasium() {
        let env = CartPole::new();
        assert_eq!(env.action_space(), Space::Discrete { n: 2 });
        let Space::Box { low, high } = env.observation_space() else {
            panic!()
        };
        assert_eq!(high[0], 4.8f32 as f64);
        assert_eq!(high[2], 0.41887903f32 as f64);
        assert!(high[1].is_infinite() && low[3] == f64::NEG_INFINITY);
    }
}
