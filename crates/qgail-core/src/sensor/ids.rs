//! Sensor task ids: `sensor-<noise>` for the paper's qubit, with optional parts
//! `-n<qubits>` (2..=4, [`super::multi`]), `-ghz` (the GHZ probe instead of |+⟩^⊗n, n ≥ 2),
//! `-mp` (estimate ω and the noise rate η jointly, [`super::mp`]), `-T<time>` and
//! `-dt<step>`, in that order: `sensor-dephasing-n2`, `sensor-emission-n3-ghz-T10`,
//! `sensor-dephasing-mp`, `sensor-dephasing-n2-mp-T10`. Ids are canonical (run directories and expert files are
//! named by them): a part equal to its default is left out, so `sensor-dephasing-T5` and
//! `sensor-dephasing-n1` are refused with the spelling to use, `sensor-dephasing`.

use crate::envs::EnvError;

use super::mp::Params;
use super::multi::{MultiQubitConfig, MAX_QUBITS};
use super::presets::{Noise, SensorConfig};
use super::Probe;

/// Registered base ids (the paper's one-qubit tasks at T = 5, Δt = 0.1).
pub const ENV_IDS: &[&str] = &["sensor-dephasing", "sensor-emission"];

/// The [`MultiQubitConfig`] of the sensor task `id`: the paper's settings (ω0 = 1, |+⟩,
/// Δt = 0.1, T = 5, bound 4, ξ = 1.001, C = 10) with the number of qubits, probe, time and
/// step the id names. One qubit is exactly the paper's [`SensorConfig`].
pub fn default_config(id: &str) -> Result<MultiQubitConfig, EnvError> {
    let unknown = || {
        EnvError::UnknownEnv(
            id.to_string(),
            format!(
                "{} (optionally with -n<qubits>, -ghz, -mp, -T<time> and -dt<step>)",
                ENV_IDS.join(", ")
            ),
        )
    };
    let (base, suffix) = ENV_IDS
        .iter()
        .find_map(|b| id.strip_prefix(b).map(|rest| (*b, rest)))
        .ok_or_else(unknown)?;
    let mut cfg = MultiQubitConfig {
        base: SensorConfig::with_noise(match base {
            "sensor-dephasing" => Noise::dephasing(),
            _ => Noise::emission(),
        }),
        ..MultiQubitConfig::default()
    };
    if suffix.is_empty() {
        return Ok(cfg);
    }
    let bad = |reason: String| EnvError::InvalidConfig {
        env: id.to_string(),
        reason,
    };
    let Some(suffix) = suffix.strip_prefix('-') else {
        return Err(unknown());
    };
    let positive = |part: &str, digits: &str| {
        digits
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite() && *v > 0.0)
            .ok_or_else(|| bad(format!("`{part}`: expected a positive number")))
    };
    for part in suffix.split('-') {
        if part == "ghz" {
            cfg.probe = Probe::Ghz;
        } else if part == "mp" {
            cfg.params = Params::OmegaEta;
        } else if let Some(d) = part.strip_prefix("dt") {
            cfg.base.dt = positive(part, d)?;
        } else if let Some(d) = part.strip_prefix('T') {
            cfg.base.time = positive(part, d)?;
        } else if let Some(d) = part.strip_prefix('n') {
            cfg.qubits = d
                .parse::<usize>()
                .ok()
                .filter(|q| (1..=MAX_QUBITS).contains(q))
                .ok_or_else(|| {
                    bad(format!(
                        "`{part}`: the number of qubits must be 1 to {MAX_QUBITS}"
                    ))
                })?;
        } else {
            return Err(bad(format!(
                "`{part}`: a sensor id takes `-n<qubits>`, `-ghz`, `-mp`, `-T<time>` and \
                 `-dt<step>`, e.g. {base}-n2, {base}-mp or {base}-T10"
            )));
        }
    }
    cfg.base.validate().map_err(|e| bad(e.to_string()))?;
    let canonical = task_id(&cfg);
    if canonical != id {
        return Err(bad(format!("write this task as `{canonical}`")));
    }
    Ok(cfg)
}

