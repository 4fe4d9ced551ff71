//! Where a study reads its presets, and the presets' stems by task.

use std::path::PathBuf;

use anyhow::{Context, Result};

use qgail_core::gail::config::GailConfig;

/// The tasks of the study and their presets (`configs/<stem>_qgail.toml`, `…_gail.toml`).
pub const CLASSIC: [&str; 3] = ["cartpole", "mountaincar", "acrobot"];
pub const SENSORS: [&str; 2] = ["sensor_dephasing", "sensor_emission"];

/// Where the study reads its presets: the compiled-in ones (the default, so that the study
/// runs from any directory, the repository or not), or the `<preset>.toml` files of a folder
/// (`--configs DIR`).
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Presets {
    BuiltIn,
    Dir(PathBuf),
}

impl Presets {
    /// `--configs`: a folder, or the compiled-in presets without one.
    pub fn from_flag(dir: Option<PathBuf>) -> Self {
        dir.map_or(Self::BuiltIn, Self::Dir)
    }

    /// The config of preset `stem` with `sets` applied.
    pub fn load(&self, stem: &str, sets: &[String]) -> Result<GailConfig> {
        match self {
            Self::BuiltIn => {
                let p = qgail_core::presets::find(stem).ok_or_else(|| {
                    qgail_core::failure::BadInput(format!("no built-in preset `{stem}`"))
                })?;
                Ok(GailConfig::from_toml_str(p.text, stem, sets)?)
            }
            Self::Dir(dir) => {
                let path = dir.join(format!("{stem}.toml"));
                Ok(GailConfig::load(&path.to_string_lossy(), sets)?)
            }
        }
    }

    /// The `train --config` value that names preset `stem`.
    pub fn config_arg(&self, stem: &str) -> String {
        match self {
            Self::BuiltIn => stem.to_string(),
            Self::Dir(dir) => dir.join(format!("{stem}.toml")).display().to_string(),
        }
    }

    /// The same presets with a folder named by its absolute path (for jobs that run in
    /// another working directory).
    pub fn absolute(&self) -> Result<Self> {
        Ok(match self {
            Self::BuiltIn => Self::BuiltIn,
            Self::Dir(dir) => Self::Dir(
                std::path::absolute(dir)
                    .with_context(|| format!("cannot make {} absolute", dir.display()))?,
            ),
        })
    }
}

/// The preset `stem` as it resolves (for its layers, λ and sizes).
pub fn load_preset(configs: &Presets, stem: &str) -> Result<GailConfig> {
    configs
        .load(stem, &[])
        .with_context(|| format!("preset {stem}"))
}
