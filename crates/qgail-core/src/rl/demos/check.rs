//! Checks of demonstrations: shapes and finite values ([`Demonstrations::validate`]) and
//! agreement with an environment's spaces ([`Demonstrations::validate_for`]). Each message
//! names the array and the row (and column), so an outlier can be found in the file.

use super::{DemoActions, Demonstrations};
use crate::envs::Space;

/// An unbounded observation or action component beyond this magnitude is rejected by
/// [`Demonstrations::validate_for`]: no task here comes near it (CartPole's velocities stay
/// within ±10), and such values dominate the discriminator's normalisation statistics.
pub const UNBOUNDED_MAX: f64 = 1e6;

/// `episode_lengths` must sum (without overflow) to the number of steps.
pub(super) fn lengths_match(lengths: &[usize], steps: usize) -> Result<(), String> {
    let total = lengths.iter().try_fold(0usize, |a, &l| a.checked_add(l));
    match total {
        Some(t) if t == steps => Ok(()),
        Some(t) => Err(format!(
            "`episode_lengths` sum to {t} but there are {steps} steps"
        )),
        None => Err("`episode_lengths` sum beyond any possible number of steps".into()),
    }
}

/// The first value of a row-major `[rows, dim]` array that is not finite (or, with
/// `f32_range`, beyond float32's range), as a message.
fn finite(name: &str, v: &[f64], dim: usize, f32_range: bool) -> Result<(), String> {
    let limit = if f32_range { f32::MAX as f64 } else { f64::MAX };
    let fits = |x: f64| x.is_finite() && x.abs() <= limit;
    match v.iter().position(|&x| !fits(x)) {
        None => Ok(()),
        Some(k) => {
            let at = place(k, dim);
            let x = v[k];
            Err(if x.is_finite() {
                format!("`{name}` {at} is {}, beyond float32's range (±3.4e38) that the networks compute in", num(x))
            } else {
                format!("`{name}` {at} is not finite ({x})")
            })
        }
    }
}

/// A value as a person would write it: plain, or in exponent form when huge or tiny.
fn num(x: f64) -> String {
    if x != 0.0 && !(1e-4..1e6).contains(&x.abs()) {
        format!("{x:e}")
    } else {
        format!("{x}")
    }
}

fn place(k: usize, dim: usize) -> String {
    if dim > 1 {
        format!("row {} column {}", k / dim, k % dim)
    } else {
        format!("row {k}")
    }
}

/// The accepted interval of a component with bounds `[lo, hi]`: one width beyond each
/// finite bound, `±UNBOUNDED_MAX` on an infinite side.
fn accepted(lo: f64, hi: f64) -> (f64, f64) {
    let w = if lo.is_finite() && hi.is_finite() {
        hi - lo
    } else {
        0.0
    };
    let lo = if lo.is_finite() {
        lo - w
    } else {
        -UNBOUNDED_MAX
    };
    let hi = if hi.is_finite() {
        hi + w
    } else {
        UNBOUNDED_MAX
    };
    (lo, hi)
}

fn within(name: &str, env: &str, v: &[f64], low: &[f64], high: &[f64]) -> Result<(), String> {
    let dim = low.len();
    for (k, &x) in v.iter().enumerate() {
        let c = k % dim;
        let (lo, hi) = accepted(low[c], high[c]);
        if !(lo..=hi).contains(&x) {
            return Err(format!(
                "`{name}` {} is {}, far outside {env}'s bounds [{}, {}] of that component \
                 (accepted: [{lo}, {hi}]); the file was not recorded on {env}, or is corrupt",
                place(k, dim),
                num(x),
                low[c],
                high[c]
            ));
        }
    }
    Ok(())
}