/// The task id of `cfg`: `sensor-<noise>`, then `-n<qubits>` for n ≥ 2, `-ghz` for the
/// GHZ probe on n ≥ 2 qubits (on one qubit it is |+⟩), `-mp` when ω and η are estimated
/// jointly, `-T<time>` and `-dt<Δt>` where they
/// differ from the paper's T = 5 and Δt = 0.1 (other settings are not part of the id).
pub fn task_id(cfg: &MultiQubitConfig) -> String {
    let mut id = one_qubit_id(&cfg.base, cfg.qubits, cfg.probe);
    if cfg.params == Params::OmegaEta {
        id.push_str("-mp");
    }
    let d = SensorConfig::default();
    if cfg.base.time != d.time {
        id.push_str(&format!("-T{}", cfg.base.time));
    }
    if cfg.base.dt != d.dt {
        id.push_str(&format!("-dt{}", cfg.base.dt));
    }
    id
}

fn one_qubit_id(base: &SensorConfig, qubits: usize, probe: Probe) -> String {
    let mut id = format!("sensor-{}", base.noise.name());
    if qubits > 1 {
        id.push_str(&format!("-n{qubits}"));
        if probe == Probe::Ghz {
            id.push_str("-ghz");
        }
    }
    id
}

/// Whether `id` names a sensor task ([`default_config`] accepts it).
pub fn is_sensor_id(id: &str) -> bool {
    default_config(id).is_ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ids_round_trip_and_one_qubit_is_the_paper_task() {
        for id in [
            "sensor-dephasing",
            "sensor-emission-T10-dt0.05",
            "sensor-dephasing-n2",
            "sensor-emission-n3-ghz-T10",
            "sensor-dephasing-n4-dt0.05",
            "sensor-dephasing-mp",
            "sensor-emission-n2-ghz-mp-T10",
        ] {
            assert_eq!(task_id(&default_config(id).unwrap()), id);
        }
        let one = default_config("sensor-dephasing").unwrap();
        assert_eq!(one.qubits, 1);
        assert_eq!(one.base, SensorConfig::default());
        let two = default_config("sensor-emission-n2-ghz").unwrap();
        assert_eq!((two.qubits, two.probe), (2, Probe::Ghz));
        assert_eq!(two.base, SensorConfig::with_noise(Noise::emission()));
        assert_eq!(two.params, Params::Omega);
        let mp = default_config("sensor-dephasing-mp").unwrap();
        assert_eq!((mp.qubits, mp.params), (1, Params::OmegaEta));
    }

    #[test]
    fn non_canonical_and_bad_parts_name_the_fix() {
        for (id, says) in [
            (
                "sensor-dephasing-n1",
                "write this task as `sensor-dephasing`",
            ),
            (
                "sensor-dephasing-n2-T5",
                "write this task as `sensor-dephasing-n2`",
            ),
            (
                "sensor-dephasing-ghz",
                "write this task as `sensor-dephasing`",
            ),
            (
                "sensor-dephasing-T10-n2",
                "write this task as `sensor-dephasing-n2-T10`",
            ),
            (
                "sensor-dephasing-n5",
                "`n5`: the number of qubits must be 1 to 4",
            ),
            ("sensor-dephasing-n0", "must be 1 to 4"),
            ("sensor-dephasing-nx", "must be 1 to 4"),
            ("sensor-emission-X3", "takes `-n<qubits>`, `-ghz`, `-mp`"),
            (
                "sensor-dephasing-mp-n2",
                "write this task as `sensor-dephasing-n2-mp`",
            ),
            (
                "sensor-dephasing-T10-mp",
                "write this task as `sensor-dephasing-mp-T10`",
            ),
            (
                "sensor-dephasing-mp-mp",
                "write this task as `sensor-dephasing-mp`",
            ),
        ] {
            let e = default_config(id).unwrap_err().to_string();
            assert!(e.contains(says), "{id}: {e}");
            assert!(!is_sensor_id(id));
        }
    }
}
