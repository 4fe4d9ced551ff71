//! `parent.json`: the run a fine-tuned run started from ([`crate::gail::finetune`]).

use anyhow::{Context, Result};
use serde::{Deserialize, Serialize};

use super::{write_atomic, RunDir};

/// The run a fine-tuned run started from.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Parent {
    /// The parent run's directory (absolute).
    pub run: String,
    /// [`config_hash`] of the parent's `config.toml`.
    pub config_hash: String,
    /// The iteration of the parent's policy it started from, and which one (`last` or
    /// `selected`; the value network and discriminator are always the last checkpoint's).
    pub iteration: usize,
    pub checkpoint: String,
}

impl RunDir {
    /// Record the run a fine-tuned run started from (`parent.json`).
    pub fn write_parent(&self, p: &Parent) -> Result<()> {
        write_atomic(
            &self.file(crate::gail::finetune::PARENT),
            serde_json::to_string_pretty(p)?.as_bytes(),
        )
    }

    /// The run's parent, when it is a fine-tuned run (`None`: no `parent.json`).
    pub fn read_parent(&self) -> Result<Option<Parent>> {
        let p = self.file(crate::gail::finetune::PARENT);
        if !p.is_file() {
            return Ok(None);
        }
        let text =
            std::fs::read_to_string(&p).with_context(|| format!("cannot read {}", p.display()))?;
        Ok(Some(
            serde_json::from_str(&text).with_context(|| format!("{} is damaged", p.display()))?,
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_parent_round_trips_and_its_absence_is_none() {
        let tmp = tempfile::tempdir().unwrap();
        let run = RunDir::at(tmp.path().to_path_buf());
        assert_eq!(run.read_parent().unwrap(), None);
        let p = Parent {
            run: "/runs/a".into(),
            config_hash: "fnv1a64:0123456789abcdef".into(),
            iteration: 7,
            checkpoint: "selected".into(),
        };
        run.write_parent(&p).unwrap();
        assert_eq!(run.read_parent().unwrap(), Some(p));
    }
}
