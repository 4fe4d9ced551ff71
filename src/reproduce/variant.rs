//! A variant of a preset: the unit the study's plan trains on every seed.
//!
//! The study's headline rows are the paper's Algorithm 1 as the paper describes it; the
//! presets as shipped carry our improvements on top of it. [`departures`] lists, from a
//! preset's own text, the settings that are not the paper's algorithm: a behaviour-cloning
//! warm start (`bc.epochs` > 0), a model-selection rule the paper does not describe
//! (`select` other than `last`), and an expert other than the paper's (GRAPE's controls
//! where the paper records A3C+PPO demonstrations). [`paper_sets`] undoes them, so that
//! [`Variant::paper`] is Algorithm 1 with the preset's hyperparameters.

use qgail_core::gail::config::{ExpertChoice, GailConfig, Selection};
use qgail_core::gail::expert::expert_algo;
use qgail_core::rl::experts::ExpertAlgo;

/// One way a preset departs from the paper's Algorithm 1.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Departure {
    /// A behaviour-cloning warm start before the first iteration.
    WarmStart,
    /// A reported policy chosen among the periodic evaluations (the paper reports the last).
    Selection,
    /// An expert other than the paper's for the task (GRAPE on the sensor).
    Expert,
}

impl Departure {
    /// The override that restores the paper's setting.
    pub fn undo(self) -> &'static str {
        match self {
            Departure::WarmStart => "bc.epochs=0",
            Departure::Selection => "select=last",
            Departure::Expert => "expert_algo=auto",
        }
    }

    /// A few words for tables.
    pub fn words(self) -> &'static str {
        match self {
            Departure::WarmStart => "behaviour-cloning warm start",
            Departure::Selection => "policy selection on the expert data",
            Departure::Expert => "GRAPE expert",
        }
    }
}

/// The departures of a config from the paper's Algorithm 1.
pub fn departures_of(cfg: &GailConfig) -> Vec<Departure> {
    let mut out = Vec::new();
    if cfg.bc.epochs > 0 {
        out.push(Departure::WarmStart);
    }
    if cfg.select != Selection::Last {
        out.push(Departure::Selection);
    }
    if cfg.expert_algo != ExpertChoice::Auto
        && expert_algo(cfg) != ExpertAlgo::paper_choice(&cfg.env)
    {
        out.push(Departure::Expert);
    }
    out
}

/// The compiled-in preset `preset` (None for an unknown name).
fn built_in(preset: &str) -> Option<GailConfig> {
    qgail_core::presets::find(preset)
        .and_then(|p| GailConfig::from_toml_str(p.text, p.name, &[]).ok())
}

/// The departures of the compiled-in preset `preset` from the paper's Algorithm 1 (none for
/// an unknown name). Each preset's header says why it departs.
pub fn departures(preset: &str) -> Vec<Departure> {
    built_in(preset)
        .map(|c| departures_of(&c))
        .unwrap_or_default()
}

/// Whether `preset`'s own runs begin with a behaviour-cloning warm start.
pub fn warm_started(preset: &str) -> bool {
    departures(preset).contains(&Departure::WarmStart)
}

/// The overrides that restore the paper's Algorithm 1 for a cell of `preset` (none for a
/// preset that runs it).
pub fn paper_sets(preset: &str) -> Vec<String> {
    departures(preset)
        .iter()
        .map(|d| d.undo().to_string())
        .collect()
}

/// The warm start of the improvement rows (`bc`, `bc-only`): the preset's own `[bc]` where
/// it has one, else the default section with this many epochs.
pub const BC_EPOCHS: usize = 50;

/// The overrides of the warm start the improvement rows add to Algorithm 1: the preset's own
/// `bc.epochs` and `bc.gail_lr_scale` where it warm-starts, else [`BC_EPOCHS`].
pub fn bc_sets(preset: &str) -> Vec<String> {
    match built_in(preset) {
        Some(c) if c.bc.epochs > 0 => vec![
            format!("bc.epochs={}", c.bc.epochs),
            format!("bc.gail_lr_scale={}", c.bc.gail_lr_scale),
        ],
        _ => vec![format!("bc.epochs={BC_EPOCHS}")],
    }
}

