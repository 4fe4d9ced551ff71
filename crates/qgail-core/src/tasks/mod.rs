//! One registry of every task qgail trains on: the classic-control environments
//! ([`crate::envs::make`]), the quantum sensor ([`crate::sensor`]) and the tasks registered
//! from outside ([`custom`]: a user's own environment, e.g. a Gymnasium one from Python).

pub mod custom;

use std::fmt;
use std::str::FromStr;
use std::sync::Arc;

use crate::envs::{Env, EnvError, Space, VecEnv, CLASSIC_IDS};
use crate::sensor::MultiQubitConfig;

/// A task, parsed once from its id: it knows its spaces and time limit without building
/// an environment. Its `Display` is the id it was parsed from (ids are canonical: the
/// sensor refuses another spelling of the same task).
#[derive(Clone, Debug, PartialEq)]
pub enum TaskId {
    /// Gymnasium's `CartPole-v1`.
    CartPole,
    /// Gymnasium's `MountainCar-v0`.
    MountainCar,
    /// Gymnasium's `Acrobot-v1`.
    Acrobot,
    /// A quantum-sensor task: its noise, number of qubits, probe, evolution time T and step
    /// Δt, with the paper's other settings ([`crate::sensor::default_config`]).
    Sensor(Box<MultiQubitConfig>),
    /// A task registered from outside qgail ([`custom::register`]).
    Custom(Arc<custom::CustomTask>),
}

/// The built-in task `id` names, if it is one (a malformed sensor id is an error).
pub(crate) fn builtin(id: &str) -> Option<Result<TaskId, EnvError>> {
    match id {
        "CartPole-v1" => Some(Ok(TaskId::CartPole)),
        "MountainCar-v0" => Some(Ok(TaskId::MountainCar)),
        "Acrobot-v1" => Some(Ok(TaskId::Acrobot)),
        // Reports a malformed `-n…`/`-T…`/`-dt…` suffix as such.
        _ if SENSOR_IDS.iter().any(|b| id.starts_with(b)) => {
            Some(crate::sensor::default_config(id).map(|cfg| TaskId::Sensor(Box::new(cfg))))
        }
        _ => None,
    }
}

impl FromStr for TaskId {
    type Err = EnvError;

    /// A classic-control id, a sensor id (`sensor-dephasing`, `sensor-emission-T10-dt0.05`)
    /// or the id of a registered task ([`custom::register`]).
    fn from_str(id: &str) -> Result<Self, EnvError> {
        if let Some(task) = builtin(id) {
            return task;
        }
        if let Some(task) = custom::registered(id) {
            return Ok(Self::Custom(task));
        }
        let mut known: Vec<String> = ids().iter().map(|s| s.to_string()).collect();
        known.extend(custom::registered_ids());
        let hint = if id.starts_with("gym:") {
            " (a Gymnasium environment is trained from Python: qgail.train(env=...))"
        } else {
            ""
        };
        Err(EnvError::UnknownEnv(
            id.to_string(),
            format!("{}{hint}", known.join(", ")),
        ))
    }
}

impl fmt::Display for TaskId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::CartPole => f.write_str("CartPole-v1"),
            Self::MountainCar => f.write_str("MountainCar-v0"),
            Self::Acrobot => f.write_str("Acrobot-v1"),
            Self::Sensor(cfg) => f.write_str(&crate::sensor::task_id(cfg)),
            Self::Custom(task) => f.write_str(task.id()),
        }
    }
}

impl TaskId {
    /// Whether this is a quantum-sensor task.
    pub fn is_sensor(&self) -> bool {
        matches!(self, Self::Sensor(_))
    }

    /// Whether this task was registered from outside qgail ([`custom`]).
    pub fn is_custom(&self) -> bool {
        matches!(self, Self::Custom(_))
    }

    /// The observation space of the task's environments.
    pub fn observation_space(&self) -> Space {
        match self {
            Self::CartPole => crate::envs::cartpole::observation_space(),
            Self::MountainCar => crate::envs::mountain_car::observation_space(),
            Self::Acrobot => crate::envs::acrobot::observation_space(),
            Self::Sensor(cfg) => crate::sensor::env::observation_space(cfg),
            Self::Custom(task) => task.observation_space().clone(),
        }
    }

