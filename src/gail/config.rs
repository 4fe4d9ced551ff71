//! The TOML preset schema for `qgail train` (every hyperparameter of Algorithm 1 in one
//! documented place) and `--set key=value` overrides.
//!
//! A preset is parsed as a TOML table, checked key by key against the schema (the
//! serialised [`GailConfig::default`]), overridden, checked again and only then
//! deserialised. A misspelt key or a value of the wrong type therefore gives one error line
//! naming the dotted key, e.g. ``config key `ppo.clip_coef`: expected a float, got the
//! string "abc"``.
//!
//! Defaults are table D1 (QGAIL column, classic environments) unless a field's doc says
//! otherwise; presets in `configs/` record per task where they depart from it and why.

use serde::{Deserialize, Serialize};
use thiserror::Error;
use toml::Value;

use super::overrides::{apply_set, check_table, one_line, schema};

/// Errors from reading or overriding a preset. Each names the key or file to fix.
#[derive(Debug, Error, PartialEq)]
pub enum ConfigError {
    #[error("cannot read config {path}: {reason}")]
    Read { path: String, reason: String },
    #[error("config {path} is not valid TOML: {reason}")]
    Syntax { path: String, reason: String },
    #[error("unknown config key `{key}` (known keys here: {known})")]
    UnknownKey { key: String, known: String },
    #[error("config key `{key}`: expected {expected}, got {got}")]
    Type {
        key: String,
        expected: String,
        got: String,
    },
    #[error("config key `{key}`: {reason}")]
    Invalid { key: String, reason: String },
    #[error("bad --set `{0}`: expected key=value, e.g. --set ppo.clip_coef=0.1")]
    SetSyntax(String),
}

/// Which policy the GAIL loop trains.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PolicyKind {
    /// Observation → VQC (eq 1–4) → weighted observables (eq 5) → softmax / Gaussian (eq 6–7).
    Qc,
    /// MLP → VQC → linear (appendix D, figure D4).
    Cqc,
    /// Classical MLP: the classical GAIL baseline.
    Mlp,
}

/// How the discriminator output becomes the per-step expert reward e_t.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RewardKind {
    /// e_t = −log D(s,a) (eq 16). Always positive: a survival bonus.
    NegLogD,
    /// e_t = log(1−D) − log D = −logit D (AIRL-style). Signed: no survival bias.
    Logit,
    /// e_t = log(1−D). Always negative: a per-step cost that rewards ending episodes early.
    Log1mD,
}

/// Top-level preset.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GailConfig {
    /// Environment id (`CartPole-v1`, `MountainCar-v0`, `Acrobot-v1`, `sensor-dephasing`,
    /// `sensor-emission`).
    pub env: String,
    /// Algorithm label used in run-directory names: `qgail` or `gail`.
    pub algo: String,
    /// Base seed (policy/discriminator init, environment resets, sampling).
    pub seed: u64,
    /// Expert demonstrations (`.npz`); generated with the task's expert if missing.
    pub expert: String,
    /// Number of expert episodes used (0 = all in the file; also how many are recorded when
    /// the file is generated). The paper uses 100.
    pub expert_episodes: usize,
    /// Expert that records a missing `expert` file: `auto` (the paper's: PPO for CartPole
    /// and Acrobot, DQN for MountainCar, A3C+PPO for the sensor), `ppo`, `dqn`, `a3c-ppo`
    /// or `grape` (sensor only).
    pub expert_algo: String,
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
    /// Episodes in the final evaluation written to `summary.json` (issue: 100).
    pub final_eval_episodes: usize,
    /// Evaluate with the most likely action (true) or by sampling (false).
    pub eval_deterministic: bool,
    /// Mean evaluation return (or final QFI for the sensor) that counts as solved; the run
    /// reports seconds and steps to reach it.
    pub target: f64,
    /// Stop training as soon as a periodic evaluation reaches `target`.
    pub stop_at_target: bool,
    /// Write a checkpoint every this many iterations (and always at the end).
    pub checkpoint_every: usize,
    /// Rayon threads (0 = rayon's default, one per core).
    pub threads: usize,
    pub policy: PolicyConfig,
    pub value: ValueConfig,
    pub disc: DiscConfig,
    pub ppo: PpoConfig,
    pub bc: BcConfig,
}

