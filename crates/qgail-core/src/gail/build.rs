//! Building what a preset describes: the policy (`qc`, `cqc` or `mlp`), the value network,
//! the discriminator's network and every optimizer.
//!
//! Every (Q)GAIL MLP (value network, discriminator, MLP policy, CQC front end) uses
//! [`Init::ScaledUniform`]: PyTorch's U(−1/√fan_in, 1/√fan_in) drawn from the network's own
//! seeded stream, scale 1 for hidden layers and a per-network scale for the output layer.
//! Every optimizer is [`Adam`](crate::nn::Adam) in [`Precision::Native`] (moments and tensor
//! arithmetic in the parameters' dtype) with the norm-clipping ε of 1e-12. Each policy group
//! gets its own learning rate ([`group_lr`]; table D1: 0.1 for encoding λ and output weights
//! w, 0.01 for variational ν, 3e-4 classical).

use candle_core::Device;

use super::config::{CircuitGradient, GailConfig, PolicyKind};
use crate::envs::Space;
use crate::nn::{Activation, AdamConfig, Init, Mlp, MlpConfig, Precision};
use crate::policy::quantum::Head;
use crate::policy::{
    CqcPolicy, MlpInit, MlpPolicy, MlpPolicyConfig, ParamGroup, Policy, QuantumPolicy,
    QuantumPolicyConfig,
};
use crate::quantum::{AnsatzConfig, GradMethod};
use crate::rng::Rng;

/// The ε in `max_grad_norm / (norm + ε)` of the (Q)GAIL optimizers.
pub const NORM_EPS: f64 = 1e-12;

/// `input → hidden… → output` with `act`, hidden layers at scale 1 and the output layer at
/// `out_scale` (see the module docs).
pub fn mlp(
    input: usize,
    hidden: &[usize],
    output: usize,
    act: Activation,
    out_scale: f64,
    rng: &mut Rng,
    dev: &Device,
) -> anyhow::Result<Mlp> {
    let cfg = MlpConfig::new(input, hidden, output)
        .with_activation(act)
        .with_init(
            Init::ScaledUniform { scale: 1.0 },
            Init::ScaledUniform { scale: out_scale },
        );
    Ok(Mlp::new(cfg, rng, dev)?)
}

/// Adam at `lr`; `clip_value`, `max_grad_norm` and `weight_decay` follow the config's
/// convention that 0 turns them off.
pub fn adam(lr: f64, clip_value: f64, max_grad_norm: f64, weight_decay: f64) -> AdamConfig {
    let on = |x: f64| (x > 0.0).then_some(x);
    AdamConfig::new(lr)
        .with_clip_value(on(clip_value))
        .with_max_grad_norm(on(max_grad_norm))
        .with_weight_decay(weight_decay)
        .with_norm_eps(NORM_EPS)
        .with_precision(Precision::Native)
}

/// Build the preset's policy for the given spaces.
pub fn build_policy(
    cfg: &GailConfig,
    obs_dim: usize,
    action: &Space,
    rng: &mut Rng,
    dev: &Device,
) -> anyhow::Result<Box<dyn Policy>> {
    let p = &cfg.policy;
    if p.kind == PolicyKind::Mlp {
        let pcfg = MlpPolicyConfig {
            hidden: p.hidden.clone(),
            activation: p.activation,
            init_log_std: p.log_std_init,
            init: MlpInit::Uniform,
        };
        return Ok(Box::new(MlpPolicy::new(obs_dim, action, &pcfg, rng, dev)?));
    }
    let seed: u64 = rand::Rng::random(rng);
    let qubits = if p.qubits == 0 { obs_dim } else { p.qubits };
    if p.kind == PolicyKind::Qc && qubits != obs_dim {
        return Err(super::config::ConfigError::Invalid {
            key: "policy.qubits".into(),
            reason: format!("the QC policy encodes observation i on qubit i, so it needs {obs_dim} qubits for {}, got {qubits} (use kind = \"cqc\" to compress)", cfg.env),
        }
        .into());
    }
    let qc = quantum_config(cfg, qubits, action, seed);
    let mut quantum =
        QuantumPolicy::new(&qc, dev).map_err(|e| anyhow::anyhow!("quantum policy: {e}"))?;
    // The device's shots and trajectories draw from their own stream of the policy's seed.
    if let Some(device) = p.noisy_device(rand::Rng::random(&mut crate::rng::stream(seed, 2)))? {
        quantum = quantum.with_noise(device);
    }
    if p.kind == PolicyKind::Qc {
        return Ok(Box::new(quantum));
    }
    let pre = mlp(obs_dim, &p.hidden, qubits, p.activation, 1.0, rng, dev)?;
    Ok(Box::new(CqcPolicy::new(pre, quantum)?))
}

