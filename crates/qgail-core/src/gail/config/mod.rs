//! The TOML preset schema for `qgail train`: every hyperparameter of Algorithm 1 in one
//! documented place, read with the shared override parser ([`crate::overrides`]), so a
//! misspelt key or a value of the wrong type gives one error line naming the dotted key,
//! e.g. ``config key `ppo.clip_coef`: expected a float, got the string "abc"``.
//!
//! Defaults are table D1 (QGAIL column, classic environments) unless a field's doc says
//! otherwise; presets in `configs/` record per task where they depart from it and why.
//!
//! - [`sections`]: the policy, value, discriminator and warm-start sections;
//! - [`validate`]: ranges, cross-field constraints and sizes (checked before any allocation).

mod checks;
mod noise;
pub mod sections;
mod validate;

/// The largest seed: a config stores its seeds as TOML integers (64-bit signed), and so do
/// the `.npz` metadata of experts.
pub const MAX_SEED: u64 = i64::MAX as u64;

use serde::{Deserialize, Serialize};

pub use crate::overrides::ConfigError;
pub use crate::rl::ppo::PpoConfig;
pub use sections::{
    BcConfig, CircuitGradient, DiscConfig, NoiseMethod, PolicyConfig, PolicyKind, RewardKind,
    Selection, ValueConfig,
};

/// The algorithm label of a run (its directory name and summary).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Algo {
    /// A quantum (QC or CQC) policy.
    Qgail,
    /// A classical MLP policy.
    Gail,
}

impl Algo {
    pub fn name(self) -> &'static str {
        match self {
            Self::Qgail => "qgail",
            Self::Gail => "gail",
        }
    }
}

/// Which expert records a missing expert file.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ExpertChoice {
    /// The paper's: PPO for CartPole and Acrobot, DQN for MountainCar, A3C+PPO for the sensor.
    Auto,
    Ppo,
    Dqn,
    A3cPpo,
    /// GRAPE's optimal controls (sensor only).
    Grape,
}