/// The policy network and its parameter groups' optimizers.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PolicyConfig {
    /// `qc`, `cqc` or `mlp`.
    pub kind: PolicyKind,
    /// Variational layers L of the VQC (eq 2).
    pub layers: usize,
    /// Qubits (0 = the observation dimension for `qc`, required for `cqc`).
    pub qubits: usize,
    /// Train the encoding scaling parameters λ (false = fixed at 1, the paper's "fixing").
    pub train_scaling: bool,
    /// Softmax inverse temperature β (eq 6).
    pub beta: f64,
    /// Observables measured by the circuit, one per entry of **h** (eq 5), in the
    /// simulator's text form (`ZZZZ`, `Z0 Z1`, `0.5*X0 + Z1`). Table D1 / appendix E:
    /// CartPole `ZZZZ`, MountainCar `ZZ`, Acrobot `ZZZZZZ`, sensor `Z0` … `Z7`.
    pub observables: Vec<String>,
    /// Entangling gate: `cz`, `cnot` or `zz` (trainable RZZ angles, group `ent`).
    pub entangler: String,
    /// Entangling pairs: `linear`, `circular` or `full`.
    pub topology: String,
    /// `paper` (L variational layers, L−1 encodings between them, eq 2) or `encode-first`
    /// (an encoding before every variational layer; needed for L = 1).
    pub convention: String,
    /// Circuit gradient: `adjoint` (exact) or `param-shift` (eq 21).
    pub grad_method: String,
    /// Finite-shot estimation of expectation values and gradients (0 = exact expectation).
    pub shots: usize,
    /// Half-width of the uniform initialisation of the observable weights w.
    pub out_init: f64,
    /// QC / CQC policy: fixed factor per circuit input before the encoding (empty: all 1),
    /// for features whose range is far below a radian (MountainCar's velocity, ±0.07).
    pub input_scale: Vec<f64>,
    /// Hidden sizes of the MLP policy, or of the CQC's classical front end.
    pub hidden: Vec<usize>,
    /// Activation of MLP hidden layers: `tanh` or `relu`.
    pub activation: String,
    /// Initial log standard deviation of Gaussian policies (continuous actions).
    pub log_std_init: f64,
    /// Adam learning rate of the variational parameters ν (table D1: 0.01).
    pub lr_var: f64,
    /// Adam learning rate of the encoding scaling λ (table D1: 0.1 "in").
    pub lr_enc: f64,
    /// Adam learning rate of the observable weights w and log σ (table D1: 0.1 "out").
    pub lr_out: f64,
    /// Adam learning rate of classical policy layers (MLP policy, CQC front end; 3e-4).
    pub lr_mlp: f64,
    /// Clip each gradient entry to [−v, v] (table D1: 2; 0 = off).
    pub clip_value: f64,
    /// Clip each parameter group's gradient to this global L2 norm (appendix D: 3; 0 = off).
    pub max_grad_norm: f64,
}

/// The value network V(s) (eq 8, 17, 24).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ValueConfig {
    /// Hidden sizes (table D1: 3 layers of 128, i.e. two hidden layers).
    pub hidden: Vec<usize>,
    /// `tanh` or `relu`.
    pub activation: String,
    /// Adam learning rate (table D1: 3e-4).
    pub lr: f64,
    /// Gradient global-norm bound (0 = off).
    pub max_grad_norm: f64,
}

