//! Acrobot-v1 (Sutton 1996; Sutton & Barto's "book" dynamics) as in Gymnasium 1.x.
//!
//! State `s = [θ1, θ2, θ̇1, θ̇2]` in f64. Actions 0, 1, 2 apply torque −1, 0, +1 to the
//! joint between the links. Both links have mass 1, length 1, centre of mass at 0.5 and
//! moment of inertia 1; `g = 9.8`. The equations of motion (book variant) are
//!
//! ```text
//! d1  = m1 lc1² + m2 (l1² + lc2² + 2 l1 lc2 cos θ2) + I1 + I2
//! d2  = m2 (lc2² + l1 lc2 cos θ2) + I2
//! φ2  = m2 lc2 g cos(θ1 + θ2 − π/2)
//! φ1  = −m2 l1 lc2 θ̇2² sin θ2 − 2 m2 l1 lc2 θ̇2 θ̇1 sin θ2 + (m1 lc1 + m2 l1) g cos(θ1 − π/2) + φ2
//! θ̈2  = (τ + d2/d1 φ1 − m2 l1 lc2 θ̇1² sin θ2 − φ2) / (m2 lc2² + I2 − d2²/d1)
//! θ̈1  = −(d2 θ̈2 + φ1) / d1
//! ```
//!
//! integrated by one classical RK4 step over `dt = 0.2 s` with the torque held fixed.
//! Afterwards the angles are wrapped into `[−π, π]` (by repeated ±2π, as Gymnasium does) and
//! the velocities bounded to `|θ̇1| ≤ 4π`, `|θ̇2| ≤ 9π`. The observation is
//! `[cos θ1, sin θ1, cos θ2, sin θ2, θ̇1, θ̇2]` rounded to f32. Terminates when the tip is
//! higher than one link above the pivot, `−cos θ1 − cos(θ2 + θ1) > 1` (reward 0 on that
//! step, −1 otherwise); truncated after 500 steps. Reset draws each state component
//! uniformly from `[−0.1, 0.1)` (our seeded ChaCha RNG) and rounds it to f32, as Gymnasium
//! stores the reset state in float32. Stepping a finished episode is
//! [`EnvError::EpisodeFinished`].

use std::f64::consts::PI;

use rand::Rng as _;

use super::{
    check_max_steps, check_state, discrete_action, Action, Env, EnvError, EpisodeClock, SetState,
    Space, Step, StepInfo,
};
use crate::rng::{rng, Rng};

const ID: &str = "Acrobot-v1";
/// Integration time step (s).
const DT: f64 = 0.2;
const LINK_LENGTH_1: f64 = 1.0;
const LINK_MASS_1: f64 = 1.0;
const LINK_MASS_2: f64 = 1.0;
const LINK_COM_POS_1: f64 = 0.5;
const LINK_COM_POS_2: f64 = 0.5;
const LINK_MOI: f64 = 1.0;
const GRAVITY: f64 = 9.8;
const MAX_VEL_1: f64 = 4.0 * PI;
const MAX_VEL_2: f64 = 9.0 * PI;
const AVAIL_TORQUE: [f64; 3] = [-1.0, 0.0, 1.0];
const RESET_BOUND: f64 = 0.1;
/// Largest accepted |angle| in `set_state`: wrapping subtracts 2π once per turn.
const MAX_ANGLE: f64 = 1e6;
/// Gymnasium's `max_episode_steps` for v1.
pub const MAX_EPISODE_STEPS: usize = 500;

/// The two-link underactuated pendulum swing-up task.
#[derive(Clone, Debug)]
pub struct Acrobot {
    state: [f64; 4],
    clock: EpisodeClock,
    rng: Rng,
}

impl Default for Acrobot {
    fn default() -> Self {
        Self::new()
    }
}

/// Time derivative of `[θ1, θ2, θ̇1, θ̇2]` under torque `a` (book dynamics).
fn dsdt(s: [f64; 4], a: f64) -> [f64; 4] {
    let (m1, m2, l1) = (LINK_MASS_1, LINK_MASS_2, LINK_LENGTH_1);
    let (lc1, lc2, i1, i2, g) = (LINK_COM_POS_1, LINK_COM_POS_2, LINK_MOI, LINK_MOI, GRAVITY);
    let [theta1, theta2, dtheta1, dtheta2] = s;
    let d1 =
        m1 * (lc1 * lc1) + m2 * (l1 * l1 + lc2 * lc2 + 2.0 * l1 * lc2 * theta2.cos()) + i1 + i2;
    let d2 = m2 * (lc2 * lc2 + l1 * lc2 * theta2.cos()) + i2;
    let phi2 = m2 * lc2 * g * (theta1 + theta2 - PI / 2.0).cos();
    let phi1 = -m2 * l1 * lc2 * (dtheta2 * dtheta2) * theta2.sin()
        - 2.0 * m2 * l1 * lc2 * dtheta2 * dtheta1 * theta2.sin()
        + (m1 * lc1 + m2 * l1) * g * (theta1 - PI / 2.0).cos()
        + phi2;
    let ddtheta2 = (a + d2 / d1 * phi1 - m2 * l1 * lc2 * (dtheta1 * dtheta1) * theta2.sin() - phi2)
        / (m2 * (lc2 * lc2) + i2 - (d2 * d2) / d1);
    let ddtheta1 = -(d2 * ddtheta2 + phi1) / d1;
    [dtheta1, dtheta2, ddtheta1, ddtheta2]
}

