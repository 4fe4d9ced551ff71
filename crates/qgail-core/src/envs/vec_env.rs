//! N copies of one environment stepped together, with automatic reset.
//!
//! Copy `i` is reset with a seed drawn from `crate::rng::stream(seed, i)` and afterwards
//! continues its own RNG, so a run depends only on the seed and the number of copies, never
//! on the number of threads. When a copy's episode ends (terminated or truncated) the step
//! returns that episode's last observation in [`VecStep::final_observations`] and the first
//! observation of the copy's next episode in [`VecStep::observations`] (Gymnasium's
//! "same-step" autoreset). PPO bootstraps a truncated episode from the final observation.
//!
//! Stepping copies on rayon threads ([`VecEnv::with_parallel`]) only pays when one step is
//! expensive; the classic-control steps take tens of nanoseconds, so it is off by default.

use rand::Rng as _;
use rayon::prelude::*;

use serde::{Deserialize, Serialize};

use super::{check_action, Action, Env, EnvError, EnvSnapshot, Space, StepInfo};
use crate::rng::stream;

/// The outcome of one [`VecEnv::step`]; index `i` refers to copy `i`.
#[derive(Clone, Debug, PartialEq)]
pub struct VecStep {
    /// Row-major `[num_envs, obs_dim]`: the observations to act on next (for a copy whose
    /// episode just ended, the first observation of its new episode).
    pub observations: Vec<f64>,
    pub rewards: Vec<f64>,
    pub terminated: Vec<bool>,
    pub truncated: Vec<bool>,
    /// The last observation of each episode that ended on this step, `None` elsewhere.
    pub final_observations: Vec<Option<Vec<f64>>>,
    pub infos: Vec<StepInfo>,
    /// Episodes that ended on this step.
    pub episodes: Vec<EpisodeStats>,
}

impl VecStep {
    /// Did copy `i`'s episode end on this step?
    pub fn done(&self, i: usize) -> bool {
        self.terminated[i] || self.truncated[i]
    }
}

/// Return and length of a finished episode of copy `copy`.
#[derive(Clone, Debug, PartialEq)]
pub struct EpisodeStats {
    pub copy: usize,
    pub episode_return: f64,
    pub length: usize,
}

/// Every copy's [`EnvSnapshot`] and its running episode return and length.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct VecEnvSnapshot {
    pub copies: Vec<EnvSnapshot>,
    pub returns: Vec<f64>,
    pub lengths: Vec<usize>,
}

/// A vectorised environment (see the module documentation).
pub struct VecEnv {
    envs: Vec<Box<dyn Env>>,
    obs_dim: usize,
    parallel: bool,
    returns: Vec<f64>,
    lengths: Vec<usize>,
}

/// What one copy produced in one step.
struct CopyStep {
    observation: Vec<f64>,
    reward: f64,
    terminated: bool,
    truncated: bool,
    final_observation: Option<Vec<f64>>,
    info: StepInfo,
}

fn in_copy(index: usize) -> impl Fn(EnvError) -> EnvError {
    move |e| EnvError::InCopy {
        index,
        error: Box::new(e),
    }
}

fn step_copy(env: &mut dyn Env, action: &Action, index: usize) -> Result<CopyStep, EnvError> {
    let step = env.step(action).map_err(in_copy(index))?;
    let (observation, final_observation) = if step.terminated || step.truncated {
        (
            env.reset(None).map_err(in_copy(index))?,
            Some(step.observation),
        )
    } else {
        (step.observation, None)
    };
    Ok(CopyStep {
        observation,
        reward: step.reward,
        terminated: step.terminated,
        truncated: step.truncated,
        final_observation,
        info: step.info,
    })
}

/// Append copy `i`'s step to `out` and keep its running episode statistics.
fn record(out: &mut VecStep, ret: &mut f64, len: &mut usize, i: usize, s: CopyStep) {
    *ret += s.reward;
    *len += 1;
    if s.terminated || s.truncated {
        out.episodes.push(EpisodeStats {
            copy: i,
            episode_return: *ret,
            length: *len,
        });
        (*ret, *len) = (0.0, 0);
    }
    out.observations.extend(s.observation);
    out.rewards.push(s.reward);
    out.terminated.push(s.terminated);
    out.truncated.push(s.truncated);
    out.final_observations.push(s.final_observation);
    out.infos.push(s.info);
}

