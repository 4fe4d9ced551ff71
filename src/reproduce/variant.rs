//! A variant of a preset: the unit the study's plan trains on every seed.

use qgail_core::gail::config::GailConfig;

/// Whether `preset`'s own runs begin with a behaviour-cloning warm start (`bc.epochs` > 0
/// in the compiled-in preset: a departure from the paper's Algorithm 1, each such preset's
/// header says why). The figures that study the paper's algorithm over its settings (the
/// layer sweeps of figure 3(d–f), figures D1–D3 and D5) switch the warm start off in every
/// cell of these presets (`bc.epochs=0`, which also drops `bc.gail_lr_scale`); a cell that
/// would otherwise be the preset itself is then a run of its own ([`cell_name`]), and so do
/// the convergence claims (steps to the target). Figures 3(a–c) and 4, the final-score rows
/// of the results table and the parameter-count controls (variants of the GAIL presets)
/// show the presets as they are.
pub fn warm_started(preset: &str) -> bool {
    qgail_core::presets::find(preset)
        .and_then(|p| GailConfig::from_toml_str(p.text, p.name, &[]).ok())
        .is_some_and(|c| c.bc.epochs > 0)
}

/// The override that restores the paper's Algorithm 1 for a cell of `preset` (none for a
/// preset without a warm start).
pub fn paper_sets(preset: &str) -> Vec<String> {
    if warm_started(preset) {
        vec!["bc.epochs=0".into()]
    } else {
        Vec::new()
    }
}

/// The variant name of a study cell of `preset` named `own`: `preset` when the cell has the
/// preset's own settings (`is_preset`) and the preset runs the paper's algorithm, `own`
/// otherwise (see [`warm_started`]).
pub fn cell_name(preset: &str, is_preset: bool, own: &str) -> String {
    if is_preset && !warm_started(preset) {
        "preset".into()
    } else {
        own.into()
    }
}

/// One configuration the study trains: a preset and the overrides that make the variant.
#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub struct Variant {
    /// Preset stem, e.g. `cartpole_qgail`.
    pub preset: String,
    /// Short name of the change (`preset` for the preset itself), part of the job id.
    pub name: String,
    pub sets: Vec<String>,
}

impl Variant {
    pub fn preset(preset: &str) -> Self {
        Self {
            preset: preset.to_string(),
            name: "preset".into(),
            sets: Vec::new(),
        }
    }

    /// A cell of a study of the paper's algorithm: `preset` with `sets` and, for a
    /// warm-started preset, [`paper_sets`]; the preset itself where `name` is `preset`.
    pub fn paper(preset: &str, name: &str, sets: &[String]) -> Self {
        if name == "preset" {
            return Self::preset(preset);
        }
        let mut sets = sets.to_vec();
        sets.extend(paper_sets(preset));
        Self {
            preset: preset.to_string(),
            name: name.to_string(),
            sets,
        }
    }

    /// The id of this variant's run on `seed`.
    pub fn job_id(&self, seed: u64) -> String {
        format!("{}__{}__s{seed}", self.preset, self.name)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_warm_started_presets_are_read_from_the_presets() {
        let warm: Vec<&str> = qgail_core::presets::names()
            .into_iter()
            .filter(|p| warm_started(p))
            .collect();
        assert_eq!(
            warm,
            [
                "acrobot_qgail",
                "mountaincar_qgail",
                "sensor_dephasing_qgail",
                "sensor_dephasing_gail",
                "sensor_dephasing_n2_qgail",
                "sensor_dephasing_n2_gail",
                "sensor_dephasing_mp_qgail",
                "sensor_dephasing_mp_gail"
            ]
        );
        assert!(!warm_started("no_such_preset"));
    }

    #[test]
    fn paper_cells_switch_the_warm_start_off() {
        let v = Variant::paper("acrobot_qgail", "L3-fixed", &["policy.layers=3".into()]);
        assert_eq!(v.sets, ["policy.layers=3", "bc.epochs=0"]);
        let c = Variant::paper("cartpole_qgail", "L3-fixed", &["policy.layers=3".into()]);
        assert_eq!(c.sets, ["policy.layers=3"]);
        assert_eq!(cell_name("cartpole_qgail", true, "L2-trained"), "preset");
        assert_eq!(cell_name("acrobot_qgail", true, "L2-trained"), "L2-trained");
        assert_eq!(
            cell_name("acrobot_qgail", false, "L3-trained"),
            "L3-trained"
        );
    }
}
