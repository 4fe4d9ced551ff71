//! Evaluation on the true reward: the only place (besides the training-return column of
//! `metrics.csv`) where the environment's own reward is read. Training never sees it.

use candle_core::Device;

use super::qgail::obs_tensor;
use crate::envs::{Action, Env};
use crate::policy::Policy;
use crate::rng::stream;

/// What [`evaluate`] measured.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Evaluation {
    /// True return of each episode.
    pub returns: Vec<f64>,
    /// Final QFI of each episode (NaN where the task reports none).
    pub qfis: Vec<f64>,
    /// The actions of episode 0, in order (`qgail eval --controls` writes them).
    pub first_episode_actions: Vec<Action>,
}

impl Evaluation {
    /// Mean of the finite final QFIs, or `None` when the task reports none.
    pub fn mean_qfi(&self) -> Option<f64> {
        let q: Vec<f64> = self
            .qfis
            .iter()
            .copied()
            .filter(|x| x.is_finite())
            .collect();
        (!q.is_empty()).then(|| q.iter().sum::<f64>() / q.len() as f64)
    }
}

/// Run `episodes` evaluation episodes of `policy` on fresh copies of an environment made
/// by `make`, all stepped together (one batched policy call per step). Episode k resets
/// with a seed drawn from stream k of `seed`; sampled actions (`deterministic = false`)
/// come from stream 2⁴⁰ of `seed`, so the result does not depend on the thread count.
pub fn evaluate(
    policy: &dyn Policy,
    make: &dyn Fn() -> anyhow::Result<Box<dyn Env>>,
    episodes: usize,
    seed: u64,
    deterministic: bool,
) -> anyhow::Result<Evaluation> {
    if episodes == 0 {
        anyhow::bail!("evaluation needs at least one episode");
    }
    let dev = Device::Cpu;
    let mut envs: Vec<Box<dyn Env>> = (0..episodes)
        .map(|_| make())
        .collect::<anyhow::Result<_>>()?;
    let mut obs: Vec<Vec<f64>> = Vec::with_capacity(episodes);
    for (k, env) in envs.iter_mut().enumerate() {
        let s: u64 = rand::Rng::random(&mut stream(seed, k as u64));
        obs.push(env.reset(Some(s))?);
    }
    let dim = obs[0].len();
    let mut rng = stream(seed, 1 << 40);
    let mut ev = Evaluation {
        returns: vec![0.0; episodes],
        qfis: vec![f64::NAN; episodes],
        first_episode_actions: Vec::new(),
    };
    let mut live: Vec<usize> = (0..episodes).collect();
    while !live.is_empty() {
        let flat: Vec<f64> = live.iter().flat_map(|&k| obs[k].iter().copied()).collect();
        let dist = policy.dist(&obs_tensor(&flat, dim, &dev)?)?;
        let actions = if deterministic {
            dist.mode()?
        } else {
            dist.sample(&mut rng)?
        };
        let mut still = Vec::with_capacity(live.len());
        for (&k, a) in live.iter().zip(&actions) {
            let step = envs[k].step(a)?;
            if k == 0 {
                ev.first_episode_actions.push(a.clone());
            }
            ev.returns[k] += step.reward;
            if let Some(q) = step.info.qfi {
                ev.qfis[k] = q;
            }
            if step.terminated || step.truncated {
                continue;
            }
            obs[k] = step.observation;
            still.push(k);
        }
        live = still;
    }
    Ok(ev)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::envs::Space;
    use crate::policy::ActionDist;
    use candle_core::{Result, Tensor};

    /// Always pushes right (logits favour action 1).
    struct Right;
    impl Policy for Right {
        fn dist(&self, obs: &Tensor) -> Result<ActionDist> {
            let b = obs.dim(0)?;
            let logits = Tensor::from_vec([0.0f32, 5.0].repeat(b), (b, 2), obs.device())?;
            Ok(ActionDist::Categorical { logits })
        }
    }

    #[test]
    fn records_returns_and_the_first_episode_and_is_reproducible() {
        let make = || crate::gail::runner::make_env("CartPole-v1");
        assert!(matches!(
            make().unwrap().action_space(),
            Space::Discrete { n: 2 }
        ));
        let ev = evaluate(&Right, &make, 4, 7, true).unwrap();
        assert_eq!(ev.returns.len(), 4);
        // Pushing right always topples the pole within a few dozen steps.
        for r in &ev.returns {
            assert!((5.0..60.0).contains(r), "{r}");
        }
        assert_eq!(ev.first_episode_actions.len() as f64, ev.returns[0]);
        assert!(ev
            .first_episode_actions
            .iter()
            .all(|a| *a == Action::Discrete(1)));
        assert_eq!(ev.mean_qfi(), None);
        let again = evaluate(&Right, &make, 4, 7, true).unwrap();
        assert_eq!(
            (&ev.returns, &ev.first_episode_actions),
            (&again.returns, &again.first_episode_actions)
        );
        assert!(evaluate(&Right, &make, 0, 7, true).is_err());
    }
}
