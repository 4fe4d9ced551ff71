//! The variants of appendix D's figures (D1–D5): what each figure trains on top of the
//! presets. Every variant is a preset with `--set` overrides, so `qgail train --config … --set …`
//! reproduces any single run, and the job ids (`<preset>__<name>__s<seed>`) find runs made by
//! an earlier study in the same folder (the presets themselves are shared with figures 3–4).
//! Every appendix figure studies the paper's algorithm, so its cells are [`Variant::paper`]:
//! a warm-started preset's cells switch the warm start off ([`super::variant::warm_started`]).

use super::variant::{cell_name, Variant};

/// Figure D1's single-optimizer settings on Acrobot-v1: one Adam for every policy group at
/// the groups' largest rate of table D1 (0.1) — fixed, and decaying by γ = 0.98 per iteration
/// (0.1 → 0.013 over the preset's 100 iterations).
pub const D1_LR: f64 = 0.1;
pub const D1_DECAY: f64 = 0.98;

/// The variant name of figure D1's per-group cell: the Acrobot preset's own settings, a run of
/// its own (`per-group`) while the preset is warm-started.
pub fn d1_per_group_name() -> String {
    cell_name("acrobot_qgail", true, "per-group")
}

/// Figure D1: Acrobot-v1 with one optimizer for all policy groups against the preset's
/// per-group optimizers.
pub fn d1() -> Vec<Variant> {
    let single = |name: &str, decay: f64| {
        Variant::paper(
            "acrobot_qgail",
            name,
            &[
                "policy.single_optimizer=true".into(),
                format!("policy.lr_single={D1_LR}"),
                format!("policy.lr_decay_single={decay}"),
            ],
        )
    };
    vec![
        Variant::paper("acrobot_qgail", &d1_per_group_name(), &[]),
        single("single-fixed", 1.0),
        single("single-decay", D1_DECAY),
    ]
}

/// The classic tasks of figures D2–D3 and their layers: Acrobot-v1 with L = 2, MountainCar-v0
/// with L = 5.
pub const D2_TASKS: [(&str, usize); 2] = [("acrobot_qgail", 2), ("mountaincar_qgail", 5)];

/// Figures D2 (no clipping) and D3 (element-wise clip to [−2, 2], figure D3's caption; and the
/// norm bound ‖g‖₂ ≤ 3 of the text on the entangling and λ groups only) with trainable ZZ
/// entanglers, so that the entangling group exists.
pub fn d2_d3(clipped: bool) -> Vec<Variant> {
    let mut out = Vec::new();
    for (preset, layers) in D2_TASKS {
        let base = vec![
            format!("policy.layers={layers}"),
            "policy.entangler=zz".to_string(),
            "log_grad_steps=true".to_string(),
        ];
        if !clipped {
            let mut sets = base.clone();
            sets.extend([
                "policy.clip_value=0".into(),
                "policy.max_grad_norm=0".into(),
            ]);
            out.push(Variant::paper(preset, "zz-noclip", &sets));
            continue;
        }
        let mut clip = base.clone();
        clip.extend([
            "policy.clip_value=2".into(),
            "policy.max_grad_norm=0".into(),
        ]);
        out.push(Variant::paper(preset, "zz-clip2", &clip));
        let mut norm = base;
        norm.extend([
            "policy.clip_value=0".into(),
            "policy.max_grad_norm=3".into(),
            "policy.max_grad_norm_groups=[\"ent\",\"enc\"]".into(),
        ]);
        out.push(Variant::paper(preset, "zz-norm3", &norm.clone()));
        // A bound that binds: the paper's clip and norm bound almost never act on our
        // gradients, so this one is set where it changes a fair share of the steps.
        let mut binding = norm;
        binding.retain(|s| !s.starts_with("policy.max_grad_norm="));
        binding.push(format!("policy.max_grad_norm={D3_BINDING_NORM}"));
        out.push(Variant::paper(preset, D3_BINDING, &binding));
    }
    out
}

/// Figure D3's binding norm bound on θ_ent and λ, chosen on the tuning seeds 0–1 of the
/// unclipped ZZ runs (`qgail reproduce figD2 --appendix-seeds 0,1`): their 90th percentiles
/// of the per-step norms are 0.10 (θ_ent) and 0.43 (λ) on Acrobot-v1 and 0.16 and 0.17 on
/// MountainCar-v0, while the paper's [−2, 2] clip and ‖g‖₂ ≤ 3 bound acted on at most 0.1 %
/// of the steps.
pub const D3_BINDING_NORM: f64 = 0.15;

/// The variant name of figure D3's binding norm bound.
pub const D3_BINDING: &str = "zz-norm0.15";

/// The CQC preset of figure D4.
pub const D4_PRESET: &str = "sensor_dephasing_cqc";

/// The variant name of figure D4's λ-fixed cell at L = 4: the CQC preset's own settings on
/// the paper's algorithm (`L4-fixed`, or `preset` where the preset runs it).
pub fn d4_fixed_name() -> String {
    cell_name(D4_PRESET, true, "L4-fixed")
}

