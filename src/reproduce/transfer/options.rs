//! The transfer study's settings ([`TransferOptions`]: every one a flag of `qgail
//! reproduce transfer`) and what it refuses.

use anyhow::Result;

use crate::reproduce::plan::Presets;
use qgail_core::failure::BadInput;

/// The presets of the study.
pub const PRESETS: [&str; 3] = ["cartpole_qgail", "acrobot_qgail", "sensor_dephasing_qgail"];

/// The study's settings (each a flag of `qgail reproduce transfer`).
#[derive(Clone, Debug)]
pub struct TransferOptions {
    pub configs: Presets,
    /// Preset stems.
    pub presets: Vec<String>,
    /// Depolarizing rates p after every gate.
    pub strengths: Vec<f64>,
    /// Readout error r added to every model (0: none).
    pub readout: f64,
    /// Shot budgets S: shots per measurement basis and circuit execution.
    pub shots: Vec<u64>,
    /// K: fine-tuning iterations of (b).
    pub iterations: usize,
    /// Tuning seeds (0–99 only).
    pub seeds: Vec<u64>,
    /// Episodes of every evaluation on the classic tasks.
    pub episodes: usize,
    /// Episodes of every evaluation on the sensor (deterministic but for the shots).
    pub sensor_episodes: usize,
    /// Iterations of the parents (default: the presets'); a smoke run's shortcut.
    pub parent_iterations: Option<usize>,
    /// At most this many iterations for (c) (default: the preset's).
    pub scratch_iterations: Option<usize>,
    /// `key=value` overrides of both noisy arms, (b) and (c) alike (a reduced setting that
    /// makes a costly preset feasible, e.g. `ppo.epochs=1`); none by default.
    pub noisy_sets: Vec<String>,
}

impl Default for TransferOptions {
    fn default() -> Self {
        Self {
            configs: Presets::BuiltIn,
            presets: PRESETS.iter().map(|s| s.to_string()).collect(),
            strengths: vec![0.01, 0.03, 0.1],
            readout: 0.02,
            shots: vec![100, 1000],
            iterations: 5,
            seeds: vec![0, 1, 2],
            episodes: 20,
            sensor_episodes: 4,
            parent_iterations: None,
            scratch_iterations: None,
            noisy_sets: Vec::new(),
        }
    }
}

/// The largest seed the study accepts: seeds from 100 on are the reporting seeds.
pub const MAX_TUNING_SEED: u64 = 99;

impl TransferOptions {
    /// The shot counts every arm is evaluated with: 0 (exact expectations of the noisy
    /// circuit, the limit of many shots: a reference no device reaches, charged nothing)
    /// and the shot budgets.
    pub fn evaluated_shots(&self) -> Vec<u64> {
        std::iter::once(0)
            .chain(self.shots.iter().copied())
            .collect()
    }

    /// Episodes per evaluation of `preset`.
    pub fn episodes_for(&self, preset: &str) -> usize {
        if preset.starts_with("sensor") {
            self.sensor_episodes
        } else {
            self.episodes
        }
    }

    /// Refuse what the study cannot run, naming the flag.
    pub fn validate(&self) -> Result<()> {
        let bad = |m: String| Err(BadInput(m).into());
        if let Some(s) = self.seeds.iter().find(|&&s| s > MAX_TUNING_SEED) {
            return bad(format!(
                "--seeds: {s} is a reporting seed; the transfer study runs on the tuning seeds 0–{MAX_TUNING_SEED}"
            ));
        }
        if self.seeds.is_empty()
            || self.presets.is_empty()
            || self.strengths.is_empty()
            || self.shots.is_empty()
        {
            return bad(
                "--seeds, --presets, --strengths and --shots each need at least one value".into(),
            );
        }
        if let Some(p) = self.strengths.iter().find(|p| !(**p > 0.0 && **p <= 1.0)) {
            return bad(format!(
                "--strengths: {p} is not a depolarizing rate in (0, 1]"
            ));
        }
        if !(0.0..=0.5).contains(&self.readout) {
            return bad(format!(
                "--readout: {} is not a flip probability in [0, 0.5]",
                self.readout
            ));
        }
        if self.shots.contains(&0) {
            return bad("--shots: a shot budget is at least 1 shot per basis".into());
        }
        if self.iterations == 0 {
            return bad("--iterations: K must be at least 1".into());
        }
        if self.episodes == 0 || self.sensor_episodes == 0 {
            return bad("--episodes and --sensor-episodes must be at least 1".into());
        }
        for p in &self.presets {
            let cfg = crate::reproduce::plan::load_preset(&self.configs, p)?;
            if cfg.policy.kind == qgail_core::gail::config::PolicyKind::Mlp {
                return bad(format!(
                    "--presets: {p} has an MLP policy, no circuit to put on a device"
                ));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_options_refuse_reporting_seeds_and_evaluate_exactly_first() {
        let opts = TransferOptions::default();
        opts.validate().unwrap();
        assert_eq!(opts.evaluated_shots(), [0, 100, 1000]);
        assert_eq!(
            (
                opts.episodes_for("cartpole_qgail"),
                opts.episodes_for("sensor_dephasing_qgail")
            ),
            (20, 4)
        );
        let bad = |f: &dyn Fn(&mut TransferOptions)| {
            let mut o = TransferOptions::default();
            f(&mut o);
            o.validate().unwrap_err().to_string()
        };
        assert!(bad(&|o| o.seeds = vec![3, 100]).starts_with("--seeds: 100 is a reporting seed"));
        assert!(bad(&|o| o.strengths = vec![1.5]).starts_with("--strengths"));
        assert!(bad(&|o| o.shots = vec![0]).starts_with("--shots"));
        assert!(bad(&|o| o.presets = vec!["cartpole_gail".into()]).contains("MLP"));
    }
}
