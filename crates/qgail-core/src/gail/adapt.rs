//! The default configuration for a task that has no preset (a user's own environment,
//! [`crate::tasks::custom`]): the paper's QGAIL settings (table D1) with the policy shaped
//! by the task's spaces and its demonstrations.
//!
//! | key | value |
//! |---|---|
//! | `policy.kind` | `qc`: one qubit per observation component, up to [`MAX_QC_QUBITS`]; above, `cqc` on [`MAX_QC_QUBITS`] qubits whose classical front end is one linear layer (a learned compression) |
//! | `policy.observables` | `Z0` … `Z(n−1)`, read out by a linear layer to the action logits (discrete actions, eq 5–6) or the Gaussian's means (box actions, eq 7) |
//! | `policy.layers`, `convention`, `entangler` | 6, `paper` (eq 2: five re-uploadings of the input between six variational layers), `cz` on a chain; with L = 2 the circuit could not even be cloned onto a swing-up controller of Pendulum-v1 (`docs/results/own-env.md`) |
//! | `policy.input_scale` (`qc`) | (π/2)/bᵢ per component, bᵢ the largest magnitude of its bounds when they are finite, else of the demonstrations' values, so every input starts inside (−π/2, π/2) |
//! | rates, clipping | table D1: λ 0.1, w 0.1, ν 0.01, classical 3e-4; gradients clipped to [−2, 2] |
//! | rollouts | 8 environments × 256 steps per iteration, 100 iterations, PPO γ 0.99, λ 0.95, ε 0.2, 10 epochs of 512-step minibatches, `approx_kl` stop at 0.02 |
//! | value, D | 64×64 tanh networks; D's observations standardised by the demonstrations' statistics |
//! | evaluation | every 5 iterations on 10 episodes, 50 at the end; `target` = the demonstrations' mean return |
//! | warm start (not in Algorithm 1) | 500 epochs of behaviour cloning at 0.3 × the policy groups' rates, then Algorithm 1 with the policy groups at 0.03 × their rates (`bc.epochs = 0` runs the paper's algorithm alone); on Pendulum-v1 200 epochs at the full rates left poor clones on some seeds, and 0.1 × the rates afterwards let the adversarial phase undo a good clone (`docs/results/own-env.md`) |
//! | reported policy | `select = "expert-states"`: of the periodic evaluations' policies, the one whose evaluation episodes visited the states closest to the demonstrations' (GAIL's occupancy matching, measured; never the return); on Pendulum-v1 it kept better policies than `expert-action` where a clone was poor, and the same elsewhere (`docs/results/own-env.md`) |
//!
//! `policy.kind = "mlp"` (classical GAIL, two hidden layers of 64) sets `algo = "gail"` and
//! drops the circuit's input scaling. A front end's own overrides come after these.

use std::f64::consts::FRAC_PI_2;

use anyhow::{Context, Result};

use super::config::{GailConfig, PolicyKind};
use crate::envs::Space;
use crate::rl::demos::Demonstrations;
use crate::tasks::TaskId;

/// Most qubits the default `qc` policy uses; wider observations go through a linear layer.
pub const MAX_QC_QUBITS: usize = 8;

/// `key=value` overrides of [`GailConfig::default`] for `task` (see the module docs);
/// `demos` give the scale of components whose bounds are infinite.
pub fn adapted_sets(task: &TaskId, demos: &Demonstrations) -> Vec<String> {
    let obs = task.observation_space();
    let n = obs.dim();
    let qubits = n.min(MAX_QC_QUBITS);
    let list = |v: Vec<String>| format!("[{}]", v.join(", "));
    let observables = list((0..qubits).map(|i| format!("\"Z{i}\"")).collect());
    let mut sets = vec![
        format!("env=\"{task}\""),
        "algo=\"qgail\"".into(),
        "iterations=100".into(),
        "num_envs=8".into(),
        "steps_per_iter=2048".into(),
        "eval_every=5".into(),
        "eval_episodes=10".into(),
        "final_eval_episodes=50".into(),
        "checkpoint_every=10".into(),
        format!("target={:?}", finite_or(demos.mean_return(), 0.0)),
        "expert_episodes=0".into(),
        format!("policy.observables={observables}"),
        "policy.layers=6".into(),
        "policy.convention=\"paper\"".into(),
        "policy.entangler=\"cz\"".into(),
        "policy.clip_value=2.0".into(),
        "value.hidden=[64, 64]".into(),
        "value.lr=1e-3".into(),
        "disc.hidden=[64, 64]".into(),
        "disc.normalize_obs=true".into(),
        "ppo.epochs=10".into(),
        "ppo.minibatch_size=512".into(),
        "ppo.target_kl=0.02".into(),
        "bc.epochs=500".into(),
        "bc.lr_scale=0.3".into(),
        "bc.gail_lr_scale=0.03".into(),
        "select=\"expert-states\"".into(),
    ];
    if n <= MAX_QC_QUBITS {
        sets.push("policy.kind=\"qc\"".into());
        let scale: Vec<String> = input_bounds(&obs, demos)
            .into_iter()
            .map(|b| format!("{:?}", FRAC_PI_2 / b))
            .collect();
        sets.push(format!("policy.input_scale={}", list(scale)));
    } else {
        sets.push("policy.kind=\"cqc\"".into());
        sets.push(format!("policy.qubits={qubits}"));
        sets.push("policy.hidden=[]".into());
    }
    sets
}