/// The discriminator D(s, a) (eq 9, 10, 22) and the reward built from it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DiscConfig {
    /// Hidden sizes (table D1: 3 layers, (256, 128)).
    pub hidden: Vec<usize>,
    /// `tanh` or `relu`.
    pub activation: String,
    /// AdamW learning rate (table D1: 3e-4 classical, 1e-3 quantum environment).
    pub lr: f64,
    /// AdamW weight decay (0 = plain Adam).
    pub weight_decay: f64,
    /// Gradient steps on D per iteration.
    pub updates_per_iter: usize,
    /// Policy pairs and expert pairs per D step (each side).
    pub batch_size: usize,
    /// `neg_log_d` (eq 16), `logit` (log(1−D) − log D) or `log1m_d` (log(1−D)).
    pub reward: RewardKind,
    /// Absorbing-state treatment of terminated episodes (Kostrikov et al., DAC): D also sees
    /// an absorbing pair after every true termination, and terminal steps bootstrap with the
    /// absorbing state's value e_abs/(1−γ) instead of 0, so a positive reward no longer pays
    /// for merely surviving and a negative one no longer pays for dying early.
    pub absorbing: bool,
    /// Standardise observations fed to D with the expert data's mean and std.
    pub normalize_obs: bool,
    /// Clip D's logit to [−c, c] before the reward (bounds e_t; 0 = off).
    pub logit_clip: f64,
}

/// PPO (eq 11–17, 23–24).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PpoConfig {
    /// Discount γ (table D1: 0.99).
    pub gamma: f64,
    /// GAE ξ / τ (eq 16; table D1: 0.95).
    pub gae_lambda: f64,
    /// Ratio clipping ε (eq 12; table D1: 0.2).
    pub clip_coef: f64,
    /// Optimisation epochs per iteration (table D1: 60).
    pub epochs: usize,
    /// Minibatch size (table D1: horizon × 10).
    pub minibatch_size: usize,
    /// Entropy bonus coefficient.
    pub ent_coef: f64,
    /// Standardise advantages per minibatch.
    pub norm_adv: bool,
    /// Stop the epochs of an iteration once approx_kl exceeds this (0 = off).
    pub target_kl: f64,
    /// Divide the batch's expert rewards by their standard deviation.
    pub norm_reward: bool,
    /// Decay the policy's and value network's learning rates linearly to 0 over
    /// `iterations` (CleanRL's `anneal_lr`): the adversarial game keeps moving, and without
    /// it the final policy is wherever the last oscillation left it.
    pub anneal_lr: bool,
}

/// Behaviour-cloning warm start (not in Algorithm 1; off by default): before the first
/// iteration the policy maximises the log-likelihood of the expert's actions,
/// −(1/B) Σ log π(a_E | s_E), with a fresh Adam per policy group at that group's learning
/// rate × `lr_scale`. Algorithm 1 then corrects BC's compounding error (appendix A) by
/// imitating whole trajectories. A resumed run does not repeat it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BcConfig {
    /// Passes over the expert pairs (0 = no warm start, the paper's Algorithm 1).
    pub epochs: usize,
    /// Expert pairs per Adam step.
    pub batch_size: usize,
    /// Factor on each policy group's learning rate during the warm start.
    pub lr_scale: f64,
    /// Iterations at the start of Algorithm 1 in which only the value network and D learn
    /// and the policy stays as it is (cloned, with `epochs` > 0). A diagnostic: on
    /// MountainCar it did not keep the clone (README, "Behaviour-cloning warm start").
    pub hold_iterations: usize,
}

impl Default for BcConfig {
    fn default() -> Self {
        Self {
            epochs: 0,
            batch_size: 256,
            lr_scale: 1.0,
            hold_iterations: 0,
        }
    }
}

impl Default for GailConfig {
    fn default() -> Self {
        Self {
            env: "CartPole-v1".into(),
            algo: "qgail".into(),
            seed: 0,
            expert: "experts/CartPole-v1.npz".into(),
            expert_episodes: 100,
            expert_algo: "auto".into(),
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
            checkpoint_every: 10,
            threads: 0,
            policy: PolicyConfig::default(),
            value: ValueConfig::default(),
            disc: DiscConfig::default(),
            ppo: PpoConfig::default(),
            bc: BcConfig::default(),
        }
    }
}

