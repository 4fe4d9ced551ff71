//! A variant of a preset: the unit the study's plan trains on every seed.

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
    /// The id of this variant's run on `seed`.
    pub fn job_id(&self, seed: u64) -> String {
        format!("{}__{}__s{seed}", self.preset, self.name)
    }
}
