//! Whole episodes with a fixed policy: evaluation on the true reward and expert recording.
//!
//! This and the training-return column of a run's metrics are the only places where the
//! environment's own reward is read by (Q)GAIL; training never sees it.
//!
//! Every episode runs on its own fresh copy of the environment and all copies are stepped
//! together (one batched policy call per step), so the result never favours short episodes
//! the way "first N to finish" would, and does not depend on the thread count. Episode k
//! resets with the seed `stream(seed, k).random::<u64>()`; sampled actions
//! (`deterministic = false`) come from stream 2⁴⁰ of `seed`.

use candle_core::{Device, Tensor};
use rand::Rng as _;

use super::RlError;
use crate::envs::{Action, Env, EnvError};
use crate::policy::{dist_for_inference, Policy};
use crate::rng::stream;

/// Most episodes one call may run (each holds a copy of the environment).
pub const MAX_EPISODES: usize = 1_000_000;

/// One episode.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Episode {
    /// s_0 … s_{T−1}: the observations actions were taken in (empty unless recorded).
    pub observations: Vec<Vec<f64>>,
    /// The actions taken (empty unless recorded).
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
    /// The QFI after the last step (sensor only).
    pub fn final_qfi(&self) -> Option<f64> {
        self.qfi.last().copied()
    }
}

/// How [`run_episodes`] runs.
#[derive(Clone, Debug, PartialEq)]
pub struct EpisodeOptions {
    pub episodes: usize,
    pub seed: u64,
    /// Take the most likely action (argmax / mean) instead of sampling.
    pub deterministic: bool,
    /// Keep observations and actions.
    pub record: bool,
}

impl EpisodeOptions {
    /// Deterministic episodes without recording: an evaluation.
    pub fn evaluation(episodes: usize, seed: u64) -> Self {
        Self {
            episodes,
            seed,
            deterministic: true,
            record: false,
        }
    }
}

/// Run episodes of `policy` as `opts` says (see the module docs); ordered by episode index.
pub fn run_episodes(
    make_env: &dyn Fn() -> Result<Box<dyn Env>, EnvError>,
    policy: &dyn Policy,
    opts: &EpisodeOptions,
) -> Result<Vec<Episode>, RlError> {
    let n = opts.episodes;
    if n == 0 || n > MAX_EPISODES {
        return Err(RlError::config(
            "episodes",
            format!("must be in 1..={MAX_EPISODES}, got {n}"),
        ));
    }
    let dev = Device::Cpu;
    let mut envs: Vec<Box<dyn Env>> = (0..n).map(|_| make_env()).collect::<Result<_, _>>()?;
    let mut obs = Vec::with_capacity(n);
    for (k, env) in envs.iter_mut().enumerate() {
        obs.push(env.reset(Some(stream(opts.seed, k as u64).random()))?);
    }
    let dim = obs[0].len();
    let mut rng = stream(opts.seed, 1 << 40);
    let mut episodes = vec![Episode::default(); n];
    let mut live: Vec<usize> = (0..n).collect();
    while !live.is_empty() {
        let flat: Vec<f32> = live
            .iter()
            .flat_map(|&k| obs[k].iter().map(|&x| x as f32))
            .collect();
        let dist = dist_for_inference(policy, &Tensor::from_vec(flat, (live.len(), dim), &dev)?)?;
        let actions = if opts.deterministic {
            dist.mode()?
        } else {
            dist.sample(&mut rng)?
        };
        let mut still = Vec::with_capacity(live.len());
        for (&k, action) in live.iter().zip(actions) {
            let step = envs[k].step(&action)?;
            let ep = &mut episodes[k];
            if opts.record {
                ep.observations
                    .push(std::mem::replace(&mut obs[k], step.observation));
                ep.actions.push(action);
            } else {
                obs[k] = step.observation;
            }
            ep.rewards.push(step.reward);
            ep.qfi.extend(step.info.qfi);
            if step.terminated || step.truncated {
                ep.terminated = step.terminated;
            } else {
                still.push(k);
            }
        }
        live = still;
    }
    Ok(episodes)
}

/// Mean undiscounted return (NaN for no episodes).
pub fn mean_return(episodes: &[Episode]) -> f64 {
    episodes.iter().map(Episode::total_reward).sum::<f64>() / episodes.len() as f64
}

/// Mean final QFI of the episodes that report one (`None` for tasks without a QFI).
pub fn mean_final_qfi(episodes: &[Episode]) -> Option<f64> {
    let q: Vec<f64> = episodes.iter().filter_map(Episode::final_qfi).collect();
    (!q.is_empty()).then(|| q.iter().sum::<f64>() / q.len() as f64)
}

/// Standard deviation (population) of the returns.
pub fn std_return(episodes: &[Episode]) -> f64 {
    let m = mean_return(episodes);
    let n = episodes.len().max(1) as f64;
    (episodes
        .iter()
        .map(|e| (e.total_reward() - m).powi(2))
        .sum::<f64>()
        / n)
        .sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::policy::{ActionDist, ParamGroup};

    /// Always pushes right: CartPole falls over after a fixed, seed-dependent time.
    struct Right;
    impl Policy for Right {
        fn dist(&self, obs: &Tensor) -> candle_core::Result<ActionDist> {
            let b = obs.dim(0)?;
            let logits = Tensor::from_vec([0f32, 5.0].repeat(b), (b, 2), obs.device())?;
            Ok(ActionDist::Categorical { logits })
        }
        fn param_groups(&self) -> Vec<ParamGroup> {
            Vec::new()
        }
    }

    #[test]
    fn episodes_are_seeded_recorded_and_independent_of_their_count() {
        let make = || crate::tasks::make("CartPole-v1");
        let opts = EpisodeOptions {
            episodes: 5,
            seed: 3,
            deterministic: true,
            record: true,
        };
        let a = run_episodes(&make, &Right, &opts).unwrap();
        let b = run_episodes(
            &make,
            &Right,
            &EpisodeOptions {
                episodes: 3,
                ..opts.clone()
            },
        )
        .unwrap();
        assert_eq!(a[..3], b[..]);
        for e in &a {
            assert!(
                e.terminated && e.len() < 20,
                "falls within 20 steps: {}",
                e.len()
            );
            assert_eq!(e.observations.len(), e.len());
            assert!(e.actions.iter().all(|x| *x == Action::Discrete(1)));
            assert_eq!(e.total_reward(), e.len() as f64);
        }
        assert!(
            a.iter().any(|e| e.len() != a[0].len()),
            "resets differ per episode"
        );
        assert_eq!(mean_final_qfi(&a), None);
        let e = run_episodes(&make, &Right, &EpisodeOptions::evaluation(0, 0)).unwrap_err();
        assert!(e.to_string().contains("`episodes`"), "{e}");
    }
}