/// One classical Runge–Kutta step of length `dt`.
fn rk4(y0: [f64; 4], a: f64, dt: f64) -> [f64; 4] {
    let dt2 = dt / 2.0;
    let shifted = |k: [f64; 4], h: f64| std::array::from_fn(|i| y0[i] + h * k[i]);
    let k1 = dsdt(y0, a);
    let k2 = dsdt(shifted(k1, dt2), a);
    let k3 = dsdt(shifted(k2, dt2), a);
    let k4 = dsdt(shifted(k3, dt), a);
    std::array::from_fn(|i| y0[i] + dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]))
}

/// Bring `x` into `[lo, hi]` by whole periods `hi − lo`, one at a time (Gymnasium's `wrap`).
fn wrap(mut x: f64, lo: f64, hi: f64) -> f64 {
    let period = hi - lo;
    while x > hi {
        x -= period;
    }
    while x < lo {
        x += period;
    }
    x
}

/// Clamp `x` into `[lo, hi]` (Gymnasium's `bound`).
fn bound(x: f64, lo: f64, hi: f64) -> f64 {
    x.max(lo).min(hi)
}

impl Acrobot {
    /// Acrobot-v1 with its 500-step limit. Its RNG starts from seed 0 until `reset(Some(_))`.
    pub fn new() -> Self {
        Self {
            state: [0.0; 4],
            clock: EpisodeClock::new(MAX_EPISODE_STEPS),
            rng: rng(0),
        }
    }

    /// Acrobot with another time limit (Gymnasium's `max_episode_steps`).
    pub fn with_max_episode_steps(max_steps: usize) -> Result<Self, EnvError> {
        let mut env = Self::new();
        env.clock = EpisodeClock::new(check_max_steps(ID, max_steps)?);
        Ok(env)
    }

    fn observation(&self) -> Vec<f64> {
        let [t1, t2, dt1, dt2] = self.state;
        [t1.cos(), t1.sin(), t2.cos(), t2.sin(), dt1, dt2]
            .iter()
            .map(|&x| x as f32 as f64)
            .collect()
    }

    fn terminal(&self) -> bool {
        let [t1, t2, _, _] = self.state;
        -t1.cos() - (t2 + t1).cos() > 1.0
    }
}

/// Gymnasium's observation space: cos/sin of both angles and the two velocities (f32).
pub fn observation_space() -> Space {
    let high: Vec<f64> = [1.0, 1.0, 1.0, 1.0, MAX_VEL_1, MAX_VEL_2]
        .iter()
        .map(|&x| x as f32 as f64)
        .collect();
    Space::Box {
        low: high.iter().map(|h| -h).collect(),
        high,
    }
}

