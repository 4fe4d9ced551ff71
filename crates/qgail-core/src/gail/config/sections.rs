//! The sections of a preset: the policy, the value network, the discriminator and the
//! optional behaviour-cloning warm start (the PPO section is [`crate::rl::ppo::PpoConfig`],
//! shared with every PPO-based algorithm). Defaults are table D1 (QGAIL column, classic
//! environments) unless a field's doc says otherwise.

use serde::{Deserialize, Serialize};

use crate::nn::Activation;
use crate::quantum::{Convention, EntanglerKind, Topology};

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

/// How the circuit's gradient is computed (exact expectations; see `shots` for estimates).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum CircuitGradient {
    /// The adjoint method (exact, one reverse sweep per sample).
    #[default]
    Adjoint,
    /// The parameter-shift rule (eq 21).
    ParamShift,
}

/// The circuit gradient of a policy trained under `policy.noise`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum NoiseMethod {
    /// Exact expectations and the exact adjoint gradient on the density matrix.
    #[default]
    DensityMatrix,
    /// The parameter-shift rule on noisy (finite-shot) estimates.
    ParameterShift,
}

/// Which policy a run reports (its `summary.json`, `qgail eval --run`, the study's figures).
/// Neither choice looks at the true return: that would tune the result on the test.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Selection {
    /// The policy after the last iteration.
    #[default]
    Last,
    /// Of the policies at the periodic evaluations, the one under which the expert's
    /// demonstrations are most likely (lowest −mean log π(a_E|s_E), `expert_nll` in
    /// `metrics.csv`); kept in `selected.safetensors` (see `gail::select`). Suits sampled
    /// evaluation (`eval_deterministic = false`): a shrinking σ dominates it otherwise.
    ExpertNll,
    /// Of the same policies, the one whose most likely action is closest to the expert's on
    /// the expert's states (lowest `expert_mode_err`: 1 − accuracy for discrete actions, RMS
    /// distance of the mean for continuous ones): the policy that deterministic evaluation
    /// runs.
    ExpertAction,
    /// Of the same policies, the one whose evaluation visited the states closest to the
    /// expert's (lowest `expert_state_dist`, a two-sided nearest-neighbour distance between
    /// the two sets of observations): occupancy matching, GAIL's own objective, measured
    /// without its discriminator. Uses the evaluation's observations, never its rewards.
    ExpertStates,
}

impl Selection {
    /// Whether the run keeps a selected policy.
    pub fn selects(self) -> bool {
        self != Selection::Last
    }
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
    pub entangler: EntanglerKind,
    /// Entangling pairs: `linear`, `circular` or `full`.
    pub topology: Topology,
    /// `paper` (L variational layers, L−1 encodings between them, eq 2) or `encode-first`
    /// (an encoding before every variational layer; needed for L = 1).
    pub convention: Convention,
    /// Circuit gradient: `adjoint` (exact) or `param-shift` (eq 21; the only one with
    /// `shots` > 0, where each shifted circuit is estimated from its own shots).
    pub grad_method: CircuitGradient,
    /// Finite-shot estimation of expectation values and gradients (0 = exact expectation;
    /// needs `grad_method = "param-shift"`, or under `noise` `noise_method =
    /// "parameter-shift"`): shots per measurement basis and circuit execution.
    pub shots: usize,
    /// Train the QC / CQC policy on a noisy device: a noise model in the `--noise` grammar
    /// (`depolarizing:0.01,readout:0.02`, `docs/noise.md`) applied to every circuit run of
    /// training and evaluation; `none` (the default): the exact state vector.
    pub noise: String,
    /// The circuit gradient under `noise`: `density-matrix` (exact expectations, the exact
    /// adjoint gradient on the density matrix: the simulator's shortcut) or
    /// `parameter-shift` (eq 21 on noisy estimates, every shifted circuit with its own
    /// `shots`: what a device would run).
    pub noise_method: NoiseMethod,
    /// With `noise_method = "parameter-shift"`: simulate each circuit by this many
    /// Monte-Carlo trajectories instead of the density matrix (0, the default: the density
    /// matrix; at least 2 otherwise).
    pub noise_trajectories: u64,
    /// Half-width of the uniform initialisation of the observable weights w.
    pub out_init: f64,
    /// QC / CQC policy: fixed factor per circuit input before the encoding (empty: all 1),
    /// for features whose range is far below a radian (MountainCar's velocity, ±0.07).
    pub input_scale: Vec<f64>,
    /// Hidden sizes of the MLP policy, or of the CQC's classical front end.
    pub hidden: Vec<usize>,
    /// Activation of MLP hidden layers: `tanh` or `relu`.
    pub activation: Activation,
    /// Initial log standard deviation of Gaussian policies (continuous actions).
    pub log_std_init: f64,
    /// A floor on log σ of Gaussian policies: after every Adam step log σ is set to
    /// `max(log σ, log_std_min)` (projected Adam), so exploration cannot collapse below
    /// σ = exp(log_std_min). `-inf` (the default): no floor (the paper).
    pub log_std_min: f64,
    /// Adam learning rate of the variational parameters ν (table D1: 0.01).
    pub lr_var: f64,
    /// Adam learning rate of the encoding scaling λ (table D1: 0.1 "in").
    pub lr_enc: f64,
    /// Adam learning rate of the observable weights w and log σ (table D1: 0.1 "out").
    pub lr_out: f64,
    /// Adam learning rate of classical policy layers (MLP policy, CQC front end; 3e-4).
    pub lr_mlp: f64,
    /// Exponential learning-rate decay per iteration of the ν, λ, w/log σ and classical
    /// groups (appendix D, figure D1): iteration i uses lr · γ^i (times the linear factor of
    /// `anneal_lr` when that is on); 1 keeps the rate constant. In (0, 1].
    pub lr_decay_var: f64,
    pub lr_decay_enc: f64,
    pub lr_decay_out: f64,
    pub lr_decay_mlp: f64,
    /// One Adam for every policy group at `lr_single` (figure D1: "a single optimizer fails")
    /// instead of one per group at the group's rate (section 5.1, the default).
    pub single_optimizer: bool,
    /// The learning rate of the single optimizer.
    pub lr_single: f64,
    /// The single optimizer's per-iteration decay γ, as `lr_decay_*`.
    pub lr_decay_single: f64,
    /// Clip each gradient entry to [−v, v] (table D1: 2; 0 = off).
    pub clip_value: f64,
    /// The policy groups `clip_value` applies to (`var`, `ent`, `enc`, `out`, `log_std`,
    /// `mlp`, `pre`); empty = every group.
    pub clip_value_groups: Vec<String>,
    /// Clip each parameter group's gradient to this global L2 norm (appendix D: 3; 0 = off).
    pub max_grad_norm: f64,
    /// The policy groups `max_grad_norm` applies to (appendix D bounds the entangling and λ
    /// groups: `["ent", "enc"]`); empty = every group.
    pub max_grad_norm_groups: Vec<String>,
}