impl Demonstrations {
    /// Consistency of shapes and values: lengths agree, every value of every array is
    /// finite, and observations and continuous actions (the networks' inputs, computed in
    /// float32) are within float32's range. The message names the array and the row.
    pub fn validate(&self) -> Result<(), String> {
        let n = self.num_steps();
        if self.obs_dim == 0 && n > 0 {
            return Err("`observations` has zero columns".into());
        }
        if self.observations.len() != n.saturating_mul(self.obs_dim) {
            return Err(format!(
                "`observations` has {} rows but `rewards` has {n}",
                self.observations.len() / self.obs_dim.max(1)
            ));
        }
        let n_act = match &self.actions {
            DemoActions::Discrete(a) => a.len(),
            DemoActions::Continuous { dim, data } => data.len() / dim.max(&1),
        };
        if n_act != n {
            return Err(format!("`actions` has {n_act} rows but `rewards` has {n}"));
        }
        match &self.actions {
            DemoActions::Discrete(a) => {
                if let Some(k) = a.iter().position(|&x| x < 0) {
                    return Err(format!("`actions` row {k} is the negative index {}", a[k]));
                }
            }
            DemoActions::Continuous { dim, data } => {
                if *dim == 0 && n > 0 {
                    return Err("`actions` has zero columns".into());
                }
                finite("actions", data, *dim, true)?;
            }
        }
        lengths_match(&self.episode_lengths, n)?;
        let episodes = self.episode_lengths.len();
        for (name, flags) in [
            ("terminated", &self.terminated),
            ("truncated", &self.truncated),
        ] {
            if let Some(f) = flags.as_ref().filter(|f| f.len() != episodes) {
                return Err(format!(
                    "`{name}` has {} entries but `episode_lengths` has {episodes}",
                    f.len()
                ));
            }
        }
        if let (Some(a), Some(b)) = (&self.terminated, &self.truncated) {
            if let Some(k) = (0..episodes).find(|&k| a[k] && b[k]) {
                return Err(format!(
                    "episode {k} is flagged both `terminated` and `truncated`; an episode ends one way"
                ));
            }
        }
        if self.episode_returns.len() != self.episode_lengths.len() {
            return Err(format!(
                "`episode_returns` has {} entries but `episode_lengths` has {}",
                self.episode_returns.len(),
                self.episode_lengths.len()
            ));
        }
        finite("observations", &self.observations, self.obs_dim, true)?;
        finite("rewards", &self.rewards, 1, false)?;
        finite("episode_returns", &self.episode_returns, 1, false)?;
        if let Some(q) = &self.qfi {
            if q.len() != n {
                return Err(format!(
                    "`qfi` has {} entries but there are {n} steps",
                    q.len()
                ));
            }
            finite("qfi", q, 1, false)?;
        }
        Ok(())
    }

