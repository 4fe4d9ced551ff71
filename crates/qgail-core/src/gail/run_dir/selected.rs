//! `selected.safetensors`: the policy a run with `select = "expert-nll"` reports
//! ([`crate::gail::select`]), written atomically beside the checkpoint with the same config
//! hash, so a resumed or reopened run cannot pair it with another config's weights.

use std::collections::BTreeMap;

use anyhow::{Context, Result};
use candle_core::{Device, Tensor};
use serde::{Deserialize, Serialize};

use super::{config_hash, RunDir};
use crate::gail::select::{SelectedMeta, SELECTED};
use crate::nn::checkpoint::{load_checkpoint, save_tensors, Checkpoint};

const META_KEY: &str = "qgail.selected";
const HASH_KEY: &str = super::CONFIG_HASH_KEY;

/// A policy's final evaluation (what `summary.json` reports for the other policy when the
/// selected one is the headline).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PolicyEval {
    pub mean_return: f64,
    pub std_return: f64,
    pub final_qfi: Option<f64>,
}

impl RunDir {
    /// Save the selected policy's tensors (`policy.*` only) with `meta`.
    pub fn save_selected(&self, tensors: Vec<(String, Tensor)>, meta: &SelectedMeta) -> Result<()> {
        self.lock()?;
        let mut metadata = BTreeMap::from([(META_KEY.to_string(), serde_json::to_string(meta)?)]);
        metadata.insert(HASH_KEY.into(), config_hash(&self.read_config()?)?);
        let tensors: Vec<_> = tensors
            .into_iter()
            .filter(|(k, _)| k.starts_with("policy."))
            .collect();
        save_tensors(&self.file(SELECTED), &tensors, &metadata)?;
        Ok(())
    }

    pub fn has_selected(&self) -> bool {
        self.file(SELECTED).is_file()
    }

    /// Load the selected policy, refusing one saved under another config
    /// ([`RunDir::load_checkpoint`]'s check).
    pub fn load_selected(&self) -> Result<(Checkpoint, SelectedMeta)> {
        let p = self.file(SELECTED);
        let ckpt = load_checkpoint(&p, &Device::Cpu)?;
        let saved = ckpt
            .metadata
            .get(HASH_KEY)
            .with_context(|| format!("{} records no config hash", p.display()))?;
        self.check_belongs(&p, saved)?;
        let json = ckpt
            .metadata
            .get(META_KEY)
            .with_context(|| format!("{} has no selection record", p.display()))?;
        let meta = serde_json::from_str(json).context("selection record")?;
        Ok((ckpt, meta))
    }
}