/// The circuit and head of the QC / CQC policy from the preset.
pub fn quantum_config(
    cfg: &GailConfig,
    inputs: usize,
    action: &Space,
    seed: u64,
) -> QuantumPolicyConfig {
    let p = &cfg.policy;
    let circuit = AnsatzConfig {
        qubits: inputs,
        layers: p.layers,
        convention: p.convention,
        entangler: p.entangler,
        topology: p.topology,
        final_entangler: None,
        observables: p.observables.clone(),
        freeze_lambda: !p.train_scaling,
        lambda_value: 1.0,
    };
    let head = match action {
        Space::Discrete { .. } => Head::Softmax { beta: p.beta },
        Space::Box { .. } => Head::Gaussian {
            log_std_init: p.log_std_init,
        },
    };
    let method = match (p.shots, p.grad_method) {
        (0, CircuitGradient::Adjoint) => GradMethod::Adjoint,
        (0, CircuitGradient::ParamShift) => GradMethod::ParamShift,
        (shots, _) => GradMethod::Shots {
            shots: shots as u64,
            seed,
        },
    };
    QuantumPolicyConfig {
        circuit,
        head,
        n_actions: action.dim(),
        method,
        out_init: p.out_init,
        seed,
        input_scale: p.input_scale.clone(),
    }
}

/// The name of the one optimizer group of `policy.single_optimizer`.
pub const SINGLE_GROUP: &str = "policy";

/// Each policy group with its Adam settings: the group's learning rate (× `lr_scale`) and the
/// policy's element-wise clip and norm bound where `policy.clip_value_groups` and
/// `policy.max_grad_norm_groups` name the group (section 5.1: one optimizer per group); with
/// `policy.single_optimizer` every policy parameter in one group, [`SINGLE_GROUP`] (figure D1).
pub fn group_optimizers(
    cfg: &GailConfig,
    policy: &dyn Policy,
    lr_scale: f64,
) -> Vec<(ParamGroup, AdamConfig)> {
    let p = &cfg.policy;
    let applies = |list: &[String], group: &str| list.is_empty() || list.iter().any(|g| g == group);
    let mut groups = policy.param_groups();
    if p.single_optimizer {
        let vars = groups.drain(..).flat_map(|g| g.vars).collect();
        groups.push(ParamGroup::new(SINGLE_GROUP, vars));
    }
    groups
        .into_iter()
        .map(|g| {
            let lr = group_lr(cfg, &g.name) * lr_scale;
            let clip = if applies(&p.clip_value_groups, &g.name) {
                p.clip_value
            } else {
                0.0
            };
            let norm = if applies(&p.max_grad_norm_groups, &g.name) {
                p.max_grad_norm
            } else {
                0.0
            };
            let floor = (g.name == "log_std" && p.log_std_min.is_finite()).then_some(p.log_std_min);
            (g, adam(lr, clip, norm, 0.0).with_lower_bound(floor))
        })
        .collect()
}

/// The learning rate of a policy parameter group.
pub fn group_lr(cfg: &GailConfig, group: &str) -> f64 {
    let p = &cfg.policy;
    match group {
        SINGLE_GROUP => p.lr_single,
        "var" | "ent" => p.lr_var,
        "enc" | "scaling" | "lambda" => p.lr_enc,
        "out" | "w" | "log_std" if p.kind != PolicyKind::Mlp => p.lr_out,
        _ => p.lr_mlp,
    }
}

