//! [`GailConfig::validate`]: the top-level keys, what ties sections together, and each
//! section's own checks ([`super::checks`]); every size that comes from the preset is
//! checked against what it would allocate, before anything is allocated, each error naming
//! the key.

use super::checks::{bad, check_alloc, TaskDims};
use super::{ConfigError, GailConfig};
use crate::envs::Space;

impl GailConfig {
    /// Check ranges, cross-field constraints and sizes; the error names the first bad key.
    /// Each section checks its own keys (`PolicyConfig::validate` and so on); this checks
    /// the top-level keys and what ties sections together.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let task = crate::tasks::task(&self.env).map_err(|e| ConfigError::Invalid {
            key: "env".into(),
            reason: e.to_string(),
        })?;
        let action = task.action_space();
        let dims = TaskDims {
            obs_dim: task.observation_space().dim(),
            act_dim: action.dim(),
            continuous: matches!(action, Space::Box { .. }),
        };
        if self.select.selects() && self.eval_every == 0 {
            return bad(
                "select",
                "`expert-nll`, `expert-action` and `expert-states` choose among the periodic \
                 evaluations' policies; set eval_every > 0"
                    .into(),
            );
        }
        if !self.target.is_finite() {
            return bad(
                "target",
                format!(
                    "must be a finite return (or QFI) that counts as solved, got {}",
                    self.target
                ),
            );
        }
        if !(self.select_from.is_finite() && (0.0..1.0).contains(&self.select_from)) {
            return bad(
                "select_from",
                format!(
                    "a fraction of the iterations in [0, 1), got {}",
                    self.select_from
                ),
            );
        }
        if self.budget_circuits > 0 && !self.policy.is_noisy() {
            return bad(
                "budget_circuits",
                "counts a device's circuit executions; it needs policy.noise (a noise model)"
                    .into(),
            );
        }
        if self.num_envs == 0 {
            return bad("num_envs", "must be at least 1".into());
        }
        if self.steps_per_iter == 0 || !self.steps_per_iter.is_multiple_of(self.num_envs) {
            return bad(
                "steps_per_iter",
                format!(
                    "must be a positive multiple of num_envs = {}, got {}",
                    self.num_envs, self.steps_per_iter
                ),
            );
        }
        // A rollout keeps about 16 numbers per observation entry and step (observations,
        // features for D, minibatch copies) and one environment per copy.
        check_alloc(
            "steps_per_iter",
            self.steps_per_iter as u128,
            16 * (dims.obs_dim + dims.act_dim + 8) * 4,
        )?;
        check_alloc("num_envs", self.num_envs as u128, 1 << 16)?;
        if self.ppo.minibatch_size > self.steps_per_iter {
            return bad(
                "ppo.minibatch_size",
                format!("must be in 1..={} (steps_per_iter)", self.steps_per_iter),
            );
        }
        self.ppo.validate("ppo.").map_err(|e| match e {
            crate::rl::RlError::Config { field, reason } => {
                ConfigError::Invalid { key: field, reason }
            }
            other => ConfigError::Invalid {
                key: "ppo".into(),
                reason: other.to_string(),
            },
        })?;
        if self.ppo.gamma >= 1.0 && self.disc.absorbing {
            return bad("ppo.gamma", "absorbing states need γ < 1".into());
        }
        self.policy.validate("policy.", dims)?;
        self.value.validate("value.", dims.obs_dim)?;
        self.disc.validate("disc.", dims)?;
        self.bc.validate("bc.")?;
        let max_eps = crate::rl::episodes::MAX_EPISODES;
        for (key, n) in [
            ("eval_episodes", self.eval_episodes),
            ("final_eval_episodes", self.final_eval_episodes),
        ] {
            if n == 0 || n > max_eps {
                return bad(key, format!("must be in 1..={max_eps}, got {n}"));
            }
        }
        crate::limits::check_threads("threads", self.threads).map_err(|e| {
            ConfigError::Invalid {
                key: "threads".into(),
                reason: e.to_string(),
            }
        })?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn err(text: &str, sets: &[&str]) -> String {
        let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        GailConfig::from_toml_str(text, "t", &sets)
            .unwrap_err()
            .to_string()
    }

    #[test]
    fn ranges_and_cross_field_constraints_name_the_key() {
        assert!(err("num_envs = 3\nsteps_per_iter = 10\n", &[])
            .starts_with("config key `steps_per_iter`"));
        assert!(err("[policy]\nkind = \"cqc\"\n", &[]).starts_with("config key `policy.qubits`"));
        assert!(err("", &["final_eval_episodes=0"]).starts_with("config key `final_eval_episodes`"));
        assert!(err("", &["env=Pong-v5"]).starts_with("config key `env`"));
        assert!(err("", &["disc.lr=inf"]).starts_with("config key `disc.lr`"));
        let e = err("", &["disc.lr=1e30"]);
        assert!(
            e.starts_with("config key `disc.lr`") && e.contains("[0, 10]"),
            "{e}"
        );
        assert!(err("", &["policy.lr_var=11"]).starts_with("config key `policy.lr_var`"));
        for bad in ["0", "1.5", "-0.9", "nan"] {
            let e = err("", &[&format!("policy.lr_decay_enc={bad}")]);
            assert!(e.starts_with("config key `policy.lr_decay_enc`"), "{e}");
        }
        // The log σ floor: only for Gaussian policies, finite, not above the initial log σ.
        let e = err("", &["policy.log_std_min=-2"]);
        assert!(
            e.contains("policy.log_std_min") && e.contains("discrete"),
            "{e}"
        );
        let sensor = "env = \"sensor-dephasing\"\n[policy]\nlog_std_init = -1.0\n";
        for bad in ["-0.5", "nan"] {
            let e = err(sensor, &[&format!("policy.log_std_min={bad}")]);
            assert!(e.starts_with("config key `policy.log_std_min`"), "{e}");
        }
        let ok = GailConfig::from_toml_str(sensor, "t", &["policy.log_std_min=-2.5".into()]);
        assert_eq!(ok.map(|c| c.policy.log_std_min).ok(), Some(-2.5));
    }

    #[test]
    fn the_selection_window_is_a_fraction_below_one() {
        for v in ["-0.1", "1", "1.5", "nan", "inf"] {
            let e = err("", &[&format!("select_from={v}")]);
            assert!(e.starts_with("config key `select_from`"), "{v}: {e}");
        }
        let ok = GailConfig::from_toml_str("select_from = 0.5\n", "t", &[]);
        assert_eq!(ok.map(|c| c.select_from).ok(), Some(0.5));
    }

    #[test]
    fn warm_start_learning_rate_factors_must_be_positive() {
        for key in ["bc.lr_scale", "bc.gail_lr_scale"] {
            for v in ["0", "-1", "nan", "inf"] {
                let e = err("", &[&format!("{key}={v}")]);
                assert!(e.starts_with(&format!("config key `{key}`")), "{v}: {e}");
            }
        }
    }

    #[test]
    fn sizes_are_checked_before_anything_is_allocated() {
        for v in ["-0.1", "inf", "nan", "1e9"] {
            let e = err("", &[&format!("disc.input_noise={v}")]);
            assert!(e.starts_with("config key `disc.input_noise`"), "{v}: {e}");
        }
        let e = err("", &["disc.batch_size=100000000000"]);
        assert!(
            e.starts_with("config key `disc.batch_size`") && e.contains("QGAIL_MAX_ALLOC_MB"),
            "{e}"
        );
        assert!(err("", &["threads=100000"]).starts_with("config key `threads`"));
        assert!(err("", &["value.hidden=[100000000, 100000000]"])
            .starts_with("config key `value.hidden`"));
        assert!(err("", &["steps_per_iter=80000000000", "num_envs=8"])
            .starts_with("config key `steps_per_iter`"));
        assert!(err("", &["policy.layers=4000000000"]).starts_with("config key `policy.layers`"));
        assert!(err("", &["eval_episodes=100000000000"]).starts_with("config key `eval_episodes`"));
    }

    #[test]
    fn every_float_key_refuses_nan_and_infinities_naming_the_key() {
        let keys = [
            "target",
            "select_from",
            "policy.beta",
            "policy.out_init",
            "policy.log_std_init",
            "policy.clip_value",
            "policy.max_grad_norm",
            "policy.lr_var",
            "policy.lr_decay_var",
            "value.lr",
            "value.max_grad_norm",
            "disc.lr",
            "disc.weight_decay",
            "disc.logit_clip",
            "disc.input_noise",
            "bc.lr_scale",
            "bc.gail_lr_scale",
        ];
        for key in keys {
            for v in ["nan", "inf", "-inf"] {
                let e = err("", &[&format!("{key}={v}")]);
                assert!(
                    e.starts_with(&format!("config key `{key}`")),
                    "{key}={v}: {e}"
                );
            }
        }
        let e = err("", &["policy.input_scale=[1.0, nan, 1.0, 1.0]"]);
        assert!(e.starts_with("config key `policy.input_scale`"), "{e}");
        for (set, key) in [
            ("policy.clip_value=-1", "policy.clip_value"),
            ("policy.beta=1e300", "policy.beta"),
            ("policy.out_init=1e30", "policy.out_init"),
            ("policy.log_std_init=1000", "policy.log_std_init"),
            ("policy.log_std_init=-1000", "policy.log_std_init"),
            (
                "policy.input_scale=[1e300, 1.0, 1.0, 1.0]",
                "policy.input_scale",
            ),
        ] {
            let e = err("", &[set]);
            assert!(e.starts_with(&format!("config key `{key}`")), "{set}: {e}");
        }
    }
}
