//! A task registered from outside qgail (`tasks::custom`) trains through the one entry
//! point on its adapted default configuration (`gail::adapt`), and a run stopped by its
//! front end (`gail::stop`) resumes to exactly the run that was not stopped.

use std::path::{Path, PathBuf};

use qgail_core::envs::{Action, CartPole, Env, EnvError, EnvSnapshot, Space, Step};
use qgail_core::gail::launch::{self, ConfigSource, Event, RunRequest, RunTarget};
use qgail_core::gail::stop::{Interrupted, StopFlag, StopKind};
use qgail_core::rl::demos::{DemoActions, Demonstrations};
use qgail_core::tasks::custom::{register, CustomTask};

const ID: &str = "test:my-cartpole";

/// CartPole under a name of the user's: a stand-in for an environment qgail does not know.
struct Mine(CartPole);

impl Env for Mine {
    fn id(&self) -> &str {
        ID
    }
    fn observation_space(&self) -> Space {
        self.0.observation_space()
    }
    fn action_space(&self) -> Space {
        self.0.action_space()
    }
    fn reset(&mut self, seed: Option<u64>) -> Result<Vec<f64>, EnvError> {
        self.0.reset(seed)
    }
    fn step(&mut self, a: &Action) -> Result<Step, EnvError> {
        self.0.step(a)
    }
    fn snapshot(&self) -> Result<EnvSnapshot, EnvError> {
        self.0.snapshot()
    }
    fn restore(&mut self, s: &EnvSnapshot) -> Result<(), EnvError> {
        self.0.restore(s)
    }
}

fn register_mine() {
    let c = CartPole::new();
    let task = CustomTask::new(
        ID,
        c.observation_space(),
        c.action_space(),
        Some(500),
        Box::new(|| Ok(Box::new(Mine(CartPole::new())) as Box<dyn Env>)),
    )
    .unwrap();
    register(task);
}

/// Three episodes of a hand-written controller, flagged as the environment ended them.
fn demonstrations(dir: &Path) -> PathBuf {
    let mut env = Mine(CartPole::new());
    let (mut obs, mut acts, mut rews, mut lens, mut rets, mut term) =
        (vec![], vec![], vec![], vec![], vec![], vec![]);
    for e in 0..3 {
        let mut o = env.reset(Some(e)).unwrap();
        let (mut len, mut ret) = (0, 0.0);
        loop {
            let a = usize::from(3.0 * o[2] + o[3] > 0.0);
            obs.extend(&o);
            acts.push(a as i64);
            let s = env.step(&Action::Discrete(a)).unwrap();
            rews.push(s.reward);
            (len, ret, o) = (len + 1, ret + s.reward, s.observation);
            if s.terminated || s.truncated {
                term.push(s.terminated);
                break;
            }
        }
        lens.push(len);
        rets.push(ret);
    }
    let d = Demonstrations {
        env_id: ID.into(),
        algo: "heuristic".into(),
        seed: None,
        obs_dim: 4,
        observations: obs,
        actions: DemoActions::Discrete(acts),
        rewards: rews,
        episode_lengths: lens,
        episode_returns: rets,
        qfi: None,
        truncated: Some(term.iter().map(|t| !t).collect()),
        terminated: Some(term),
    };
    let path = dir.join("mine.npz");
    d.save(&path).unwrap();
    path
}

fn request(expert: &Path, target: RunTarget) -> RunRequest {
    let sets = [
        "iterations=3",
        "num_envs=2",
        "steps_per_iter=64",
        "eval_every=1",
        "eval_episodes=2",
        "final_eval_episodes=2",
        "checkpoint_every=1",
        "threads=1",
        "ppo.epochs=1",
        "ppo.minibatch_size=32",
        "disc.batch_size=32",
        "disc.updates_per_iter=1",
        "bc.epochs=2",
    ];
    let mut sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    sets.push(format!("expert=\"{}\"", expert.display()));
    RunRequest {
        config: ConfigSource::Adapted(ID.into()),
        sets,
        seed: Some(2),
        experts_dir: None,
        target,
        tensorboard: None,
    }
}

fn metrics_without_times(dir: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(dir.join("metrics.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    lines
        .map(|l| {
            l.split(',')
                .zip(&header)
                .filter(|(_, h)| !h.ends_with("_s"))
                .map(|(v, _)| v)
                .collect::<Vec<_>>()
                .join(",")
        })
        .collect()
}

#[test]
fn a_registered_task_trains_and_an_interrupted_run_resumes_exactly() {
    register_mine();
    let dir = tempfile::tempdir().unwrap();
    let expert = demonstrations(dir.path());
    let (full, summary) = launch::run(
        &request(&expert, RunTarget::NewUnder(dir.path().join("a"))),
        &mut |_| {},
    )
    .unwrap();
    assert_eq!(summary.env, ID);
    assert_eq!(summary.policy, "qc");
    assert!(full
        .file_name()
        .unwrap()
        .to_str()
        .unwrap()
        .starts_with("test_my-cartpole__qgail__2__"));

    // Interrupted after its first iteration, as Ctrl-C does.
    let stop = StopFlag::new();
    let b = dir.path().join("b");
    let err = launch::run_stoppable(
        &request(&expert, RunTarget::Fixed(b.clone())),
        &mut |e| {
            if let Event::Iteration(r) = e {
                if r.iteration == 1 {
                    stop.request(StopKind::Interrupt);
                }
            }
        },
        &stop,
    )
    .unwrap_err();
    assert_eq!(err.downcast_ref::<Interrupted>().unwrap().iteration, 1);
    assert_eq!(metrics_without_times(&b).len(), 1);
    let (_, resumed) =
        launch::run(&request(&expert, RunTarget::Fixed(b.clone())), &mut |_| {}).unwrap();
    assert_eq!(metrics_without_times(&b), metrics_without_times(&full));
    assert_eq!(resumed.mean_return, summary.mean_return);

    // Stopped early by a callback: a summary that says so, resumable to the end.
    let stop = StopFlag::new();
    let c = dir.path().join("c");
    let (_, early) = launch::run_stoppable(
        &request(&expert, RunTarget::Fixed(c.clone())),
        &mut |e| {
            if let Event::Iteration(r) = e {
                if r.iteration == 2 {
                    stop.request(StopKind::Early);
                }
            }
        },
        &stop,
    )
    .unwrap();
    assert!(early.stopped_early);
    assert_eq!(early.iterations, 2);
    let (_, rest) =
        launch::run(&request(&expert, RunTarget::Fixed(c.clone())), &mut |_| {}).unwrap();
    assert!(!rest.stopped_early);
    assert_eq!(metrics_without_times(&c), metrics_without_times(&full));
}

#[test]
fn a_registered_task_without_demonstrations_is_refused_with_what_to_do() {
    register_mine();
    let dir = tempfile::tempdir().unwrap();
    let mut req = request(
        &dir.path().join("none.npz"),
        RunTarget::NewUnder(dir.path().into()),
    );
    req.config = ConfigSource::Named("cartpole_qgail".into());
    req.sets.push(format!("env=\"{ID}\""));
    let msg = format!("{:#}", launch::run(&req, &mut |_| {}).unwrap_err());
    assert!(msg.contains("no built-in expert"), "{msg}");
    assert!(std::fs::read_dir(dir.path()).unwrap().next().is_none());
}