fn finite_or(x: f64, or: f64) -> f64 {
    if x.is_finite() {
        x
    } else {
        or
    }
}

/// Per observation component, the magnitude that should map to the edge of the encoding:
/// the larger finite bound, else the largest value in the demonstrations (1 if all are 0).
fn input_bounds(obs: &Space, demos: &Demonstrations) -> Vec<f64> {
    let n = obs.dim();
    let mut data = vec![0.0f64; n];
    if demos.obs_dim == n {
        for row in demos.observations.chunks_exact(n) {
            for (m, x) in data.iter_mut().zip(row) {
                *m = m.max(x.abs());
            }
        }
    }
    let from_data = |i: usize| if data[i] > 0.0 { data[i] } else { 1.0 };
    match obs {
        Space::Box { low, high } => (0..n)
            .map(|i| {
                let b = low[i].abs().max(high[i].abs());
                if b.is_finite() && b > 0.0 {
                    b
                } else {
                    from_data(i)
                }
            })
            .collect(),
        // A one-hot observation: 1 maps to π/2.
        Space::Discrete { .. } => vec![1.0; n],
    }
}

/// The adapted configuration of `env` (a registered task or a built-in one) with `sets`
/// applied after it: the demonstrations come from the `expert` those overrides name.
pub fn adapted_config(env: &str, sets: &[String]) -> Result<GailConfig> {
    let task: TaskId = env.parse()?;
    // The overrides alone first, to find the demonstrations they name.
    let mut first = vec![format!("env=\"{task}\"")];
    first.extend_from_slice(sets);
    let probe = GailConfig::from_toml_str("", "<adapted defaults>", &first)?;
    let demos = Demonstrations::load(std::path::Path::new(&probe.expert))
        .with_context(|| format!("the demonstrations for {task}"))?;
    let mut all = adapted_sets(&task, &demos);
    if probe.policy.kind == PolicyKind::Mlp {
        all.retain(|s| !s.starts_with("policy.input_scale") && !s.starts_with("algo="));
        all.push("algo=\"gail\"".into());
        all.push("policy.hidden=[64, 64]".into());
    }
    all.extend_from_slice(sets);
    Ok(GailConfig::from_toml_str("", "<adapted defaults>", &all)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn demos(obs_dim: usize, rows: &[f64]) -> Demonstrations {
        let n = rows.len() / obs_dim;
        Demonstrations {
            env_id: "x".into(),
            algo: "test".into(),
            seed: None,
            obs_dim,
            observations: rows.to_vec(),
            actions: crate::rl::demos::DemoActions::Discrete(vec![0; n]),
            rewards: vec![-2.0; n],
            episode_lengths: vec![n],
            episode_returns: vec![-2.0 * n as f64],
            qfi: None,
            terminated: None,
            truncated: None,
        }
    }

    #[test]
    fn the_circuit_is_shaped_by_the_spaces_and_scaled_by_bounds_or_data() {
        // Acrobot: bounds 1, 1, 1, 1, 4π, 9π.
        let task = TaskId::Acrobot;
        let d = demos(6, &[0.5, 0.5, 0.5, 0.5, 3.0, -20.0]);
        let sets = adapted_sets(&task, &d);
        let cfg = GailConfig::from_toml_str("", "t", &sets).unwrap();
        assert_eq!(cfg.policy.kind, PolicyKind::Qc);
        assert_eq!(cfg.policy.observables.len(), 6);
        assert_eq!(cfg.target, -2.0);
        let s = &cfg.policy.input_scale;
        assert_eq!(s[0], FRAC_PI_2);
        // (The bounds are float32 values, as Gymnasium's.)
        assert!((s[4] - FRAC_PI_2 / (4.0 * std::f64::consts::PI)).abs() < 1e-7);
        // An unbounded component is scaled by the demonstrations' largest value.
        let obs = Space::Box {
            low: vec![f64::NEG_INFINITY, -2.0],
            high: vec![f64::INFINITY, 1.0],
        };
        assert_eq!(
            input_bounds(&obs, &demos(2, &[0.5, 0.0, -4.0, 0.1])),
            vec![4.0, 2.0]
        );
        assert_eq!(input_bounds(&obs, &demos(2, &[0.0, 0.0])), vec![1.0, 2.0]);
    }
}
