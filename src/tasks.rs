//! One registry of every task qgail trains on: the classic-control environments
//! ([`crate::envs::make`]) and the quantum sensor ([`crate::sensor`]).

use crate::envs::{Env, EnvError, VecEnv, CLASSIC_IDS};

/// Ids of the quantum-sensor tasks at the paper's T = 5, Δt = 0.1 (other times and steps:
/// `sensor-dephasing-T10`, `sensor-emission-T10-dt0.05`; [`is_sensor`]).
pub const SENSOR_IDS: [&str; 2] = ["sensor-dephasing", "sensor-emission"];

/// Whether `id` is a quantum-sensor task (one of [`SENSOR_IDS`], possibly with `-T<time>`
/// and `-dt<step>`).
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

/// A fresh environment for `id` (call `reset` before stepping).
pub fn make(id: &str) -> Result<Box<dyn Env>, EnvError> {
    if CLASSIC_IDS.contains(&id) {
        return crate::envs::make(id);
    }
    if SENSOR_IDS.iter().any(|b| id.starts_with(b)) {
        // Reports a malformed `-T…`/`-dt…` suffix as such.
        return Ok(Box::new(crate::sensor::make_env(id)?));
    }
    Err(EnvError::UnknownEnv(id.to_string(), ids().join(", ")))
}

/// Gymnasium's time limit of a classic-control task (`None` for the sensor, whose episodes
/// always run to the horizon and end truncated).
pub fn time_limit(id: &str) -> Option<usize> {
    match id {
        "CartPole-v1" => Some(crate::envs::cartpole::MAX_EPISODE_STEPS),
        "MountainCar-v0" => Some(crate::envs::mountain_car::MAX_EPISODE_STEPS),
        "Acrobot-v1" => Some(crate::envs::acrobot::MAX_EPISODE_STEPS),
        _ => None,
    }
}

/// `n` copies of `id` stepped together (see [`VecEnv`]).
pub fn make_vec(id: &str, n: usize) -> Result<VecEnv, EnvError> {
    VecEnv::new((0..n).map(|_| make(id)).collect::<Result<_, _>>()?)
}

/// Reward options [`make_with`] accepts for the sensor (eq 33): ξ and the final-step
/// factor C. They change only the training reward, not the task (dynamics, horizon, bound),
/// so demonstrations recorded with them are demonstrations of the same task.
pub const SENSOR_REWARD_OPTIONS: [&str; 2] = ["xi", "final_factor"];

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
            "xi" => cfg.xi = v,
            "final_factor" => cfg.final_factor = v,
            other => {
                return Err(bad(format!(
                    "unknown --env-set key `{other}` (known: {})",
                    SENSOR_REWARD_OPTIONS.join(", ")
                )))
            }
        }
    }
    Ok(Box::new(crate::sensor::SensorEnv::new(cfg)?))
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
        let err = |opts: &[&str], id: &str| {
            let o: Vec<String> = opts.iter().map(|s| s.to_string()).collect();
            make_with(id, &o).err().unwrap().to_string()
        };
        assert!(err(&["C=3"], "sensor-dephasing").contains("unknown --env-set key `C`"));
        assert!(err(&["xi=abc"], "sensor-dephasing").contains("`xi`: expected a number"));
        assert!(err(&["xi"], "sensor-dephasing").contains("expected key=value"));
        assert!(err(&["xi=1"], "CartPole-v1").contains("only the sensor tasks"));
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