/// Top-level preset.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GailConfig {
    /// Environment id (`CartPole-v1`, `MountainCar-v0`, `Acrobot-v1`, `sensor-dephasing`,
    /// `sensor-emission`).
    pub env: String,
    /// `qgail` or `gail`: the label used in run-directory names.
    pub algo: Algo,
    /// Base seed (policy/discriminator init, environment resets, sampling).
    pub seed: u64,
    /// Expert demonstrations (`.npz`); generated with the task's expert if missing. The
    /// presets' value `experts/<env>.npz` names the task's expert in the experts cache
    /// (`gail::expert::expert_path`); any other value is a path. A run's `config.toml`
    /// holds the absolute path of the file it used.
    pub expert: String,
    /// Checksum of the expert file (`fnv1a64:…`), written by `qgail train` into a run's
    /// `config.toml`; when set, a run refuses an expert file with another checksum. Empty
    /// in the presets.
    pub expert_checksum: String,
    /// Number of expert episodes used (0 = all in the file; also how many are recorded when
    /// the file is generated). The paper uses 100.
    pub expert_episodes: usize,
    /// Expert that records a missing `expert` file: `auto`, `ppo`, `dqn`, `a3c-ppo` or
    /// `grape` (sensor only).
    pub expert_algo: ExpertChoice,
    /// Seed of the expert that records a missing `expert` file (the file is shared by every
    /// run seed, so it is recorded once, with this seed).
    pub expert_seed: u64,
    /// Training iterations of Algorithm 1 (table D1: 500).
    pub iterations: usize,
    /// Parallel environment copies used to collect each batch.
    pub num_envs: usize,
    /// Environment steps collected per iteration, over all copies (table D1: horizon × 30;
    /// must be a multiple of `num_envs`).
    pub steps_per_iter: usize,
    /// Evaluate the policy (true reward, never seen by training) every this many iterations.
    pub eval_every: usize,
    /// Episodes per periodic evaluation.
    pub eval_episodes: usize,
    /// Episodes in the final evaluation written to `summary.json`.
    pub final_eval_episodes: usize,
    /// Evaluate with the most likely action (true) or by sampling (false).
    pub eval_deterministic: bool,
    /// Mean evaluation return (or final QFI for the sensor) that counts as solved; the run
    /// reports seconds and steps to reach it (training goes on).
    pub target: f64,
    /// Stop training as soon as a periodic evaluation reaches `target`. Off in every preset:
    /// a reported result must never stop on the true return.
    pub stop_at_target: bool,
    /// A device budget: stop after the first iteration at which the run has spent this many
    /// circuit executions as a device would count them (training, the executions the exact
    /// density-matrix gradient stands in for, and the periodic evaluations:
    /// `noise::ledger::Spent::device_circuits`); 0 (the default): no budget. Needs
    /// `policy.noise`. A budget, never the return, decides the stop (`qgail reproduce
    /// transfer` gives a run trained from scratch the budget of a fine-tuned one).
    pub budget_circuits: u64,
    /// Which policy the run reports: `last`, or among the periodic evaluations' policies
    /// (`eval_every > 0`) `expert-nll` (the one that makes the expert's actions most likely),
    /// `expert-action` (whose most likely action is closest to the expert's) or
    /// `expert-states` (whose visited states are closest to the expert's). Never the true
    /// return.
    pub select: Selection,
    /// Only the periodic evaluations after iteration `select_from × iterations` are candidates
    /// for `select` (a fraction in [0, 1); 0, the default: every evaluation). The first
    /// iterations' policies are ones the adversarial game went on to change; a score of the
    /// expert data can still prefer one of them by chance (`sensor_emission_qgail`).
    /// The last evaluation is always a candidate. A run extended by raising `iterations`
    /// keeps what it selected before.
    pub select_from: f64,
    /// Write a checkpoint every this many iterations (and always at the end).
    pub checkpoint_every: usize,
    /// Rayon threads (0 = rayon's default, one per core).
    pub threads: usize,
    /// Also write `grad_steps.csv`: every PPO minibatch step's gradient norm per group
    /// (before clipping), the data of figures D2–D3 (metrics.csv keeps each iteration's mean
    /// and maximum).
    pub log_grad_steps: bool,
    /// Decay the policy's and value network's learning rates linearly to 0 over
    /// `iterations` (CleanRL's `anneal_lr`): the adversarial game keeps moving, and without
    /// it the final policy is wherever the last oscillation left it.
    pub anneal_lr: bool,
    pub policy: PolicyConfig,
    pub value: ValueConfig,
    pub disc: DiscConfig,
    pub ppo: PpoConfig,
    pub bc: BcConfig,
}

impl Default for GailConfig {
    fn default() -> Self {
        Self {
            env: "CartPole-v1".into(),
            algo: Algo::Qgail,
            seed: 0,
            expert: "experts/CartPole-v1.npz".into(),
            expert_checksum: String::new(),
            expert_episodes: 100,
            expert_algo: ExpertChoice::Auto,
            expert_seed: 0,
            iterations: 500,
            num_envs: 8,
            steps_per_iter: 2048,
            eval_every: 5,
            eval_episodes: 10,
            final_eval_episodes: 100,
            eval_deterministic: true,
            target: 475.0,
            stop_at_target: false,
            budget_circuits: 0,
            select: Selection::Last,
            select_from: 0.0,
            checkpoint_every: 10,
            threads: 0,
            log_grad_steps: false,
            anneal_lr: false,
            policy: PolicyConfig::default(),
            value: ValueConfig::default(),
            disc: DiscConfig::default(),
            ppo: PpoConfig::default(),
            bc: BcConfig::default(),
        }
    }
}

impl GailConfig {
    /// Read a preset file and apply `--set key=value` overrides.
    pub fn load(path: &str, sets: &[String]) -> Result<Self, ConfigError> {
        let text = std::fs::read_to_string(path).map_err(|e| ConfigError::Read {
            path: path.into(),
            reason: e.to_string(),
        })?;
        Self::from_toml_str(&text, path, sets)
    }