/// Figure D4: the CQC policy on the dephasing sensor (`configs/sensor_dephasing_cqc.toml`:
/// λ fixed, L = 4), with λ trained at L = 4 and L = 10.
pub fn d4() -> Vec<Variant> {
    let p = D4_PRESET;
    vec![
        Variant::paper(p, &d4_fixed_name(), &[]),
        Variant::paper(p, "L4-trained", &["policy.train_scaling=true".into()]),
        Variant::paper(
            p,
            "L10-trained",
            &[
                "policy.layers=10".into(),
                "policy.train_scaling=true".into(),
            ],
        ),
    ]
}

/// The sensors of figure D5 with their layer counts: dephasing at L ∈ {1, 4, 6, 10},
/// emission at L ∈ {1, 4} (the paper shows emission at the smaller depths only); each at
/// T ∈ {5, 10} with λ fixed (the presets) and trained: 12 panels of two curves.
pub const D5_GRID: [(&str, &[usize]); 2] = [
    ("sensor_dephasing_qgail", &[1, 4, 6, 10]),
    ("sensor_emission_qgail", &[1, 4]),
];

/// The variant name of a figure-D5 cell: `T<t>-L<l>-fixed` / `…-trained`, or `preset` for
/// T = 5, L = 1, λ fixed (the preset itself) where the preset runs the paper's algorithm
/// ([`cell_name`]).
pub fn d5_name(preset: &str, t: usize, l: usize, trained: bool) -> String {
    let own = format!("T{t}-L{l}-{}", if trained { "trained" } else { "fixed" });
    cell_name(preset, t == 5 && l == 1 && !trained, &own)
}

/// 0.98 × the GRAPE optimum at T = 10, Δt = 0.1 (`qgail sensor grape --noise N --time 10`:
/// dephasing 43.9046, emission 45.5958), the T = 10 runs' target.
pub fn t10_target(preset: &str) -> f64 {
    if preset.contains("dephasing") {
        0.98 * 43.9046
    } else {
        0.98 * 45.5958
    }
}

/// The task id and expert of a sensor preset at evolution time `t` (5 = the preset's own).
pub fn sensor_at(preset: &str, t: usize) -> Vec<String> {
    if t == 5 {
        return Vec::new();
    }
    let noise = if preset.contains("dephasing") {
        "dephasing"
    } else {
        "emission"
    };
    vec![
        format!("env=sensor-{noise}-T{t}"),
        format!("expert=experts/sensor-{noise}-T{t}.npz"),
        format!("target={:.4}", t10_target(preset)),
    ]
}

/// Figure D5: the QC policy on the sensors over L, λ and T (see [`D5_GRID`]).
pub fn d5() -> Vec<Variant> {
    let mut out = Vec::new();
    for (preset, layers) in D5_GRID {
        for t in [5, 10] {
            for &l in layers {
                for trained in [false, true] {
                    let name = d5_name(preset, t, l, trained);
                    let mut sets = sensor_at(preset, t);
                    if l != 1 {
                        sets.push(format!("policy.layers={l}"));
                    }
                    if trained {
                        sets.push("policy.train_scaling=true".into());
                    }
                    out.push(Variant::paper(preset, &name, &sets));
                }
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn d5_has_twelve_panels_of_two_curves_on_the_papers_algorithm() {
        let v = d5();
        assert_eq!(v.len(), 24);
        // Both sensor presets depart from Algorithm 1 (GRAPE expert, selection), so no cell
        // is a preset itself.
        assert!(v.iter().all(|v| v.name != "preset"));
        // The dephasing preset's warm start, selection and expert are undone in every cell.
        let own = v
            .iter()
            .find(|v| v.preset == "sensor_dephasing_qgail" && v.name == "T5-L1-fixed")
            .unwrap();
        assert_eq!(own.sets, ["bc.epochs=0", "select=last", "expert_algo=auto"]);
        let t10 = v.iter().find(|v| v.name == "T10-L6-trained").unwrap();
        assert_eq!(
            t10.sets,
            [
                "bc.epochs=0",
                "select=last",
                "expert_algo=auto",
                "env=sensor-dephasing-T10",
                "expert=experts/sensor-dephasing-T10.npz",
                "target=43.0265",
                "policy.layers=6",
                "policy.train_scaling=true"
            ]
        );
        let emission = v
            .iter()
            .filter(|v| v.preset == "sensor_emission_qgail")
            .all(|v| !v.sets.iter().any(|s| s.starts_with("bc.")));
        assert!(
            emission,
            "the emission preset has no warm start to switch off"
        );
        let names: std::collections::BTreeSet<_> = v.iter().map(|v| v.job_id(0)).collect();
        assert_eq!(names.len(), v.len(), "job ids are unique");
    }

    #[test]
    fn d2_and_d3_share_the_zz_circuits_and_differ_in_clipping() {
        let (d2, d3) = (d2_d3(false), d2_d3(true));
        assert_eq!((d2.len(), d3.len()), (2, 6));
        let binding = d3.iter().find(|v| v.name == D3_BINDING).unwrap();
        assert!(binding
            .sets
            .contains(&format!("policy.max_grad_norm={D3_BINDING_NORM}")));
        assert!(!binding.sets.contains(&"policy.max_grad_norm=3".to_string()));
        for v in d2.iter().chain(&d3) {
            assert!(v.sets.contains(&"policy.entangler=zz".to_string()), "{v:?}");
        }
        assert!(d2
            .iter()
            .all(|v| v.sets.contains(&"policy.clip_value=0".into())));
        assert!(d3
            .iter()
            .any(|v| v.sets.contains(&"policy.clip_value=2".into())));
    }
}
