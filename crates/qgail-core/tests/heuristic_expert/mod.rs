//! An expert file from a hand-written CartPole controller (push towards the side the pole
//! falls to), shared by the library's training tests (a module, not a test binary).

use std::path::{Path, PathBuf};

use qgail_core::envs::Action;
use qgail_core::rl::demos::{DemoActions, Demonstrations};

/// `episodes` episodes (reset seeds 0, 1, …), each cut at `max_len` steps if given, saved
/// as `dir/expert.npz`.
pub fn cartpole(dir: &Path, episodes: u64, max_len: Option<usize>) -> PathBuf {
    let mut env = qgail_core::tasks::make("CartPole-v1").unwrap();
    let mut d = Demonstrations {
        env_id: "CartPole-v1".into(),
        algo: "heuristic".into(),
        seed: Some(0),
        obs_dim: 4,
        observations: Vec::new(),
        actions: DemoActions::Discrete(Vec::new()),
        rewards: Vec::new(),
        episode_lengths: Vec::new(),
        episode_returns: Vec::new(),
        qfi: None,
        terminated: None,
        truncated: None,
    };
    let DemoActions::Discrete(acts) = &mut d.actions else {
        unreachable!()
    };
    for e in 0..episodes {
        let mut o = env.reset(Some(e)).unwrap();
        let (mut len, mut ret) = (0, 0.0);
        loop {
            let a = usize::from(3.0 * o[2] + o[3] > 0.0);
            d.observations.extend(&o);
            acts.push(a as i64);
            let s = env.step(&Action::Discrete(a)).unwrap();
            d.rewards.push(s.reward);
            (len, ret, o) = (len + 1, ret + s.reward, s.observation);
            if s.terminated || s.truncated || max_len.is_some_and(|m| len >= m) {
                break;
            }
        }
        d.episode_lengths.push(len);
        d.episode_returns.push(ret);
    }
    let path = dir.join("expert.npz");
    d.save(&path).unwrap();
    path
}