/// The per-iteration learning-rate decay γ of an optimizer group (`policy.lr_decay_*`; the
/// value network's is 1), grouped as [`group_lr`] groups the rates.
pub fn group_decay(cfg: &GailConfig, group: &str) -> f64 {
    let p = &cfg.policy;
    match group {
        "value" => 1.0,
        SINGLE_GROUP => p.lr_decay_single,
        "var" | "ent" => p.lr_decay_var,
        "enc" | "scaling" | "lambda" => p.lr_decay_enc,
        "out" | "w" | "log_std" if p.kind != PolicyKind::Mlp => p.lr_decay_out,
        _ => p.lr_decay_mlp,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zero_switches_clipping_off_and_group_rates_follow_table_d1() {
        let a = adam(1e-3, 0.0, 0.5, 0.0);
        assert_eq!((a.clip_value, a.max_grad_norm), (None, Some(0.5)));
        assert_eq!(a.precision, Precision::Native);
        let cfg = GailConfig::default();
        assert_eq!(
            (
                group_lr(&cfg, "var"),
                group_lr(&cfg, "enc"),
                group_lr(&cfg, "out")
            ),
            (0.01, 0.1, 0.1)
        );
        assert_eq!(group_lr(&cfg, "pre"), 3e-4);
        let m = mlp(
            3,
            &[4],
            1,
            Activation::Tanh,
            0.1,
            &mut crate::rng::rng(0),
            &Device::Cpu,
        )
        .unwrap();
        assert_eq!(m.num_params(), 3 * 4 + 4 + 4 + 1);
    }

    #[test]
    fn every_kind_builds_with_its_groups() {
        let space = Space::Discrete { n: 2 };
        let groups = |sets: &[&str]| {
            let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
            let cfg = GailConfig::from_toml_str("", "t", &sets).unwrap();
            let p = build_policy(&cfg, 4, &space, &mut crate::rng::rng(0), &Device::Cpu).unwrap();
            p.param_groups()
                .into_iter()
                .map(|g| g.name)
                .collect::<Vec<_>>()
        };
        assert_eq!(groups(&[]), ["var", "enc", "out"]);
        assert_eq!(
            groups(&["policy.entangler=zz"]),
            ["var", "ent", "enc", "out"]
        );
        assert_eq!(groups(&["policy.kind=mlp", "policy.hidden=[8]"]), ["mlp"]);
        let cqc = groups(&[
            "policy.kind=cqc",
            "policy.qubits=3",
            "policy.hidden=[8]",
            "policy.observables=[\"Z0\"]",
        ]);
        assert_eq!(cqc[0], "pre");
    }

    #[test]
    fn group_names_match_the_built_policies() {
        for (sets, continuous) in [
            (vec![], false),
            (
                vec!["policy.entangler=zz", "policy.train_scaling=false"],
                false,
            ),
            (vec!["policy.kind=mlp", "policy.hidden=[8]"], true),
            (
                vec![
                    "policy.kind=cqc",
                    "policy.qubits=3",
                    "policy.hidden=[8]",
                    "policy.observables=[\"Z0\"]",
                ],
                true,
            ),
        ] {
            let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
            let cfg = GailConfig::from_toml_str("", "t", &sets).unwrap();
            let space = if continuous {
                Space::Box {
                    low: vec![-1.0; 2],
                    high: vec![1.0; 2],
                }
            } else {
                Space::Discrete { n: 2 }
            };
            let p = build_policy(&cfg, 4, &space, &mut crate::rng::rng(0), &Device::Cpu).unwrap();
            let built: Vec<String> = p.param_groups().into_iter().map(|g| g.name).collect();
            assert_eq!(built, cfg.policy.group_names(continuous), "{sets:?}");
        }
    }

    #[test]
    fn clipping_follows_the_group_lists_and_single_merges_every_group() {
        let space = Space::Discrete { n: 2 };
        let opts = |sets: &[&str]| {
            let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
            let cfg = GailConfig::from_toml_str("", "t", &sets).unwrap();
            let p = build_policy(&cfg, 4, &space, &mut crate::rng::rng(0), &Device::Cpu).unwrap();
            group_optimizers(&cfg, p.as_ref(), 1.0)
                .into_iter()
                .map(|(g, a)| (g.name, a.clip_value, a.max_grad_norm, a.lr, g.vars.len()))
                .collect::<Vec<_>>()
        };
        let per = opts(&[
            "policy.entangler=zz",
            "policy.clip_value=2",
            "policy.clip_value_groups=[\"var\"]",
            "policy.max_grad_norm=3",
            "policy.max_grad_norm_groups=[\"ent\", \"enc\"]",
        ]);
        let by = |n: &str| per.iter().find(|g| g.0 == n).unwrap().clone();
        assert_eq!((by("var").1, by("var").2), (Some(2.0), None));
        assert_eq!((by("ent").1, by("ent").2), (None, Some(3.0)));
        assert_eq!((by("enc").1, by("enc").2), (None, Some(3.0)));
        assert_eq!((by("out").1, by("out").2), (None, None));
        let single = opts(&[
            "policy.single_optimizer=true",
            "policy.lr_single=0.1",
            "policy.entangler=zz",
        ]);
        assert_eq!(single.len(), 1);
        let (name, clip, _, lr, vars) = single[0].clone();
        assert_eq!(
            (name.as_str(), clip, lr, vars),
            (SINGLE_GROUP, Some(2.0), 0.1, 4)
        );
    }

    #[test]
    fn the_log_std_floor_bounds_only_the_log_std_group() {
        let sets = [
            "env=sensor-dephasing".to_string(),
            "policy.log_std_min=-2.5".into(),
        ];
        let text = crate::presets::find("sensor_dephasing_qgail").unwrap().text;
        let cfg = GailConfig::from_toml_str(text, "t", &sets).unwrap();
        let space = Space::Box {
            low: vec![-4.0; 3],
            high: vec![4.0; 3],
        };
        let p = build_policy(&cfg, 8, &space, &mut crate::rng::rng(0), &Device::Cpu).unwrap();
        for (g, a) in group_optimizers(&cfg, p.as_ref(), 1.0) {
            let want = (g.name == "log_std").then_some(-2.5);
            assert_eq!(a.lower_bound, want, "{}", g.name);
        }
    }
}