    /// [`validate`](Self::validate), then agreement with the environment the file is used
    /// on: the observation width, every observation component within one bound-width of the
    /// environment's observation bounds (within ±[`UNBOUNDED_MAX`] on an unbounded side),
    /// discrete actions within `0..n`, continuous actions of the right width and within
    /// the same tolerance of the action bounds. The message names the array, row and column.
    pub fn validate_for(&self, obs_space: &Space, action_space: &Space) -> Result<(), String> {
        self.validate()?;
        let env = &self.env_id;
        if let Space::Box { low, high } = obs_space {
            if self.obs_dim != low.len() {
                return Err(format!(
                    "`observations` has {} columns but {env}'s observations have {}",
                    self.obs_dim,
                    low.len()
                ));
            }
            within("observations", env, &self.observations, low, high)?;
        }
        match (action_space, &self.actions) {
            (Space::Discrete { n }, DemoActions::Discrete(a)) => {
                if let Some(k) = a.iter().position(|&x| x as u64 >= *n as u64) {
                    return Err(format!(
                        "`actions` row {k} is {}, outside {env}'s actions 0..{n}",
                        a[k]
                    ));
                }
            }
            (Space::Box { low, high }, DemoActions::Continuous { dim, data }) => {
                if *dim != low.len() {
                    return Err(format!(
                        "`actions` has {dim} columns but {env}'s actions have {}",
                        low.len()
                    ));
                }
                within("actions", env, data, low, high)?;
            }
            (Space::Discrete { n }, DemoActions::Continuous { .. }) => {
                return Err(format!(
                    "`actions` are floating point but {env} has {n} discrete actions (save them as integers)"
                ))
            }
            (Space::Box { low, .. }, DemoActions::Discrete(_)) => {
                return Err(format!(
                    "`actions` are integers but {env} has continuous actions of {} components",
                    low.len()
                ))
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn accepted_interval_is_one_width_beyond_finite_bounds() {
        assert_eq!(accepted(-2.0, 2.0), (-6.0, 6.0));
        assert_eq!(accepted(f64::NEG_INFINITY, f64::INFINITY), (-1e6, 1e6));
        assert_eq!(accepted(0.0, f64::INFINITY), (0.0, 1e6));
    }

    fn cartpole(obs: Vec<f64>, actions: Vec<i64>) -> Demonstrations {
        let n = actions.len();
        Demonstrations {
            env_id: "CartPole-v1".into(),
            algo: "test".into(),
            seed: None,
            obs_dim: 4,
            observations: obs,
            actions: DemoActions::Discrete(actions),
            rewards: vec![1.0; n],
            episode_lengths: vec![n],
            episode_returns: vec![n as f64],
            qfi: None,
            terminated: None,
            truncated: None,
        }
    }

    #[test]
    fn validate_for_checks_bounds_width_and_actions() {
        let high = vec![4.8, f64::INFINITY, 0.418, f64::INFINITY];
        let obs = Space::Box {
            low: high.iter().map(|h| -h).collect(),
            high,
        };
        let act = Space::Discrete { n: 2 };
        let ok = cartpole(vec![0.1, 2.0, -0.05, 30.0, 2.5, -1.0, 0.2, 0.0], vec![0, 1]);
        assert_eq!(ok.validate_for(&obs, &act), Ok(()));
        let far = cartpole(vec![0.1, 2.0, -0.05, 0.0, 50.0, -1.0, 0.2, 0.0], vec![0, 1]);
        let e = far.validate_for(&obs, &act).unwrap_err();
        assert!(
            e.starts_with(
                "`observations` row 1 column 0 is 50, far outside CartPole-v1's bounds [-4.8, 4.8]"
            ),
            "{e}"
        );
        let fast = cartpole(vec![0.1, 2e7, -0.05, 0.0, 0.0, -1.0, 0.2, 0.0], vec![0, 1]);
        let e = fast.validate_for(&obs, &act).unwrap_err();
        assert!(
            e.starts_with("`observations` row 0 column 1 is 2e7, far outside"),
            "{e}"
        );
        let bad = cartpole(vec![0.0; 8], vec![0, 2]);
        let e = bad.validate_for(&obs, &act).unwrap_err();
        assert_eq!(
            e,
            "`actions` row 1 is 2, outside CartPole-v1's actions 0..2"
        );
        let e = cartpole(vec![0.0; 8], vec![0, 1])
            .validate_for(
                &Space::Box {
                    low: vec![-1.0; 3],
                    high: vec![1.0; 3],
                },
                &act,
            )
            .unwrap_err();
        assert_eq!(
            e,
            "`observations` has 4 columns but CartPole-v1's observations have 3"
        );
    }

    #[test]
    fn messages_name_array_row_and_column() {
        let e = finite("observations", &[0.0, 1.0, 2.0, 1e200], 2, true).unwrap_err();
        assert_eq!(
            e,
            "`observations` row 1 column 1 is 1e200, beyond float32's range (±3.4e38) that the networks compute in"
        );
        let e = finite("rewards", &[0.0, f64::NAN], 1, false).unwrap_err();
        assert_eq!(e, "`rewards` row 1 is not finite (NaN)");
        assert!(finite("rewards", &[1e200], 1, false).is_ok());
        let e = within("observations", "X", &[0.0, 20.0], &[-1.0], &[1.0]).unwrap_err();
        assert!(
            e.starts_with("`observations` row 1 is 20, far outside X's bounds [-1, 1]"),
            "{e}"
        );
        assert_eq!(
            lengths_match(&[usize::MAX, 2], 3).unwrap_err(),
            "`episode_lengths` sum beyond any possible number of steps"
        );
    }
}
