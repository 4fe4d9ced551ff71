//! A noisy run's quantum resources in its files: the columns it adds to `metrics.csv` and
//! `summary.json`'s `quantum` ([`crate::noise::ledger`] says what counts).

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use super::config::GailConfig;
use crate::noise::ledger::Spent;
use crate::policy::Policy;

/// The quantum resources of a noisy run (`summary.json`'s `quantum`): circuit executions
/// and shots, training and evaluation apart ([`crate::noise::ledger`] says what counts).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct QuantumResources {
    /// The noise model (`policy.noise`, canonical text form).
    pub noise: String,
    /// `density-matrix` or `parameter-shift`.
    pub noise_method: String,
    /// Shots per measurement basis and execution (0: exact expectations).
    pub shots: u64,
    /// Trajectories per execution (0: the density matrix).
    pub trajectories: u64,
    pub train_circuits: u64,
    pub train_shots: u64,
    pub eval_circuits: u64,
    pub eval_shots: u64,
    /// Executions the parameter-shift rule would have run for the gradients the exact
    /// density-matrix sweep computed (a device's cost of the shortcut; 0 with
    /// `parameter-shift`).
    #[serde(default)]
    pub train_shortcut_circuits: u64,
}

/// The columns a noisy run adds to `metrics.csv`: cumulative circuit executions and shots,
/// training and evaluation apart, and the executions the density-matrix gradient's
/// shortcut replaced ([`crate::noise::ledger`]).
pub const QUANTUM_COLUMNS: [&str; 5] = [
    "q_train_circuits",
    "q_train_shots",
    "q_eval_circuits",
    "q_eval_shots",
    "q_train_shortcut_circuits",
];

/// The values of [`QUANTUM_COLUMNS`] for `s`.
pub(crate) fn cells(s: &Spent) -> BTreeMap<String, f64> {
    let v = [
        s.train_circuits,
        s.train_shots,
        s.eval_circuits,
        s.eval_shots,
        s.shortcut_circuits,
    ];
    QUANTUM_COLUMNS
        .iter()
        .zip(v)
        .map(|(k, v)| (k.to_string(), v as f64))
        .collect()
}

/// `summary.json`'s record of a noisy run's device and spending (`None` without noise);
/// `extra_eval` adds what another copy of the policy spent evaluating (the selected one).
pub(crate) fn resources(
    cfg: &GailConfig,
    policy: &dyn Policy,
    extra_eval: Spent,
) -> Option<QuantumResources> {
    let s = policy.ledger()?.spent();
    let p = &cfg.policy;
    Some(QuantumResources {
        noise: p.noise_model().map_or(p.noise.clone(), |m| m.to_string()),
        noise_method: serde_json::to_value(p.noise_method)
            .ok()
            .and_then(|v| v.as_str().map(str::to_string))
            .unwrap_or_default(),
        shots: p.shots as u64,
        trajectories: p.noise_trajectories,
        train_circuits: s.train_circuits,
        train_shots: s.train_shots,
        eval_circuits: s.eval_circuits + extra_eval.eval_circuits,
        eval_shots: s.eval_shots + extra_eval.eval_shots,
        train_shortcut_circuits: s.shortcut_circuits,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cells_follow_the_columns() {
        let s = Spent {
            train_circuits: 1,
            train_shots: 2,
            eval_circuits: 3,
            eval_shots: 4,
            calls: 9,
            shortcut_circuits: 5,
        };
        let c = cells(&s);
        let v: Vec<f64> = QUANTUM_COLUMNS.iter().map(|k| c[*k]).collect();
        assert_eq!(v, [1.0, 2.0, 3.0, 4.0, 5.0]);
    }
}