    /// Parse preset text (`origin` names it in errors) and apply overrides.
    pub fn from_toml_str(text: &str, origin: &str, sets: &[String]) -> Result<Self, ConfigError> {
        let table = crate::overrides::parse_table(text, origin)?;
        let cfg = crate::overrides::apply(&GailConfig::default(), table, sets)?;
        cfg.validate()?;
        Ok(cfg)
    }

    /// The resolved configuration as TOML (written into every run directory).
    pub fn to_toml_string(&self) -> String {
        toml::to_string_pretty(self).expect("config serialises")
    }

    /// Whether the task is the quantum sensor (scored by its final QFI).
    pub fn is_sensor(&self) -> bool {
        crate::tasks::is_sensor(&self.env)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_round_trips_through_toml() {
        let cfg = GailConfig::default();
        let text = cfg.to_toml_string();
        let back = GailConfig::from_toml_str(&text, "t", &[]).unwrap();
        assert_eq!(cfg, back);
    }

    #[test]
    fn sets_override_and_are_typed() {
        let sets = vec![
            "ppo.epochs=10".into(),
            "policy.lr_var=1".into(),
            "env=Acrobot-v1".into(),
            "policy.entangler=zz".into(),
        ];
        let cfg = GailConfig::from_toml_str("iterations = 3\n", "t", &sets).unwrap();
        assert_eq!(cfg.iterations, 3);
        assert_eq!(cfg.ppo.epochs, 10);
        assert_eq!(cfg.policy.lr_var, 1.0);
        assert_eq!(cfg.env, "Acrobot-v1");
        assert_eq!(cfg.policy.entangler, crate::quantum::EntanglerKind::Zz);
        let cfg = GailConfig::from_toml_str("", "t", &["disc.hidden=[32, 16]".into()]).unwrap();
        assert_eq!(cfg.disc.hidden, vec![32, 16]);
    }

    #[test]
    fn unknown_keys_and_values_name_the_key() {
        let e = GailConfig::from_toml_str("[ppo]\nclip_coeff = 0.1\n", "t", &[]).unwrap_err();
        let msg = e.to_string();
        assert!(
            msg.starts_with("unknown config key `ppo.clip_coeff`"),
            "{msg}"
        );
        assert!(!msg.contains('\n'));
        let e = GailConfig::from_toml_str("", "t", &["ppo.nope=1".into()]).unwrap_err();
        assert!(e.to_string().contains("`ppo.nope`"));
        let e = GailConfig::from_toml_str("[ppo]\nclip_coef = \"abc\"\n", "t", &[]).unwrap_err();
        assert_eq!(
            e.to_string(),
            "config key `ppo.clip_coef`: expected a float, got the string \"abc\""
        );
        let e = GailConfig::from_toml_str("", "t", &["ppo.epochs=1.5".into()]).unwrap_err();
        assert_eq!(
            e.to_string(),
            "config key `ppo.epochs`: expected an integer, got the float 1.5"
        );
        let e = GailConfig::from_toml_str("", "t", &["disc.reward=sqrt".into()]).unwrap_err();
        assert_eq!(
            e.to_string(),
            "config key `disc.reward`: expected one of neg_log_d, logit, log1m_d, got the string \"sqrt\""
        );
        let e = GailConfig::from_toml_str("", "t", &["policy.topology=ring".into()]).unwrap_err();
        assert_eq!(
            e.to_string(),
            "config key `policy.topology`: expected one of linear, circular, full, got the string \"ring\""
        );
        let e = GailConfig::from_toml_str("", "t", &["policy.activation=gelu".into()]).unwrap_err();
        assert!(
            e.to_string()
                .starts_with("config key `policy.activation`: expected one of relu, tanh"),
            "{e}"
        );
    }
}
