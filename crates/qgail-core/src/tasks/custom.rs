//! Tasks registered from outside qgail: a user's own environment (a Gymnasium environment
//! handed over by the Python package, or any [`Env`] written in Rust) trained by the same
//! Algorithm 1 as the built-in tasks.
//!
//! Like Gymnasium's `register`, [`register`] puts a task into a process-wide table under an
//! id; from then on [`super::TaskId`]'s `FromStr` knows it, so a config's `env = "<id>"`
//! validates, trains, evaluates and reopens through the same code as `CartPole-v1`. The id
//! must be new to qgail ([`check_id`]): it may not shadow a built-in task, and it names a
//! run directory, so it is one path component of letters, digits and `-_.:` only.
//! Registering the same id again replaces the entry (a Python session that re-creates its
//! environment); a run directory trained on a registered task can be reopened in a process
//! that registered the same id with the same spaces.

use std::collections::BTreeMap;
use std::fmt;
use std::sync::{Arc, OnceLock, RwLock};

use crate::envs::{Env, EnvError, Space};

/// Makes fresh copies of a registered task's environment (one required method).
pub trait EnvMaker: Send + Sync {
    /// A new environment (call `reset` before stepping).
    fn make(&self) -> Result<Box<dyn Env>, EnvError>;
}

impl<F> EnvMaker for F
where
    F: Fn() -> Result<Box<dyn Env>, EnvError> + Send + Sync,
{
    fn make(&self) -> Result<Box<dyn Env>, EnvError> {
        self()
    }
}

/// A registered task: its id, spaces, time limit and how to make its environment.
pub struct CustomTask {
    id: String,
    observation_space: Space,
    action_space: Space,
    time_limit: Option<usize>,
    maker: Box<dyn EnvMaker>,
}

impl fmt::Debug for CustomTask {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("CustomTask")
            .field("id", &self.id)
            .field("observation_space", &self.observation_space)
            .field("action_space", &self.action_space)
            .field("time_limit", &self.time_limit)
            .finish_non_exhaustive()
    }
}

/// Two registrations are the same task when id, spaces and time limit agree.
impl PartialEq for CustomTask {
    fn eq(&self, other: &Self) -> bool {
        self.id == other.id
            && self.observation_space == other.observation_space
            && self.action_space == other.action_space
            && self.time_limit == other.time_limit
    }
}

/// Longest id [`register`] accepts.
pub const MAX_ID_LEN: usize = 100;

/// Check a task id for [`CustomTask::new`] (see the module docs).
pub fn check_id(id: &str) -> Result<(), EnvError> {
    let bad = |reason: String| EnvError::InvalidConfig {
        env: id.to_string(),
        reason,
    };
    if id.is_empty() || id.len() > MAX_ID_LEN {
        return Err(bad(format!(
            "a task id has 1 to {MAX_ID_LEN} characters, got {}",
            id.len()
        )));
    }
    if let Some(c) = id
        .chars()
        .find(|c| !(c.is_ascii_alphanumeric() || "-_.:".contains(*c)))
    {
        return Err(bad(format!(
            "a task id names run directories, so it holds only letters, digits and - _ . : (found {c:?})"
        )));
    }
    if id.starts_with('.') {
        return Err(bad("a task id may not start with a dot".into()));
    }
    if super::builtin(id).is_some() {
        return Err(bad(
            "this is the id of a built-in task; register your own environment under another id (the Python package uses `gym:<Gymnasium id>`)".into(),
        ));
    }
    Ok(())
}

fn check_space(id: &str, what: &str, space: &Space) -> Result<(), EnvError> {
    let bad = |reason: String| EnvError::InvalidConfig {
        env: id.to_string(),
        reason: format!("{what} space: {reason}"),
    };
    match space {
        Space::Discrete { n } if *n < 1 => Err(bad("a discrete space needs n >= 1".into())),
        Space::Discrete { .. } => Ok(()),
        Space::Box { low, high } => {
            if low.is_empty() || low.len() != high.len() {
                return Err(bad(format!(
                    "a box needs as many lower as upper bounds, at least one (got {} and {})",
                    low.len(),
                    high.len()
                )));
            }
            match (0..low.len()).find(|&i| low[i].is_nan() || high[i].is_nan() || low[i] > high[i])
            {
                Some(i) => Err(bad(format!(
                    "component {i} has bounds [{}, {}]",
                    low[i], high[i]
                ))),
                None => Ok(()),
            }
        }
    }
}

impl CustomTask {
    /// A task of this id and these spaces; `time_limit` is the episode length at which the
    /// environment truncates (`None`: unknown). Validates the id and the spaces.
    pub fn new(
        id: &str,
        observation_space: Space,
        action_space: Space,
        time_limit: Option<usize>,
        maker: Box<dyn EnvMaker>,
    ) -> Result<Self, EnvError> {
        check_id(id)?;
        check_space(id, "observation", &observation_space)?;
        check_space(id, "action", &action_space)?;
        if time_limit == Some(0) {
            return Err(EnvError::InvalidConfig {
                env: id.into(),
                reason: "a time limit must be at least 1 step".into(),
            });
        }
        Ok(Self {
            id: id.to_string(),
            observation_space,
            action_space,
            time_limit,
            maker,
        })
    }