/// The variant name of a study cell of `preset` named `own`: `preset` when the cell has the
/// preset's own settings (`is_preset`) and the preset runs the paper's algorithm, `own`
/// otherwise (see [`departures`]).
pub fn cell_name(preset: &str, is_preset: bool, own: &str) -> String {
    if is_preset && departures(preset).is_empty() {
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

    /// A cell of a study of the paper's algorithm: `preset` with [`paper_sets`] and then
    /// `sets` (so a cell may add back one departure, as the warm-start rows do); the preset
    /// itself where `name` is `preset`.
    pub fn paper(preset: &str, name: &str, sets: &[String]) -> Self {
        if name == "preset" {
            return Self::preset(preset);
        }
        let mut all = paper_sets(preset);
        all.extend(sets.iter().cloned());
        Self {
            preset: preset.to_string(),
            name: name.to_string(),
            sets: all,
        }
    }

    /// `preset` with `sets` and its warm start switched off, its other settings (expert,
    /// selection) kept: the transfer study's from-scratch cell, which must share the
    /// fine-tuned run's expert.
    pub fn without_warm_start(preset: &str, name: &str, sets: &[String]) -> Self {
        let mut sets = sets.to_vec();
        if warm_started(preset) {
            sets.push(Departure::WarmStart.undo().into());
        }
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
    fn the_departures_are_read_from_the_presets() {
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
        assert!(departures("cartpole_gail").is_empty());
        assert_eq!(
            departures("sensor_dephasing_qgail"),
            [
                Departure::WarmStart,
                Departure::Selection,
                Departure::Expert
            ]
        );
        assert_eq!(
            departures("sensor_emission_gail"),
            [Departure::Selection, Departure::Expert]
        );
    }

    #[test]
    fn paper_cells_undo_every_departure_first() {
        let v = Variant::paper("acrobot_qgail", "L3-fixed", &["policy.layers=3".into()]);
        assert_eq!(v.sets, ["bc.epochs=0", "policy.layers=3"]);
        let c = Variant::paper("cartpole_gail", "h32", &["policy.hidden=[32]".into()]);
        assert_eq!(c.sets, ["policy.hidden=[32]"]);
        let s = Variant::paper("sensor_emission_qgail", "paper", &[]);
        assert_eq!(s.sets, ["select=last", "expert_algo=auto"]);
        assert_eq!(cell_name("cartpole_gail", true, "paper"), "preset");
        assert_eq!(cell_name("acrobot_qgail", true, "L2-trained"), "L2-trained");
        assert_eq!(cell_name("sensor_emission_gail", true, "paper"), "paper");
        assert_eq!(
            cell_name("acrobot_qgail", false, "L3-trained"),
            "L3-trained"
        );
        // The undoing overrides parse and give the paper's settings.
        let p = qgail_core::presets::find("sensor_dephasing_qgail").unwrap();
        let cfg = GailConfig::from_toml_str(p.text, p.name, &paper_sets(p.name)).unwrap();
        assert!(departures_of(&cfg).is_empty());
        // A warm-start row adds the preset's own warm start back after them.
        let bc = Variant::paper(p.name, "bc", &bc_sets(p.name));
        let cfg = GailConfig::from_toml_str(p.text, p.name, &bc.sets).unwrap();
        assert_eq!(departures_of(&cfg), [Departure::WarmStart]);
        assert_eq!(
            bc_sets("cartpole_qgail"),
            [format!("bc.epochs={BC_EPOCHS}")]
        );
    }

    #[test]
    fn the_transfer_cell_keeps_the_expert_and_selection() {
        let v = Variant::without_warm_start("sensor_dephasing_qgail", "scratch", &[]);
        assert_eq!(v.sets, ["bc.epochs=0"]);
    }
}