impl Default for PolicyConfig {
    fn default() -> Self {
        Self {
            kind: PolicyKind::Qc,
            layers: 2,
            qubits: 0,
            train_scaling: true,
            beta: 1.0,
            observables: vec!["ZZZZ".into()],
            entangler: "cz".into(),
            topology: "circular".into(),
            convention: "paper".into(),
            grad_method: "adjoint".into(),
            shots: 0,
            out_init: 1.0,
            input_scale: Vec::new(),
            hidden: vec![256, 128],
            activation: "tanh".into(),
            log_std_init: -0.5,
            lr_var: 0.01,
            lr_enc: 0.1,
            lr_out: 0.1,
            lr_mlp: 3e-4,
            clip_value: 2.0,
            max_grad_norm: 0.0,
        }
    }
}

impl Default for ValueConfig {
    fn default() -> Self {
        Self {
            hidden: vec![128, 128],
            activation: "tanh".into(),
            lr: 3e-4,
            max_grad_norm: 0.5,
        }
    }
}

impl Default for DiscConfig {
    fn default() -> Self {
        Self {
            hidden: vec![256, 128],
            activation: "tanh".into(),
            lr: 3e-4,
            weight_decay: 0.0,
            updates_per_iter: 1,
            batch_size: 1024,
            reward: RewardKind::NegLogD,
            absorbing: false,
            normalize_obs: true,
            logit_clip: 10.0,
        }
    }
}