impl VecEnv {
    /// Wrap copies of one environment; they must share id and spaces.
    pub fn new(envs: Vec<Box<dyn Env>>) -> Result<Self, EnvError> {
        let Some(first) = envs.first() else {
            return Err(EnvError::InvalidConfig {
                env: "VecEnv".into(),
                reason: "needs at least one environment copy".into(),
            });
        };
        let (id, obs, act) = (
            first.id().to_string(),
            first.observation_space(),
            first.action_space(),
        );
        for (i, env) in envs.iter().enumerate() {
            if env.id() != id || env.observation_space() != obs || env.action_space() != act {
                return Err(EnvError::InvalidConfig {
                    env: "VecEnv".into(),
                    reason: format!(
                        "copy {i} is `{}` with other spaces than copy 0 (`{id}`)",
                        env.id()
                    ),
                });
            }
        }
        let n = envs.len();
        Ok(Self {
            envs,
            obs_dim: obs.dim(),
            parallel: false,
            returns: vec![0.0; n],
            lengths: vec![0; n],
        })
    }

    /// Step the copies on rayon's thread pool (results are identical either way).
    pub fn with_parallel(mut self, parallel: bool) -> Self {
        self.parallel = parallel;
        self
    }

    pub fn num_envs(&self) -> usize {
        self.envs.len()
    }

    pub fn obs_dim(&self) -> usize {
        self.obs_dim
    }

    pub fn id(&self) -> &str {
        self.envs[0].id()
    }

    pub fn observation_space(&self) -> Space {
        self.envs[0].observation_space()
    }

    pub fn action_space(&self) -> Space {
        self.envs[0].action_space()
    }

    /// The copies themselves (e.g. to read a sensor's state).
    pub fn envs(&self) -> &[Box<dyn Env>] {
        &self.envs
    }

    /// Reset every copy: copy `i` gets the seed `stream(seed, i).random::<u64>()`.
    /// Returns the row-major `[num_envs, obs_dim]` observations.
    pub fn reset(&mut self, seed: u64) -> Result<Vec<f64>, EnvError> {
        let mut observations = Vec::with_capacity(self.envs.len() * self.obs_dim);
        for (i, env) in self.envs.iter_mut().enumerate() {
            let copy_seed: u64 = stream(seed, i as u64).random();
            observations.extend(env.reset(Some(copy_seed)).map_err(in_copy(i))?);
        }
        self.returns.iter_mut().for_each(|r| *r = 0.0);
        self.lengths.iter_mut().for_each(|l| *l = 0);
        Ok(observations)
    }

    /// Where every copy stands (for an exact resume).
    pub fn snapshot(&self) -> Result<VecEnvSnapshot, EnvError> {
        Ok(VecEnvSnapshot {
            copies: self
                .envs
                .iter()
                .enumerate()
                .map(|(i, e)| e.snapshot().map_err(in_copy(i)))
                .collect::<Result<_, _>>()?,
            returns: self.returns.clone(),
            lengths: self.lengths.clone(),
        })
    }

    /// Continue from a [`VecEnv::snapshot`] of as many copies of the same environment.
    pub fn restore(&mut self, s: &VecEnvSnapshot) -> Result<(), EnvError> {
        let n = self.envs.len();
        if s.copies.len() != n || s.returns.len() != n || s.lengths.len() != n {
            return Err(EnvError::InvalidState {
                env: format!("VecEnv({})", self.id()),
                reason: format!("the snapshot has {} copies, not {n}", s.copies.len()),
            });
        }
        for (i, (env, c)) in self.envs.iter_mut().zip(&s.copies).enumerate() {
            env.restore(c).map_err(in_copy(i))?;
        }
        self.returns.clone_from(&s.returns);
        self.lengths.clone_from(&s.lengths);
        Ok(())
    }

    /// Step copy `i` with `actions[i]`; finished copies are reset automatically.
    /// Actions are all validated before any copy is stepped.
    pub fn step(&mut self, actions: &[Action]) -> Result<VecStep, EnvError> {
        let n = self.envs.len();
        if actions.len() != n {
            return Err(EnvError::InvalidAction {
                env: format!("VecEnv({})", self.id()),
                reason: format!("expected {n} actions (one per copy), got {}", actions.len()),
            });
        }
        // Validate every action first, so that a bad one leaves no copy stepped.
        let space = self.action_space();
        for (i, a) in actions.iter().enumerate() {
            check_action(self.envs[i].id(), &space, a).map_err(in_copy(i))?;
        }
        let mut out = VecStep {
            observations: Vec::with_capacity(n * self.obs_dim),
            rewards: Vec::with_capacity(n),
            terminated: Vec::with_capacity(n),
            truncated: Vec::with_capacity(n),
            final_observations: Vec::with_capacity(n),
            infos: Vec::with_capacity(n),
            episodes: Vec::new(),
        };
        let (returns, lengths) = (&mut self.returns, &mut self.lengths);
        if self.parallel {
            let results: Vec<Result<CopyStep, EnvError>> = self
                .envs
                .par_iter_mut()
                .zip(actions.par_iter())
                .enumerate()
                .map(|(i, (env, a))| step_copy(env.as_mut(), a, i))
                .collect();
            for (i, result) in results.into_iter().enumerate() {
                record(&mut out, &mut returns[i], &mut lengths[i], i, result?);
            }
        } else {
            for (i, (env, a)) in self.envs.iter_mut().zip(actions).enumerate() {
                let s = step_copy(env.as_mut(), a, i)?;
                record(&mut out, &mut returns[i], &mut lengths[i], i, s);
            }
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn copies(id: &str, n: usize) -> Result<VecEnv, EnvError> {
        VecEnv::new(
            (0..n)
                .map(|_| crate::envs::make(id))
                .collect::<Result<_, _>>()?,
        )
    }
    use crate::envs::CartPole;

    fn run(parallel: bool, threads: usize) -> Vec<VecStep> {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut venv = copies("CartPole-v1", 5).unwrap().with_parallel(parallel);
            venv.reset(11).unwrap();
            (0..120)
                .map(|t| {
                    let actions: Vec<Action> =
                        (0..5).map(|i| Action::Discrete((t * 7 + i) % 2)).collect();
                    venv.step(&actions).unwrap()
                })
                .collect()
        })
    }