    /// The observation's length (a policy's input width).
    pub fn obs_dim(&self) -> usize {
        self.observation_space().dim()
    }

    /// The action space of the task's environments.
    pub fn action_space(&self) -> Space {
        match self {
            Self::CartPole => Space::Discrete { n: 2 },
            Self::MountainCar | Self::Acrobot => Space::Discrete { n: 3 },
            Self::Sensor(cfg) => crate::sensor::env::action_space(cfg),
            Self::Custom(task) => task.action_space().clone(),
        }
    }

    /// Gymnasium's time limit of a classic-control task, the registered one of a custom
    /// task (`None` for the sensor, whose episodes always run to the horizon and end
    /// truncated).
    pub fn time_limit(&self) -> Option<usize> {
        match self {
            Self::CartPole => Some(crate::envs::cartpole::MAX_EPISODE_STEPS),
            Self::MountainCar => Some(crate::envs::mountain_car::MAX_EPISODE_STEPS),
            Self::Acrobot => Some(crate::envs::acrobot::MAX_EPISODE_STEPS),
            Self::Sensor(_) => None,
            Self::Custom(task) => task.time_limit(),
        }
    }

    /// A fresh environment of this task (call `reset` before stepping).
    pub fn make(&self) -> Result<Box<dyn Env>, EnvError> {
        match self {
            Self::Sensor(cfg) => Ok(Box::new(crate::sensor::SensorEnv::with_qubits(
                (**cfg).clone(),
            )?)),
            Self::Custom(task) => task.make(),
            classic => crate::envs::make(&classic.to_string()),
        }
    }
}

/// Ids of the quantum-sensor tasks at the paper's T = 5, Δt = 0.1 on one qubit (other times,
/// steps and qubit numbers: `sensor-dephasing-T10`, `sensor-emission-T10-dt0.05`,
/// `sensor-dephasing-n2`; [`is_sensor`]).
pub const SENSOR_IDS: [&str; 2] = ["sensor-dephasing", "sensor-emission"];

/// Whether `id` is a quantum-sensor task (one of [`SENSOR_IDS`], possibly with `-n<qubits>`,
/// `-ghz`, `-mp`, `-T<time>` and `-dt<step>`).
pub fn is_sensor(id: &str) -> bool {
    crate::sensor::is_sensor_id(id)
}

/// Every id [`make`] accepts.
pub fn ids() -> Vec<&'static str> {
    CLASSIC_IDS
        .iter()
        .chain(SENSOR_IDS.iter())
        .copied()
        .collect()
}

/// A fresh environment for `id` (call `reset` before stepping): [`TaskId::make`].
pub fn make(id: &str) -> Result<Box<dyn Env>, EnvError> {
    id.parse::<TaskId>()?.make()
}

/// The task `id` names; [`TaskId`]'s `FromStr`, for callers that hold a string.
pub fn task(id: &str) -> Result<TaskId, EnvError> {
    id.parse()
}

/// Gymnasium's time limit of a classic-control task: [`TaskId::time_limit`] (`None` for
/// the sensor and for an unknown id).
pub fn time_limit(id: &str) -> Option<usize> {
    task(id).ok().and_then(|t| t.time_limit())
}

/// `n` copies of `id` stepped together (see [`VecEnv`]).
pub fn make_vec(id: &str, n: usize) -> Result<VecEnv, EnvError> {
    VecEnv::new((0..n).map(|_| make(id)).collect::<Result<_, _>>()?)
}

/// Reward options [`make_with`] accepts for the sensor (eq 33): ξ, the factor of every
/// step's reward (`reward_scale`, the paper's 10) and the final-step factor C. They change only the training reward, not the task (dynamics, horizon, bound),
/// so demonstrations recorded with them are demonstrations of the same task.
pub const SENSOR_REWARD_OPTIONS: [&str; 3] = ["xi", "reward_scale", "final_factor"];

