//! One registry of every task qgail trains on: the classic-control environments
//! ([`crate::envs::make`]) and the quantum sensor ([`crate::sensor`]).

use crate::envs::{Env, EnvError, CLASSIC_IDS};

/// Ids of the quantum-sensor tasks.
pub const SENSOR_IDS: [&str; 2] = ["sensor-dephasing", "sensor-emission"];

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
    if SENSOR_IDS.contains(&id) {
        return Ok(Box::new(crate::sensor::make_env(id)?));
    }
    Err(EnvError::UnknownEnv(id.to_string(), ids().join(", ")))
}

#[cfg(test)]
mod tests {
    use super::*;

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