    #[test]
    fn independent_of_threads_and_parallelism() {
        let serial = run(false, 1);
        assert_eq!(serial, run(true, 1));
        assert_eq!(serial, run(true, 2));
        assert_eq!(serial, run(true, 4));
    }

    #[test]
    fn copies_use_stream_seeds_and_autoreset() {
        let mut venv = copies("CartPole-v1", 3).unwrap();
        let obs = venv.reset(5).unwrap();
        for i in 0..3 {
            let mut single = CartPole::new();
            let want = single.reset(Some(stream(5, i as u64).random())).unwrap();
            assert_eq!(&obs[i * 4..(i + 1) * 4], &want[..]);
        }
        assert_ne!(obs[0..4], obs[4..8]);
        // Always pushing right ends every episode in a few dozen steps.
        let right = vec![Action::Discrete(1); 3];
        let mut ended = 0;
        for _ in 0..200 {
            let s = venv.step(&right).unwrap();
            for i in 0..3 {
                assert_eq!(s.done(i), s.final_observations[i].is_some());
                if let Some(last) = &s.final_observations[i] {
                    ended += 1;
                    // The new episode's first observation is a reset one.
                    let new = &s.observations[i * 4..(i + 1) * 4];
                    assert!(new.iter().all(|x| x.abs() < 0.05), "{new:?}");
                    assert!(last[2].abs() > 0.2 || last[0].abs() > 2.4);
                }
            }
            for e in &s.episodes {
                assert_eq!(e.episode_return, e.length as f64);
            }
        }
        assert!(ended >= 6);
    }

    #[test]
    fn truncation_returns_final_observation() {
        let envs: Vec<Box<dyn Env>> = (0..2)
            .map(|_| Box::new(CartPole::with_max_episode_steps(3).unwrap()) as Box<dyn Env>)
            .collect();
        let mut venv = VecEnv::new(envs).unwrap();
        venv.reset(0).unwrap();
        let acts = [Action::Discrete(0), Action::Discrete(1)];
        venv.step(&acts).unwrap();
        let before = venv.step(&acts).unwrap().observations;
        let s = venv.step(&acts).unwrap();
        assert_eq!(s.truncated, [true, true]);
        assert_eq!(s.terminated, [false, false]);
        let last = s.final_observations[0].as_ref().unwrap();
        assert!((last[0] - before[0]).abs() < 0.01 && last != &s.observations[0..4]);
        assert_eq!(s.episodes.len(), 2);
        assert_eq!(s.episodes[1].length, 3);
    }

    #[test]
    fn errors_name_the_copy() {
        assert!(VecEnv::new(Vec::new()).is_err());
        let mixed: Vec<Box<dyn Env>> = vec![
            crate::envs::make("CartPole-v1").unwrap(),
            crate::envs::make("Acrobot-v1").unwrap(),
        ];
        assert!(VecEnv::new(mixed).is_err());
        let mut venv = copies("MountainCar-v0", 2).unwrap();
        let e = venv
            .step(&[Action::Discrete(0), Action::Discrete(0)])
            .unwrap_err();
        assert_eq!(
            e.to_string(),
            "environment copy 0: MountainCar-v0: step called before reset"
        );
        venv.reset(0).unwrap();
        let e = venv
            .step(&[Action::Discrete(0), Action::Discrete(5)])
            .unwrap_err();
        assert_eq!(
            e.to_string(),
            "environment copy 1: invalid action for MountainCar-v0: action 5 is out of range 0..3"
        );
        assert!(venv.step(&[Action::Discrete(0)]).is_err());
        assert!(copies("Pong-v5", 2).is_err());
    }
}
