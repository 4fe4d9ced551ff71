//! The cells that single claims of the paper's text test beyond figures 3–5 and the
//! improvement rows (their ids are those of `docs/results/claims.md`, where each test is
//! written down before the study runs). Every cell is the paper's Algorithm 1 with one
//! change against the task's headline cell ([`Variant::paper`]), trained on the reporting
//! seeds like every main-text cell.

use anyhow::Result;

use super::main_text::{sweep_cell, BC_ONLY};
use super::variant::{bc_sets, Variant};
use qgail_core::gail::config::GailConfig;

/// The expert-data sizes of C89 (behaviour cloning) and C102–C103 (QGAIL): 10 and 30
/// episodes beside the presets' 100.
pub const FEWER_EPISODES: [usize; 2] = [10, 30];

/// The presets on which the expert-data sizes are tested (C89, C102–C103: CartPole and the
/// dephasing sensor).
pub const EPISODE_PRESETS: [&str; 2] = ["cartpole_qgail", "sensor_dephasing_qgail"];

/// The name of Algorithm 1 on `n` expert episodes (`ep<n>`), or of behaviour cloning alone on
/// them (`bc-only-ep<n>`).
pub fn episodes_name(n: usize, bc_only: bool) -> String {
    if bc_only {
        format!("bc-only-ep{n}")
    } else {
        format!("ep{n}")
    }
}

/// The name of the sensor cells without the element-wise gradient clip (C66–C67).
pub const NO_CLIP: &str = "noclip";

/// The name of Acrobot's cell with the paper's larger rate for the variational angles
/// (C141: `lr_var` 0.1 against the preset's 0.01).
pub const LR_VAR_LARGE: &str = "lr-var0.1";

/// The rate of [`LR_VAR_LARGE`].
pub const LR_VAR_LARGE_VALUE: f64 = 0.1;

/// The name of the observables cells (C145–C147): CartPole with one Z per qubit instead of
/// the paper's Z1Z2Z3Z4 (the preset's); MountainCar and Acrobot with the paper's single
/// Pauli-Z word over all qubits instead of the presets' per-qubit readout.
pub fn observables_name(stem: &str) -> &'static str {
    if stem == "cartpole" {
        "obs-per-qubit"
    } else {
        "obs-paper"
    }
}

/// The observables of [`observables_name`]'s cell of a task on `qubits` qubits.
fn observables_set(stem: &str, qubits: usize) -> String {
    let list: Vec<String> = if stem == "cartpole" {
        (0..qubits).map(|q| format!("\"Z{q}\"")).collect()
    } else {
        vec![format!("\"{}\"", "Z".repeat(qubits))]
    };
    format!("policy.observables=[{}]", list.join(","))
}

/// The layers of MountainCar's deeper sweep cells (C24: "up to 5 or 6 layers").
pub const DEEP_LAYERS: usize = 6;

/// The claim cells of classic task `stem` (its QGAIL preset `q`, a QC policy with one qubit
/// per observation entry).
pub fn classic(q: &GailConfig, stem: &str) -> Result<Vec<Variant>> {
    let preset = format!("{stem}_qgail");
    let qubits = qgail_core::tasks::task(&q.env)?.observation_space().dim();
    let mut out = vec![Variant::paper(
        &preset,
        observables_name(stem),
        &[observables_set(stem, qubits)],
    )];
    match stem {
        "mountaincar" => {
            for trained in [true, false] {
                out.push(sweep_cell(q, stem, DEEP_LAYERS, trained));
            }
        }
        "acrobot" => out.push(Variant::paper(
            &preset,
            LR_VAR_LARGE,
            &[format!("policy.lr_var={LR_VAR_LARGE_VALUE}")],
        )),
        _ => {}
    }
    if EPISODE_PRESETS.contains(&preset.as_str()) {
        out.extend(episodes(&preset));
    }
    Ok(out)
}

/// The claim cells of sensor `stem`'s QGAIL preset.
pub fn sensor(stem: &str) -> Vec<Variant> {
    let preset = format!("{stem}_qgail");
    let mut out = vec![Variant::paper(
        &preset,
        NO_CLIP,
        &["policy.clip_value=0".into()],
    )];
    if EPISODE_PRESETS.contains(&preset.as_str()) {
        out.extend(episodes(&preset));
    }
    out
}

/// Algorithm 1 and behaviour cloning alone on [`FEWER_EPISODES`] of `preset`'s expert data.
fn episodes(preset: &str) -> Vec<Variant> {
    let mut out = Vec::new();
    for n in FEWER_EPISODES {
        let set = format!("expert_episodes={n}");
        out.push(Variant::paper(
            preset,
            &episodes_name(n, false),
            std::slice::from_ref(&set),
        ));
        let mut only = bc_sets(preset);
        only.extend([set, BC_ONLY.to_string()]);
        out.push(Variant::paper(preset, &episodes_name(n, true), &only));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn preset(stem: &str) -> GailConfig {
        let p = qgail_core::presets::find(stem).unwrap();
        GailConfig::from_toml_str(p.text, p.name, &[]).unwrap()
    }

    #[test]
    fn every_claim_cell_parses_and_changes_its_headline_cell() {
        let mut all = Vec::new();
        for stem in super::super::presets::CLASSIC {
            all.extend(classic(&preset(&format!("{stem}_qgail")), stem).unwrap());
        }
        for stem in super::super::presets::SENSORS {
            all.extend(sensor(stem));
        }
        // 3 observables cells, MountainCar's two L = 6 cells, Acrobot's rate, 2 sensors
        // without the clip, and 2 presets × 2 sizes × (QGAIL, BC alone).
        assert_eq!(all.len(), 3 + 2 + 1 + 2 + 8, "{all:?}");
        for v in &all {
            let cfg = preset(&v.preset);
            let changed = GailConfig::from_toml_str(
                qgail_core::presets::find(&v.preset).unwrap().text,
                &v.preset,
                &v.sets,
            )
            .unwrap_or_else(|e| panic!("{} {}: {e}", v.preset, v.name));
            assert_ne!(changed, cfg, "{} {}", v.preset, v.name);
        }
        let acro = all
            .iter()
            .find(|v| v.preset == "acrobot_qgail" && v.name == "obs-paper")
            .unwrap();
        assert_eq!(acro.sets.last().unwrap(), "policy.observables=[\"ZZZZZZ\"]");
        let cart = all
            .iter()
            .find(|v| v.preset == "cartpole_qgail" && v.name == "obs-per-qubit")
            .unwrap();
        assert_eq!(
            cart.sets.last().unwrap(),
            "policy.observables=[\"Z0\",\"Z1\",\"Z2\",\"Z3\"]"
        );
        let few = all
            .iter()
            .find(|v| v.preset == "sensor_dephasing_qgail" && v.name == "bc-only-ep10")
            .unwrap();
        assert!(few.sets.contains(&"expert_episodes=10".to_string()));
        assert!(few.sets.contains(&BC_ONLY.to_string()));
        assert!(few.sets.contains(&"bc.epochs=50".to_string()));
    }
}
