//! MountainCar-v0 (Moore 1990) with Gymnasium 1.x dynamics.
//!
//! State `s = [position, velocity]` in f64; observations are its f32 rounding. Actions
//! 0, 1, 2 push left, not at all, right. One step, in this order:
//!
//! ```text
//! velocity ← clip(velocity + (a − 1)·0.001 − 0.0025·cos(3·position), −0.07, 0.07)
//! position ← clip(position + velocity, −1.2, 0.6)
//! if position = −1.2 and velocity < 0 then velocity ← 0      (inelastic left wall)
//! ```
//!
//! Reward −1 on every step. Terminates when `position ≥ 0.5` and `velocity ≥ 0`, truncated
//! after 200 steps. Reset: position uniform on `[−0.6, −0.4)` (our seeded ChaCha RNG),
//! velocity 0. Stepping a finished episode is [`EnvError::EpisodeFinished`].

use rand::Rng as _;

use super::{
    as_f32_obs, check_max_steps, check_state, discrete_action, Action, Env, EnvError, EpisodeClock,
    SetState, Space, Step, StepInfo,
};
use crate::rng::{rng, Rng};

const ID: &str = "MountainCar-v0";
const MIN_POSITION: f64 = -1.2;
const MAX_POSITION: f64 = 0.6;
const MAX_SPEED: f64 = 0.07;
const GOAL_POSITION: f64 = 0.5;
const GOAL_VELOCITY: f64 = 0.0;
const FORCE: f64 = 0.001;
const GRAVITY: f64 = 0.0025;
const RESET_LOW: f64 = -0.6;
const RESET_HIGH: f64 = -0.4;
/// Gymnasium's `max_episode_steps` for v0.
pub const MAX_EPISODE_STEPS: usize = 200;

/// The under-powered car in a valley.
#[derive(Clone, Debug)]
pub struct MountainCar {
    state: [f64; 2],
    clock: EpisodeClock,
    rng: Rng,
}

impl Default for MountainCar {
    fn default() -> Self {
        Self::new()
    }
}

/// `numpy.clip` for scalars.
fn clip(x: f64, lo: f64, hi: f64) -> f64 {
    x.max(lo).min(hi)
}

impl MountainCar {
    /// MountainCar-v0 with its 200-step limit. Its RNG starts from seed 0 until `reset(Some(_))`.
    pub fn new() -> Self {
        Self {
            state: [0.0; 2],
            clock: EpisodeClock::new(MAX_EPISODE_STEPS),
            rng: rng(0),
        }
    }

    /// MountainCar with another time limit (Gymnasium's `max_episode_steps`).
    pub fn with_max_episode_steps(max_steps: usize) -> Result<Self, EnvError> {
        let mut env = Self::new();
        env.clock = EpisodeClock::new(check_max_steps(ID, max_steps)?);
        Ok(env)
    }
}

/// Gymnasium's observation space: position and velocity (f32).
pub fn observation_space() -> Space {
    Space::Box {
        low: as_f32_obs(&[MIN_POSITION, -MAX_SPEED]),
        high: as_f32_obs(&[MAX_POSITION, MAX_SPEED]),
    }
}

impl Env for MountainCar {
    fn id(&self) -> &str {
        ID
    }

    fn observation_space(&self) -> Space {
        observation_space()
    }

    fn action_space(&self) -> Space {
        Space::Discrete { n: 3 }
    }

    fn reset(&mut self, seed: Option<u64>) -> Result<Vec<f64>, EnvError> {
        if let Some(seed) = seed {
            self.rng = rng(seed);
        }
        let position = RESET_LOW + (RESET_HIGH - RESET_LOW) * self.rng.random::<f64>();
        self.state = [position, 0.0];
        self.clock.restart();
        Ok(as_f32_obs(&self.state))
    }