/// The value network V(s) (eq 8, 17, 24).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ValueConfig {
    /// Hidden sizes (table D1: 3 layers of 128, i.e. two hidden layers).
    pub hidden: Vec<usize>,
    /// `tanh` or `relu`.
    pub activation: Activation,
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
    pub activation: Activation,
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
    /// Divide each iteration's expert rewards by their standard deviation.
    pub norm_reward: bool,
    /// Instance noise (not in Algorithm 1; 0 = off): the standard deviation of Gaussian noise
    /// added to every entry of D's input (normalised observation, action encoding) on both
    /// sides of every D step, never to the pairs the reward is computed on. It keeps D from
    /// separating the policy's pairs from the expert's by distances below that scale, so a
    /// policy near a single deterministic expert trajectory still gets a graded reward.
    pub input_noise: f64,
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
    /// MountainCar it did not keep the clone (docs/results/history/study.md).
    pub hold_iterations: usize,
    /// Factor on each policy group's learning rate in Algorithm 1's iterations after a warm
    /// start (1 = the group's own rate; ignored when `epochs` = 0, so `bc.epochs=0` alone
    /// restores the paper's algorithm). At the paper's rates (0.1 for λ and w) the first PPO
    /// steps undo the clone on MountainCar and Acrobot; 0.1 keeps it (docs/training.md,
    /// "Behaviour-cloning warm start").
    pub gail_lr_scale: f64,
}

impl Default for BcConfig {
    fn default() -> Self {
        Self {
            epochs: 0,
            batch_size: 256,
            lr_scale: 1.0,
            hold_iterations: 0,
            gail_lr_scale: 1.0,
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
            entangler: EntanglerKind::Cz,
            topology: Topology::Circular,
            convention: Convention::Paper,
            grad_method: CircuitGradient::Adjoint,
            shots: 0,
            noise: "none".into(),
            noise_method: NoiseMethod::DensityMatrix,
            noise_trajectories: 0,
            out_init: 1.0,
            input_scale: Vec::new(),
            hidden: vec![256, 128],
            activation: Activation::Tanh,
            log_std_init: -0.5,
            log_std_min: f64::NEG_INFINITY,
            lr_var: 0.01,
            lr_enc: 0.1,
            lr_out: 0.1,
            lr_mlp: 3e-4,
            lr_decay_var: 1.0,
            lr_decay_enc: 1.0,
            lr_decay_out: 1.0,
            lr_decay_mlp: 1.0,
            single_optimizer: false,
            lr_single: 0.01,
            lr_decay_single: 1.0,
            clip_value: 2.0,
            clip_value_groups: Vec::new(),
            max_grad_norm: 0.0,
            max_grad_norm_groups: Vec::new(),
        }
    }
}

impl Default for ValueConfig {
    fn default() -> Self {
        Self {
            hidden: vec![128, 128],
            activation: Activation::Tanh,
            lr: 3e-4,
            max_grad_norm: 0.5,
        }
    }
}

impl Default for DiscConfig {
    fn default() -> Self {
        Self {
            hidden: vec![256, 128],
            activation: Activation::Tanh,
            lr: 3e-4,
            weight_decay: 0.0,
            updates_per_iter: 1,
            batch_size: 1024,
            reward: RewardKind::NegLogD,
            absorbing: false,
            normalize_obs: true,
            logit_clip: 10.0,
            norm_reward: false,
            input_noise: 0.0,
        }
    }
}

impl PolicyConfig {
    /// The names of the parameter groups this policy has, in the policy's order (a Gaussian
    /// head for continuous actions adds `log_std`): MLP `mlp`; QC `var`, `ent` (trainable ZZ
    /// entanglers), `enc` (trained λ), `out`; CQC `pre` and then the QC groups.
    pub fn group_names(&self, continuous: bool) -> Vec<&'static str> {
        let mut g = Vec::new();
        if self.kind == PolicyKind::Mlp {
            g.push("mlp");
        } else {
            if self.kind == PolicyKind::Cqc {
                g.push("pre");
            }
            g.push("var");
            if self.entangler == EntanglerKind::Zz {
                g.push("ent");
            }
            if self.train_scaling {
                g.push("enc");
            }
            g.push("out");
        }
        if continuous {
            g.push("log_std");
        }
        g
    }
}