    pub fn id(&self) -> &str {
        &self.id
    }

    pub fn observation_space(&self) -> &Space {
        &self.observation_space
    }

    pub fn action_space(&self) -> &Space {
        &self.action_space
    }

    pub fn time_limit(&self) -> Option<usize> {
        self.time_limit
    }

    /// A new environment, checked to have the registered id and spaces.
    pub fn make(&self) -> Result<Box<dyn Env>, EnvError> {
        let env = self.maker.make()?;
        let bad = |what: &str, got: String| EnvError::InvalidConfig {
            env: self.id.clone(),
            reason: format!("the environment made for it has {what} {got}, not the registered one"),
        };
        if env.id() != self.id {
            return Err(bad("the id", format!("`{}`", env.id())));
        }
        if env.observation_space() != self.observation_space {
            return Err(bad(
                "the observation space",
                format!("{:?}", env.observation_space()),
            ));
        }
        if env.action_space() != self.action_space {
            return Err(bad("the action space", format!("{:?}", env.action_space())));
        }
        Ok(env)
    }
}

fn table() -> &'static RwLock<BTreeMap<String, Arc<CustomTask>>> {
    static TABLE: OnceLock<RwLock<BTreeMap<String, Arc<CustomTask>>>> = OnceLock::new();
    TABLE.get_or_init(Default::default)
}

/// Put `task` into the table (replacing a task of the same id); returns its shared handle.
pub fn register(task: CustomTask) -> Arc<CustomTask> {
    let task = Arc::new(task);
    let mut t = table().write().unwrap_or_else(|e| e.into_inner());
    t.insert(task.id.clone(), Arc::clone(&task));
    task
}

/// Remove the task of this id; returns whether there was one.
pub fn unregister(id: &str) -> bool {
    let mut t = table().write().unwrap_or_else(|e| e.into_inner());
    t.remove(id).is_some()
}

/// The registered task of this id.
pub fn registered(id: &str) -> Option<Arc<CustomTask>> {
    let t = table().read().unwrap_or_else(|e| e.into_inner());
    t.get(id).cloned()
}

/// The ids registered now, sorted.
pub fn registered_ids() -> Vec<String> {
    let t = table().read().unwrap_or_else(|e| e.into_inner());
    t.keys().cloned().collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::envs::{Action, CartPole};

    /// CartPole under another id: a stand-in for a user's environment.
    struct Renamed(CartPole, &'static str);

    impl Env for Renamed {
        fn id(&self) -> &str {
            self.1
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
        fn step(&mut self, a: &Action) -> Result<crate::envs::Step, EnvError> {
            self.0.step(a)
        }
    }

    fn cartpole_as(id: &'static str) -> Result<CustomTask, EnvError> {
        let c = CartPole::new();
        CustomTask::new(
            id,
            c.observation_space(),
            c.action_space(),
            Some(500),
            Box::new(move || Ok(Box::new(Renamed(CartPole::new(), id)) as Box<dyn Env>)),
        )
    }

    #[test]
    fn a_registered_task_parses_makes_and_unregisters() {
        let id = "test:renamed-cartpole";
        register(cartpole_as(id).unwrap());
        let task: super::super::TaskId = id.parse().unwrap();
        assert_eq!(task.to_string(), id);
        assert_eq!(task.obs_dim(), 4);
        assert_eq!(task.time_limit(), Some(500));
        let mut env = task.make().unwrap();
        let mut native = CartPole::new();
        assert_eq!(env.reset(Some(3)).unwrap(), native.reset(Some(3)).unwrap());
        assert!(registered_ids().contains(&id.to_string()));
        assert!(unregister(id));
        assert!(id.parse::<super::super::TaskId>().is_err());
    }

    #[test]
    fn bad_ids_spaces_and_makers_name_the_problem() {
        let e = |r: Result<CustomTask, EnvError>| r.unwrap_err().to_string();
        assert!(e(cartpole_as("CartPole-v1")).contains("built-in task"));
        assert!(e(cartpole_as("a/b")).contains("'/'"));
        assert!(e(cartpole_as("")).contains("1 to 100"));
        let bad_box = CustomTask::new(
            "test:bad-box",
            Space::Box {
                low: vec![1.0],
                high: vec![0.0],
            },
            Space::Discrete { n: 2 },
            None,
            Box::new(|| Ok(Box::new(CartPole::new()) as Box<dyn Env>)),
        );
        assert!(e(bad_box).contains("observation space: component 0 has bounds [1, 0]"));
        // A maker whose environment does not match what was registered.
        let liar = CustomTask::new(
            "test:liar",
            Space::Box {
                low: vec![0.0; 3],
                high: vec![1.0; 3],
            },
            Space::Discrete { n: 2 },
            None,
            Box::new(|| Ok(Box::new(Renamed(CartPole::new(), "test:liar")) as Box<dyn Env>)),
        )
        .unwrap();
        let msg = liar.make().err().unwrap().to_string();
        assert!(msg.contains("observation space"), "{msg}");
    }
}