impl Default for PpoConfig {
    fn default() -> Self {
        Self {
            gamma: 0.99,
            gae_lambda: 0.95,
            clip_coef: 0.2,
            epochs: 60,
            minibatch_size: 512,
            ent_coef: 0.0,
            norm_adv: true,
            target_kl: 0.0,
            norm_reward: false,
            anneal_lr: false,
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
        let mut table: toml::Table =
            text.parse()
                .map_err(|e: toml::de::Error| ConfigError::Syntax {
                    path: origin.into(),
                    reason: one_line(&e.to_string()),
                })?;
        let schema = schema();
        check_table(&table, &schema, "")?;
        for set in sets {
            apply_set(&mut table, &schema, set)?;
        }
        let cfg: GailConfig = Value::Table(table)
            .try_into()
            .map_err(|e: toml::de::Error| ConfigError::Invalid {
                key: "?".into(),
                reason: one_line(&e.to_string()),
            })?;
        cfg.validate()?;
        Ok(cfg)
    }

    /// The resolved configuration as TOML (written into every run directory).
    pub fn to_toml_string(&self) -> String {
        toml::to_string_pretty(self).expect("config serialises")
    }

    /// Check ranges and cross-field constraints.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let bad = |key: &str, reason: String| {
            Err(ConfigError::Invalid {
                key: key.into(),
                reason,
            })
        };
        if self.algo != "qgail" && self.algo != "gail" {
            return bad(
                "algo",
                format!("must be `qgail` or `gail`, got `{}`", self.algo),
            );
        }
        if self.num_envs == 0 {
            return bad("num_envs", "must be at least 1".into());
        }
        if self.policy.kind == PolicyKind::Mlp && !self.policy.input_scale.is_empty() {
            return bad(
                "policy.input_scale",
                "applies to the circuit's inputs; the mlp policy has no circuit".into(),
            );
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
        if self.ppo.minibatch_size == 0 || self.ppo.minibatch_size > self.steps_per_iter {
            return bad(
                "ppo.minibatch_size",
                format!("must be in 1..={}", self.steps_per_iter),
            );
        }
        if !(0.0..=1.0).contains(&self.ppo.gamma) || self.ppo.gamma >= 1.0 && self.disc.absorbing {
            return bad(
                "ppo.gamma",
                "must be in [0, 1) (absorbing states need γ < 1)".into(),
            );
        }
        if !(0.0..=1.0).contains(&self.ppo.gae_lambda) {
            return bad("ppo.gae_lambda", "must be in [0, 1]".into());
        }
        if self.ppo.clip_coef <= 0.0 {
            return bad("ppo.clip_coef", "must be positive".into());
        }
        if self.disc.batch_size == 0 {
            return bad("disc.batch_size", "must be at least 1".into());
        }
        if self.policy.kind != PolicyKind::Mlp && self.policy.layers == 0 {
            return bad(
                "policy.layers",
                "a VQC needs at least one variational layer".into(),
            );
        }
        if self.policy.kind == PolicyKind::Cqc && self.policy.qubits == 0 {
            return bad(
                "policy.qubits",
                "the CQC policy needs an explicit qubit count".into(),
            );
        }
        for (key, act) in [
            ("policy.activation", &self.policy.activation),
            ("value.activation", &self.value.activation),
            ("disc.activation", &self.disc.activation),
        ] {
            if act != "tanh" && act != "relu" {
                return bad(key, format!("must be `tanh` or `relu`, got `{act}`"));
            }
        }
        for (key, lr) in [
            ("policy.lr_var", self.policy.lr_var),
            ("policy.lr_enc", self.policy.lr_enc),
            ("policy.lr_out", self.policy.lr_out),
            ("policy.lr_mlp", self.policy.lr_mlp),
            ("value.lr", self.value.lr),
            ("disc.lr", self.disc.lr),
        ] {
            if !(lr.is_finite() && lr >= 0.0) {
                return bad(
                    key,
                    format!("learning rate must be finite and >= 0, got {lr}"),
                );
            }
        }
        if self.bc.batch_size == 0 {
            return bad("bc.batch_size", "must be at least 1".into());
        }
        if !(self.bc.lr_scale.is_finite() && self.bc.lr_scale > 0.0) {
            return bad(
                "bc.lr_scale",
                format!("must be finite and > 0, got {}", self.bc.lr_scale),
            );
        }
        if self.eval_episodes == 0 || self.final_eval_episodes == 0 {
            return bad(
                "eval_episodes",
                "evaluation needs at least one episode".into(),
            );
        }
        Ok(())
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
        ];
        let cfg = GailConfig::from_toml_str("iterations = 3\n", "t", &sets).unwrap();
        assert_eq!(cfg.iterations, 3);
        assert_eq!(cfg.ppo.epochs, 10);
        assert_eq!(cfg.policy.lr_var, 1.0);
        assert_eq!(cfg.env, "Acrobot-v1");
        let cfg = GailConfig::from_toml_str("", "t", &["disc.hidden=[32, 16]".into()]).unwrap();
        assert_eq!(cfg.disc.hidden, vec![32, 16]);
    }

    #[test]
    fn unknown_key_names_it() {
        let e = GailConfig::from_toml_str("[ppo]\nclip_coeff = 0.1\n", "t", &[]).unwrap_err();
        let msg = e.to_string();
        assert!(
            msg.starts_with("unknown config key `ppo.clip_coeff`"),
            "{msg}"
        );
        assert!(!msg.contains('\n'));
        let e = GailConfig::from_toml_str("", "t", &["ppo.nope=1".into()]).unwrap_err();
        assert!(e.to_string().contains("`ppo.nope`"));
    }

    #[test]
    fn type_mismatch_names_key_and_types() {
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
    }

    #[test]
    fn validation_catches_ranges() {
        let e =
            GailConfig::from_toml_str("num_envs = 3\nsteps_per_iter = 10\n", "t", &[]).unwrap_err();
        assert!(
            e.to_string().starts_with("config key `steps_per_iter`"),
            "{e}"
        );
        let e = GailConfig::from_toml_str("", "t", &["policy.activation=gelu".into()]).unwrap_err();
        assert!(e.to_string().contains("policy.activation"));
        let e = GailConfig::from_toml_str("[policy]\nkind = \"cqc\"\n", "t", &[]).unwrap_err();
        assert!(
            e.to_string().starts_with("config key `policy.qubits`"),
            "{e}"
        );
    }
}