    fn step(&mut self, action: &Action) -> Result<Step, EnvError> {
        let a = discrete_action(ID, action, 3)?;
        self.clock.check_running(ID)?;
        let [mut position, mut velocity] = self.state;
        // Same association as Gymnasium: the push and gravity terms are summed first.
        velocity += (a as f64 - 1.0) * FORCE + (3.0 * position).cos() * (-GRAVITY);
        velocity = clip(velocity, -MAX_SPEED, MAX_SPEED);
        position += velocity;
        position = clip(position, MIN_POSITION, MAX_POSITION);
        if position == MIN_POSITION && velocity < 0.0 {
            velocity = 0.0;
        }
        self.state = [position, velocity];
        let terminated = position >= GOAL_POSITION && velocity >= GOAL_VELOCITY;
        let truncated = self.clock.tick(terminated);
        Ok(Step {
            observation: as_f32_obs(&self.state),
            reward: -1.0,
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

impl SetState for MountainCar {
    fn state_dim(&self) -> usize {
        2
    }

    fn state(&self) -> Vec<f64> {
        self.clock.visible_state(&self.state)
    }

    fn set_state(&mut self, state: &[f64]) -> Result<Vec<f64>, EnvError> {
        check_state(ID, state, 2)?;
        self.state.copy_from_slice(state);
        self.clock.restart();
        Ok(as_f32_obs(&self.state))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn step(env: &mut MountainCar, a: usize) -> Step {
        env.step(&Action::Discrete(a)).unwrap()
    }

    #[test]
    fn one_step_matches_gymnasium() {
        // Gymnasium 1.4.0: e = gym.make("MountainCar-v0"); e.reset(seed=0)
        // e.unwrapped.state = np.array([-0.5, 0.01]); e.step(2); list(e.unwrapped.state)
        let mut env = MountainCar::new();
        env.set_state(&[-0.5, 0.01]).unwrap();
        let s = step(&mut env, 2);
        let want = [-0.48917684300416925, 0.010823156995830743];
        for (got, want) in env.state().iter().zip(want) {
            assert!((got - want).abs() < 1e-15, "{got} vs {want}");
        }
        assert_eq!((s.reward, s.terminated, s.truncated), (-1.0, false, false));
    }

    #[test]
    fn reset_is_within_bounds_with_zero_velocity() {
        let mut env = MountainCar::new();
        let mut positions = Vec::new();
        for seed in 0..200 {
            let obs = env.reset(Some(seed)).unwrap();
            assert!((-0.6..=-0.4).contains(&obs[0]) && obs[1] == 0.0, "{obs:?}");
            positions.push(obs[0]);
        }
        assert!(positions.iter().any(|&p| p < -0.58) && positions.iter().any(|&p| p > -0.42));
    }

    #[test]
    fn left_wall_stops_the_car_and_speed_is_clipped() {
        let mut env = MountainCar::new();
        env.set_state(&[-1.19, -0.05]).unwrap();
        let s = step(&mut env, 0);
        assert_eq!(env.state(), vec![MIN_POSITION, 0.0]);
        assert!(!s.terminated);
        env.set_state(&[-1.0, 0.07]).unwrap();
        step(&mut env, 2);
        assert_eq!(env.state()[1], MAX_SPEED);
        env.set_state(&[0.0, -0.07]).unwrap();
        step(&mut env, 0);
        assert_eq!(env.state()[1], -MAX_SPEED);
    }

    #[test]
    fn terminates_at_the_goal_only_moving_forward() {
        let mut env = MountainCar::new();
        env.set_state(&[0.49, 0.02]).unwrap();
        let s = step(&mut env, 2);
        assert!(s.terminated && s.reward == -1.0 && !s.truncated);
        // Past the flag but rolling back: not terminal.
        env.set_state(&[0.55, -0.001]).unwrap();
        assert!(!step(&mut env, 0).terminated);
        assert!(env.step(&Action::Discrete(0)).is_ok());
        // The right wall clips the position at 0.6.
        env.set_state(&[0.59, 0.07]).unwrap();
        assert!(step(&mut env, 2).terminated);
        assert_eq!(env.state()[0], MAX_POSITION);
    }

    #[test]
    fn truncates_at_200_then_errors() {
        let mut env = MountainCar::new();
        env.reset(Some(5)).unwrap();
        for t in 1..=MAX_EPISODE_STEPS {
            let s = step(&mut env, 1);
            assert!(!s.terminated);
            assert_eq!(s.truncated, t == MAX_EPISODE_STEPS, "step {t}");
        }
        let err = env.step(&Action::Discrete(1)).unwrap_err();
        assert_eq!(
            err.to_string(),
            "MountainCar-v0: step called on a finished episode; call reset first"
        );
    }

    #[test]
    fn bad_inputs_are_clear_errors() {
        let mut env = MountainCar::new();
        env.reset(Some(0)).unwrap();
        let e = env.step(&Action::Discrete(3)).unwrap_err().to_string();
        assert_eq!(
            e,
            "invalid action for MountainCar-v0: action 3 is out of range 0..3"
        );
        assert!(env.set_state(&[0.0]).is_err());
        assert!(env.set_state(&[f64::INFINITY, 0.0]).is_err());
    }
}
