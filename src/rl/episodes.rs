//! Whole episodes with a fixed policy: evaluation and expert recording.
//!
//! `episodes` are split as evenly as possible over `num_envs` copies (copy `i` runs its
//! quota back to back), so the result never favours short episodes the way "first N to
//! finish" would. Copy `i`'s first reset uses a seed from `stream(seed, i)`, later resets
//! continue its own RNG; episodes are returned ordered by copy, then by episode.

use candle_core::{Device, Tensor};
use rand::Rng as _;

use super::RlError;
use crate::envs::{Action, Env, EnvError};
use crate::policy::Policy;
use crate::rng::stream;

/// One recorded episode.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Episode {
    /// s_0 … s_{T−1}: the observations actions were taken in.
    pub observations: Vec<Vec<f64>>,
    pub actions: Vec<Action>,
    pub rewards: Vec<f64>,
    /// The episode ended in a terminal state (not by the time limit).
    pub terminated: bool,
    /// Per-step QFI, where the environment reports it (the quantum sensor).
    pub qfi: Vec<f64>,
}

impl Episode {
    /// Number of steps.
    pub fn len(&self) -> usize {
        self.rewards.len()
    }
    pub fn is_empty(&self) -> bool {
        self.rewards.is_empty()
    }
    /// Undiscounted return.
    pub fn total_reward(&self) -> f64 {
        self.rewards.iter().sum()
    }
}

/// Run `episodes` episodes of `policy` (argmax / mean actions if `deterministic`, else
/// sampled). With `record == false` observations and actions are not kept.
#[allow(clippy::too_many_arguments)]
pub fn run_episodes(
    make_env: &dyn Fn() -> Result<Box<dyn Env>, EnvError>,
    policy: &dyn Policy,
    episodes: usize,
    num_envs: usize,
    seed: u64,
    deterministic: bool,
    record: bool,
    device: &Device,
) -> Result<Vec<Episode>, RlError> {
    let n = num_envs.clamp(1, episodes.max(1));
    let mut envs: Vec<Box<dyn Env>> = (0..n).map(|_| make_env()).collect::<Result<_, _>>()?;
    let quota: Vec<usize> = (0..n)
        .map(|i| episodes / n + usize::from(i < episodes % n))
        .collect();
    let mut done_eps: Vec<Vec<Episode>> = vec![Vec::new(); n];
    let mut current: Vec<Episode> = vec![Episode::default(); n];
    let mut obs: Vec<Vec<f64>> = Vec::with_capacity(n);
    for (i, env) in envs.iter_mut().enumerate() {
        let s: u64 = stream(seed, i as u64).random();
        obs.push(env.reset(Some(s))?);
    }
    let mut rng = stream(seed, 1 << 32);
    let d = obs.first().map_or(0, Vec::len);
    loop {
        let active: Vec<usize> = (0..n).filter(|&i| done_eps[i].len() < quota[i]).collect();
        if active.is_empty() {
            break;
        }
        let flat: Vec<f32> = active
            .iter()
            .flat_map(|&i| obs[i].iter().map(|&x| x as f32))
            .collect();
        let dist = policy.dist(&Tensor::from_vec(flat, (active.len(), d), device)?)?;
        let actions = if deterministic {
            dist.mode()?
        } else {
            dist.sample(&mut rng)?
        };
        for (&i, action) in active.iter().zip(actions) {
            let step = envs[i].step(&action)?;
            let ep = &mut current[i];
            if record {
                ep.observations.push(std::mem::take(&mut obs[i]));
                ep.actions.push(action);
            }
            ep.rewards.push(step.reward);
            if let Some(q) = step.info.qfi {
                ep.qfi.push(q);
            }
            if step.terminated || step.truncated {
                ep.terminated = step.terminated;
                done_eps[i].push(std::mem::take(ep));
                if done_eps[i].len() < quota[i] {
                    obs[i] = envs[i].reset(None)?;
                }
            } else {
                obs[i] = step.observation;
            }
        }
    }
    Ok(done_eps.into_iter().flatten().collect())
}
