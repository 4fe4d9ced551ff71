//! The hash of a run's config that its checkpoint records (see [`super`]).

use anyhow::{Context, Result};

use crate::gail::config::GailConfig;
use crate::nn::checkpoint::digest::Fnv64;

/// Top-level config keys left out of [`config_hash`]: raising `iterations` extends a run,
/// and the others only decide how often to evaluate and checkpoint, how to measure, and
/// which checkpoint is reported, how many threads compute the (thread-count independent) result. `expert` and
/// `expert_checksum` say where the expert file is and pin its content; the pin is checked on
/// its own when a run resumes, so a run keeps its hash when its expert path is resolved
/// (runs made before experts were pinned still open).
pub const UNHASHED_KEYS: &[&str] = &[
    "iterations",
    "eval_every",
    "eval_episodes",
    "final_eval_episodes",
    "eval_deterministic",
    "target",
    "stop_at_target",
    "select",
    "select_from",
    "checkpoint_every",
    "threads",
    "expert",
    "expert_checksum",
];

/// Keys added after checkpoints began to record the hash: a key at its default (the value
/// [`GailConfig::default`] gives it) is left out of the hash, so a config written before
/// the key existed keeps its hash (and its runs still resume and open); any other value is
/// hashed.
pub const LATER_KEYS: &[&str] = &[
    "policy.lr_decay_var",
    "policy.lr_decay_enc",
    "policy.lr_decay_out",
    "policy.lr_decay_mlp",
    "policy.single_optimizer",
    "policy.lr_single",
    "policy.lr_decay_single",
    "policy.clip_value_groups",
    "policy.max_grad_norm_groups",
    "log_grad_steps",
    "policy.log_std_min",
    "disc.input_noise",
    "bc.gail_lr_scale",
    "policy.noise",
    "policy.noise_method",
    "policy.noise_trajectories",
    "budget_circuits",
];

/// Hash of everything in `cfg` a checkpoint depends on (all keys but [`UNHASHED_KEYS`], and
/// [`LATER_KEYS`] at their defaults), as `fnv1a64:` and 16 hex digits.
pub fn config_hash(cfg: &GailConfig) -> Result<String> {
    hash_without(cfg, UNHASHED_KEYS)
}

/// The hash checkpoints recorded before experts were pinned: `expert` (then always the
/// preset's relative path) was part of it. Accepted on load so that earlier runs still open.
pub fn legacy_config_hash(cfg: &GailConfig) -> Result<String> {
    let keys: Vec<&str> = UNHASHED_KEYS
        .iter()
        .copied()
        .filter(|k| *k != "expert")
        .collect();
    hash_without(cfg, &keys)
}

/// `key = value` lines of every leaf of `cfg`'s TOML form but the top-level `keys`.
fn leaf_lines(cfg: &GailConfig, keys: &[&str]) -> Result<Vec<String>> {
    let mut table: toml::Table = toml::from_str(&cfg.to_toml_string())
        .context("the resolved config does not read back as TOML")?;
    for k in keys {
        table.remove(*k);
    }
    let mut lines = Vec::new();
    flatten("", &toml::Value::Table(table), &mut lines);
    Ok(lines)
}

/// The lines of [`LATER_KEYS`] at their defaults.
fn later_defaults() -> Result<Vec<String>> {
    let lines = leaf_lines(&GailConfig::default(), &[])?;
    Ok(lines
        .into_iter()
        .filter(|l| LATER_KEYS.iter().any(|k| l.starts_with(&format!("{k} = "))))
        .collect())
}

fn hash_without(cfg: &GailConfig, keys: &[&str]) -> Result<String> {
    let mut lines = leaf_lines(cfg, keys)?;
    let defaults = later_defaults()?;
    lines.retain(|l| !defaults.contains(l));
    lines.sort();
    let mut h = Fnv64::default();
    for l in &lines {
        h.field(l.as_bytes());
    }
    Ok(h.tag())
}

/// `dotted.key = value` lines of every leaf of `v` (independent of key order in the file).
fn flatten(prefix: &str, v: &toml::Value, out: &mut Vec<String>) {
    match v {
        toml::Value::Table(t) => {
            for (k, x) in t {
                let key = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                flatten(&key, x, out);
            }
        }
        leaf => out.push(format!("{prefix} = {leaf}")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hash_ignores_run_length_keys_but_not_training_keys() -> Result<()> {
        let base = GailConfig::default();
        let h = config_hash(&base)?;
        assert!(h.starts_with("fnv1a64:") && h.len() == 24, "{h}");
        let mut longer = base.clone();
        longer.iterations += 10;
        longer.threads = 3;
        assert_eq!(config_hash(&longer)?, h);
        let mut other = base.clone();
        other.disc.lr *= 2.0;
        assert_ne!(config_hash(&other)?, h);
        let mut seed = base;
        seed.seed += 1;
        assert_ne!(config_hash(&seed)?, h);
        Ok(())
    }

    #[test]
    fn later_keys_keep_the_defaults_they_were_added_with() -> Result<()> {
        // A changed default would change the hash of every earlier run that lacks the key.
        let mut got = later_defaults()?;
        got.sort();
        let mut want = vec![
            "policy.lr_decay_var = 1.0",
            "policy.lr_decay_enc = 1.0",
            "policy.lr_decay_out = 1.0",
            "policy.lr_decay_mlp = 1.0",
            "policy.single_optimizer = false",
            "policy.lr_single = 0.01",
            "policy.lr_decay_single = 1.0",
            "policy.clip_value_groups = []",
            "policy.max_grad_norm_groups = []",
            "log_grad_steps = false",
            "policy.log_std_min = -inf",
            "disc.input_noise = 0.0",
            "bc.gail_lr_scale = 1.0",
            "policy.noise = \"none\"",
            "policy.noise_method = \"density-matrix\"",
            "policy.noise_trajectories = 0",
            "budget_circuits = 0",
        ];
        want.sort();
        assert_eq!(got, want);
        Ok(())
    }

    #[test]
    fn keys_added_later_keep_old_hashes_at_their_defaults() -> Result<()> {
        // A run's config.toml written before `policy.lr_decay_*` existed, and the hash its
        // checkpoint recorded (`qgail train --set iterations=1` with the binary of that
        // time): runs made then must still resume and open.
        let text = include_str!("../../../tests/fixtures/config_before_lr_decay.toml");
        let old = GailConfig::from_toml_str(text, "config.toml", &[])?;
        assert_eq!(config_hash(&old)?, "fnv1a64:8b1754b4b23ff691");
        let base = GailConfig::default();
        let mut decayed = base.clone();
        decayed.policy.lr_decay_var = 0.99;
        assert_ne!(config_hash(&decayed)?, config_hash(&base)?);
        Ok(())
    }

    #[test]
    fn the_pinned_expert_is_outside_the_hash_and_inside_the_legacy_one() -> Result<()> {
        let base = GailConfig::default();
        let mut pinned = base.clone();
        pinned.expert = "/home/u/.local/share/qgail/experts/CartPole-v1__ppo__0.npz".into();
        pinned.expert_checksum = "fnv1a64:0123456789abcdef".into();
        assert_eq!(config_hash(&pinned)?, config_hash(&base)?);
        // The legacy hash (written before pinning) still tells experts apart, never checksums.
        assert_ne!(legacy_config_hash(&pinned)?, legacy_config_hash(&base)?);
        let mut summed = base.clone();
        summed.expert_checksum = pinned.expert_checksum.clone();
        assert_eq!(legacy_config_hash(&summed)?, legacy_config_hash(&base)?);
        Ok(())
    }
}