impl Env for Acrobot {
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
        for s in &mut self.state {
            let u = -RESET_BOUND + 2.0 * RESET_BOUND * self.rng.random::<f64>();
            *s = u as f32 as f64;
        }
        self.clock.restart();
        Ok(self.observation())
    }

    fn step(&mut self, action: &Action) -> Result<Step, EnvError> {
        let a = discrete_action(ID, action, 3)?;
        self.clock.check_running(ID)?;
        let mut ns = rk4(self.state, AVAIL_TORQUE[a], DT);
        ns[0] = wrap(ns[0], -PI, PI);
        ns[1] = wrap(ns[1], -PI, PI);
        ns[2] = bound(ns[2], -MAX_VEL_1, MAX_VEL_1);
        ns[3] = bound(ns[3], -MAX_VEL_2, MAX_VEL_2);
        self.state = ns;
        let terminated = self.terminal();
        let truncated = self.clock.tick(terminated);
        Ok(Step {
            observation: self.observation(),
            reward: if terminated { 0.0 } else { -1.0 },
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

impl SetState for Acrobot {
    fn state_dim(&self) -> usize {
        4
    }

    fn state(&self) -> Vec<f64> {
        self.clock.visible_state(&self.state)
    }

    fn set_state(&mut self, state: &[f64]) -> Result<Vec<f64>, EnvError> {
        check_state(ID, state, 4)?;
        if let Some(i) = state[..2].iter().position(|x| x.abs() > MAX_ANGLE) {
            return Err(EnvError::InvalidState {
                env: ID.to_string(),
                reason: format!(
                    "angle {i} is {} (|angle| must be at most {MAX_ANGLE:e})",
                    state[i]
                ),
            });
        }
        self.state.copy_from_slice(state);
        self.clock.restart();
        Ok(self.observation())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn step(env: &mut Acrobot, a: usize) -> Step {
        env.step(&Action::Discrete(a)).unwrap()
    }

    #[test]
    fn one_step_matches_gymnasium() {
        // Gymnasium 1.4.0: e = gym.make("Acrobot-v1"); e.reset(seed=0)
        // e.unwrapped.state = np.array([0.1, -0.2, 0.3, -0.4]); e.step(0)
        // list(e.unwrapped.state)
        let mut env = Acrobot::new();
        env.set_state(&[0.1, -0.2, 0.3, -0.4]).unwrap();
        let s = step(&mut env, 0);
        let want = [
            0.1544280535176176,
            -0.2796784625217692,
            0.23102745634235644,
            -0.37533176739803126,
        ];
        for (got, want) in env.state().iter().zip(want) {
            assert!((got - want).abs() < 1e-14, "{got} vs {want}");
        }
        assert_eq!(s.observation.len(), 6);
        assert_eq!((s.reward, s.terminated, s.truncated), (-1.0, false, false));
    }

    #[test]
    fn reset_is_within_bounds_and_float32() {
        let mut env = Acrobot::new();
        for seed in 0..200 {
            let obs = env.reset(Some(seed)).unwrap();
            let st = env.state();
            assert!(st.iter().all(|x| (-0.1..0.1).contains(x)), "{st:?}");
            assert!(st.iter().all(|&x| x == x as f32 as f64));
            assert!(obs[0] > 0.99 && obs[2] > 0.99 && obs[4].abs() < 0.1 && obs[5].abs() < 0.1);
        }
    }

    #[test]
    fn angles_wrap_and_velocities_are_bounded() {
        let mut env = Acrobot::new();
        env.set_state(&[PI - 0.01, -PI + 0.01, 3.0, -3.0]).unwrap();
        step(&mut env, 1);
        let st = env.state();
        assert!(st[0] < 0.0 && st[0] >= -PI, "θ1 wrapped: {st:?}");
        assert!(st[1] > 0.0 && st[1] <= PI, "θ2 wrapped: {st:?}");
        env.set_state(&[0.0, 0.0, 100.0, -100.0]).unwrap();
        step(&mut env, 2);
        let st = env.state();
        assert_eq!((st[2].abs(), st[3].abs()), (MAX_VEL_1, MAX_VEL_2));
        assert!((wrap(3.0 * PI - 0.5, -PI, PI) - (PI - 0.5)).abs() < 1e-12);
        assert!((wrap(-5.0 * PI + 0.5, -PI, PI) - (-PI + 0.5)).abs() < 1e-12);
    }

    #[test]
    fn terminates_when_tip_is_above_the_line() {
        // Both links pointing straight up: -cos(pi) - cos(2 pi) = 2 > 1.
        let mut env = Acrobot::new();
        env.set_state(&[PI, 0.0, 0.0, 0.0]).unwrap();
        let s = step(&mut env, 1);
        assert!(s.terminated && s.reward == 0.0);
        assert!(env.step(&Action::Discrete(1)).is_err());
        // Hanging down at rest: not terminal.
        env.set_state(&[0.0, 0.0, 0.0, 0.0]).unwrap();
        let s = step(&mut env, 1);
        assert!(!s.terminated && s.reward == -1.0);
    }

    #[test]
    fn truncates_at_500() {
        let mut env = Acrobot::new();
        env.set_state(&[0.0; 4]).unwrap();
        for t in 1..=MAX_EPISODE_STEPS {
            let s = step(&mut env, 1);
            assert!(!s.terminated);
            assert_eq!(s.truncated, t == MAX_EPISODE_STEPS, "step {t}");
        }
        assert!(matches!(
            env.step(&Action::Discrete(1)),
            Err(EnvError::EpisodeFinished { .. })
        ));
    }

    #[test]
    fn bad_inputs_are_clear_errors() {
        let mut env = Acrobot::new();
        assert!(matches!(
            env.step(&Action::Discrete(0)),
            Err(EnvError::NotReset { .. })
        ));
        env.reset(Some(0)).unwrap();
        assert!(env.step(&Action::Discrete(7)).is_err());
        assert!(env.step(&Action::Continuous(vec![1.0])).is_err());
        assert!(env.set_state(&[0.0; 6]).is_err());
        let e = env
            .set_state(&[1e9, 0.0, 0.0, 0.0])
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("invalid state for Acrobot-v1: angle 0"),
            "{e}"
        );
    }
}
