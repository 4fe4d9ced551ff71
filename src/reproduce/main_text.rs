//! The variants of the main text's figures and claims (figures 3–5 and results.md): the
//! layer sweep, each preset's headline cell on the paper's Algorithm 1, our improvement
//! cells beside it, and figure 5's parameter-count controls. Every variant is a preset with
//! `--set` overrides, as in [`super::appendix`] for appendix D.

use anyhow::Result;

use super::variant::Variant;
use qgail_core::gail::config::GailConfig;

/// The layer sweep of figure 3(d–f) for a classic task: L ∈ 1..=5 (1 and 2 when quick), λ
/// trained and fixed. L = 1 needs the encode-first convention (the paper's convention has no
/// encoding layer with one variational layer); the preset's own (L, λ) is the preset variant
/// unless the preset is warm-started ([`super::variant::warm_started`]).
pub fn sweep(cfg: &GailConfig, stem: &str, quick: bool) -> Vec<Variant> {
    let layers: Vec<usize> = if quick { vec![1, 2] } else { (1..=5).collect() };
    let mut out = Vec::new();
    for l in layers {
        for trained in [true, false] {
            out.push(sweep_cell(cfg, stem, l, trained));
        }
    }
    out
}

/// The layer-sweep cell (L = `l`, λ trained or fixed) of a classic task's QGAIL preset.
pub(super) fn sweep_cell(cfg: &GailConfig, stem: &str, l: usize, trained: bool) -> Variant {
    let preset = format!("{stem}_qgail");
    let mut sets = vec![
        format!("policy.layers={l}"),
        format!("policy.train_scaling={trained}"),
    ];
    if l == 1 {
        sets.push("policy.convention=encode-first".into());
    }
    Variant::paper(&preset, &sweep_name(cfg, &preset, l, trained), &sets)
}

/// The variant name of the layer-sweep cell (L, λ trained or fixed) of a classic task's QGAIL
/// preset: `L<l>-trained` / `L<l>-fixed`, or `preset` for the preset's own (L, λ) where the
/// preset runs the paper's algorithm ([`super::variant::cell_name`]).
pub fn sweep_name(cfg: &GailConfig, preset: &str, l: usize, trained: bool) -> String {
    let own = format!("L{l}-{}", if trained { "trained" } else { "fixed" });
    let is_preset = l == cfg.policy.layers && trained == cfg.policy.train_scaling;
    super::variant::cell_name(preset, is_preset, &own)
}

/// The variant name of a sensor preset's own settings under the paper's algorithm: for QGAIL
/// its figure-D5 cell (`T5-L1-fixed` for a preset that departs from it), for GAIL `paper`;
/// `preset` where the preset runs the paper's algorithm itself.
pub fn sensor_paper_name(cfg: &GailConfig, preset: &str) -> String {
    if cfg.algo == qgail_core::gail::config::Algo::Gail {
        return super::variant::cell_name(preset, true, "paper");
    }
    super::appendix::d5_name(preset, 5, cfg.policy.layers, cfg.policy.train_scaling)
}

/// The variant name of a preset's headline cell: the paper's Algorithm 1 with the preset's
/// hyperparameters (its layer-sweep or figure-D5 cell for QGAIL, `paper` for GAIL; `preset`
/// where the preset runs the paper's algorithm itself).
pub fn paper_name(cfg: &GailConfig, preset: &str) -> String {
    if cfg.is_sensor() || cfg.algo == qgail_core::gail::config::Algo::Gail {
        return sensor_paper_name(cfg, preset);
    }
    sweep_name(cfg, preset, cfg.policy.layers, cfg.policy.train_scaling)
}