/// [`make`] with reward options `key=value` (see [`SENSOR_REWARD_OPTIONS`]); an empty list
/// is [`make`]. Classic-control tasks take none.
pub fn make_with(id: &str, options: &[String]) -> Result<Box<dyn Env>, EnvError> {
    if options.is_empty() {
        return make(id);
    }
    let bad = |reason: String| EnvError::InvalidConfig {
        env: id.to_string(),
        reason,
    };
    if !is_sensor(id) {
        make(id)?;
        return Err(bad(format!(
            "only the sensor tasks take --env-set options, got `{}`",
            options[0]
        )));
    }
    let mut cfg = crate::sensor::default_config(id)?;
    for opt in options {
        let (key, value) = opt.split_once('=').ok_or_else(|| {
            bad(format!(
                "--env-set `{opt}`: expected key=value, e.g. final_factor=100"
            ))
        })?;
        let v: f64 = value.trim().parse().map_err(|_| {
            bad(format!(
                "--env-set `{key}`: expected a number, got `{value}`"
            ))
        })?;
        match key.trim() {
            "xi" => cfg.base.xi = v,
            "reward_scale" => cfg.base.reward_scale = v,
            "final_factor" => cfg.base.final_factor = v,
            other => {
                return Err(bad(format!(
                    "unknown --env-set key `{other}` (known: {})",
                    SENSOR_REWARD_OPTIONS.join(", ")
                )))
            }
        }
    }
    Ok(Box::new(crate::sensor::SensorEnv::with_qubits(cfg)?))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sensor_reward_options_scale_the_final_reward_and_bad_ones_name_the_key() {
        use crate::envs::{Action, Space};
        let last_reward = |opts: &[String]| {
            let mut env = make_with("sensor-dephasing", opts).unwrap();
            env.reset(Some(0)).unwrap();
            let Space::Box { low, .. } = env.action_space() else {
                panic!("sensor actions are continuous")
            };
            let a = Action::Continuous(vec![0.3; low.len()]);
            let mut r = 0.0;
            for _ in 0..50 {
                r = env.step(&a).unwrap().reward;
            }
            r
        };
        let base = last_reward(&[]);
        let big = last_reward(&["final_factor=100".to_string()]);
        assert!(
            (big - 10.0 * base).abs() < 1e-9 * base.abs().max(1.0),
            "{base} {big}"
        );
        // The per-step factor scales every reward, the last one too.
        let small = last_reward(&["reward_scale=1".to_string()]);
        assert!(
            (small - 0.1 * base).abs() < 1e-9 * base.abs().max(1.0),
            "{base} {small}"
        );
        let err = |opts: &[&str], id: &str| {
            let o: Vec<String> = opts.iter().map(|s| s.to_string()).collect();
            make_with(id, &o).err().unwrap().to_string()
        };
        assert!(err(&["C=3"], "sensor-dephasing").contains("unknown --env-set key `C`"));
        assert!(err(&["reward_scale=0"], "sensor-dephasing").contains("reward_scale"));
        assert!(err(&["xi=abc"], "sensor-dephasing").contains("`xi`: expected a number"));
        assert!(err(&["xi"], "sensor-dephasing").contains("expected key=value"));
        assert!(err(&["xi=1"], "CartPole-v1").contains("only the sensor tasks"));
    }

    #[test]
    fn a_task_id_knows_the_spaces_of_the_environment_it_builds() {
        let more = [
            "sensor-dephasing-T10",
            "sensor-emission-T10-dt0.05",
            "sensor-dephasing-n2",
            "sensor-emission-n3-ghz",
        ];
        for id in ids().into_iter().chain(more) {
            let task: TaskId = id.parse().unwrap();
            assert_eq!(task.to_string(), id);
            let env = task.make().unwrap();
            assert_eq!(env.id(), id);
            assert_eq!(task.observation_space(), env.observation_space(), "{id}");
            assert_eq!(task.action_space(), env.action_space(), "{id}");
            assert_eq!(task.is_sensor(), is_sensor(id));
        }
        assert_eq!(time_limit("CartPole-v1"), Some(500));
        assert_eq!(time_limit("MountainCar-v0"), Some(200));
        assert_eq!(time_limit("sensor-dephasing"), None);
        assert!("sensor-dephasing-T10.0".parse::<TaskId>().is_err());
    }

    #[test]
    fn classic_ids_resolve_and_unknown_ids_list_the_known_ones() {
        for id in ids() {
            assert_eq!(make(id).unwrap().id(), id);
        }
        let err = make("Pendulum-v1").err().unwrap().to_string();
        assert!(
            err.contains("Pendulum-v1") && err.contains("sensor-dephasing"),
            "{err}"
        );
    }
}