/// The rows of our improvements beside a preset's headline cell, each a single change to the
/// paper's algorithm: the warm start alone (`bc-only`: the clone, no iteration of
/// Algorithm 1), the warm start followed by Algorithm 1 (`bc`), and on the sensor GRAPE's
/// demonstrations instead of A3C+PPO's (`grape-expert`); the preset as shipped (`preset`)
/// combines its departures.
pub fn improvements(cfg: &GailConfig, preset: &str) -> Vec<Variant> {
    let bc = super::variant::bc_sets(preset);
    let mut only = bc.clone();
    only.push(BC_ONLY.into());
    let mut out = vec![
        Variant::preset(preset),
        Variant::paper(preset, "bc-only", &only),
        Variant::paper(preset, "bc", &bc),
    ];
    if cfg.is_sensor() {
        out.push(Variant::paper(
            preset,
            "grape-expert",
            &["expert_algo=grape".into()],
        ));
    }
    out
}

/// The override of the `bc-only` rows: no iteration of Algorithm 1 after the warm start
/// (kept by `--quick` and `--iterations`, which shorten the other jobs).
pub const BC_ONLY: &str = "iterations=0";

/// Figure 5's hidden width for a task (one hidden layer: 32, 64, 64, 128 for observation
/// dimensions 2, 4, 6, 8 — MountainCar, CartPole, Acrobot, the sensor).
pub fn fig5_width(obs_dim: usize) -> usize {
    match obs_dim {
        0..=2 => 32,
        3..=6 => 64,
        _ => 128,
    }
}

/// The one-hidden-layer width whose MLP policy has about `params` parameters:
/// (obs + 1)·w + (w + 1)·act ≈ params.
pub fn matched_width(params: usize, obs_dim: usize, act_dim: usize) -> usize {
    let w = (params as f64 - act_dim as f64) / (obs_dim + 1 + act_dim) as f64;
    w.round().max(1.0) as usize
}

/// The parameter-count controls of a task (claims): classical GAIL (the paper's algorithm)
/// with figure 5's small MLP and with a parameter-matched MLP.
pub fn controls(q: &GailConfig, stem: &str) -> Result<Vec<Variant>> {
    let task = qgail_core::tasks::task(&q.env)?;
    let (obs, act) = (task.observation_space().dim(), task.action_space().dim());
    let space = task.action_space();
    let policy = qgail_core::gail::build::build_policy(
        q,
        obs,
        &space,
        &mut qgail_core::rng::rng(0),
        &candle_core::Device::Cpu,
    )?;
    let matched = matched_width(policy.num_params(), obs, act);
    let preset = format!("{stem}_gail");
    Ok(vec![
        Variant::paper(
            &preset,
            &format!("mlp{}", fig5_width(obs)),
            &[format!("policy.hidden=[{}]", fig5_width(obs))],
        ),
        Variant::paper(
            &preset,
            &format!("matched{matched}"),
            &[format!("policy.hidden=[{matched}]")],
        ),
    ])
}

/// The headline cell of each of a task's two presets (the paper's Algorithm 1) and the
/// presets as shipped, from the presets' configs (QGAIL's, GAIL's).
pub fn main_cells(stem: &str, presets: [&GailConfig; 2]) -> Vec<Variant> {
    let mut out = Vec::new();
    for (preset, cfg) in [format!("{stem}_qgail"), format!("{stem}_gail")]
        .into_iter()
        .zip(presets)
    {
        out.push(Variant::preset(&preset));
        if cfg.algo == qgail_core::gail::config::Algo::Qgail && !cfg.is_sensor() {
            // The layer sweep's cell at the preset's own (L, λ).
            out.push(sweep_cell(
                cfg,
                stem,
                cfg.policy.layers,
                cfg.policy.train_scaling,
            ));
        } else {
            out.push(Variant::paper(&preset, &paper_name(cfg, &preset), &[]));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn figure_5_widths_and_the_parameter_matched_width() {
        assert_eq!(matched_width(54, 4, 2), 7);
        assert_eq!(
            (fig5_width(2), fig5_width(4), fig5_width(6), fig5_width(8)),
            (32, 64, 64, 128)
        );
    }
}
