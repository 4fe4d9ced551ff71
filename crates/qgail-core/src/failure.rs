//! What kind of failure an error is, told by the types in its chain (never by its text), so
//! that a front end can react to each kind: the command line's exit code, the exception a
//! binding raises.
//!
//! - [`Failure::Usage`]: the request as given cannot run — an unknown or malformed argument,
//!   a config that cannot be read or has a bad key or value, an input whose contents fail
//!   validation, a size over its limit. Fixing the command (or the input) fixes it.
//! - [`Failure::Runtime`]: something failed while running — a file that cannot be read or
//!   written, a missing or damaged run, expert or checkpoint, a lock held by another process.
//! - [`Failure::Diverged`]: training met a NaN or an infinity and stopped (its last good
//!   checkpoint is kept).
//!
//! [`classify`] looks for a divergence anywhere in the chain, and otherwise lets the
//! innermost error of a known type decide (the root cause: an I/O error under a message
//! naming a file is a runtime failure); an error of no known type is a runtime failure. Code
//! that refuses an input without a typed error of its own uses [`BadInput`].

use crate::envs::replay::ReplayError;
use crate::envs::EnvError;
use crate::gail::config::ConfigError;
use crate::gail::quantum_run::NotQuantum;
use crate::gail::run_dir::NotARunDir;
use crate::limits::LimitError;
use crate::nn::checkpoint::CheckpointError;
use crate::noise::NoiseError;
use crate::quantum::QuantumError;
use crate::rl::demos::DemoError;
use crate::rl::RlError;
use crate::sensor::controls::ControlsError;
use crate::sensor::SensorError;

/// The kinds of failure (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Failure {
    Usage,
    Runtime,
    Diverged,
}

/// An input refused as it stands (a flag's value, a name, a file's contents): a
/// [`Failure::Usage`]. The message is the whole line, naming what to fix.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct BadInput(pub String);

impl BadInput {
    pub fn new(message: impl Into<String>) -> Self {
        Self(message.into())
    }
}

/// The kind of failure `err` is (see the module docs).
pub fn classify(err: &anyhow::Error) -> Failure {
    if err.chain().any(is_divergence) {
        return Failure::Diverged;
    }
    let chain: Vec<&(dyn std::error::Error + 'static)> = err.chain().collect();
    chain
        .iter()
        .rev()
        .find_map(|e| kind_of(*e))
        .unwrap_or(Failure::Runtime)
}

fn is_divergence(e: &(dyn std::error::Error + 'static)) -> bool {
    matches!(
        e.downcast_ref::<RlError>(),
        Some(RlError::Diverged { .. } | RlError::NonFinite { .. })
    )
}

/// The kind of one error of the chain, if its type tells.
fn kind_of(e: &(dyn std::error::Error + 'static)) -> Option<Failure> {
    use Failure::{Runtime, Usage};
    if e.is::<std::io::Error>() || e.is::<NotARunDir>() || e.is::<CheckpointError>() {
        return Some(Runtime);
    }
    if e.is::<BadInput>()
        || e.is::<LimitError>()
        || e.is::<EnvError>()
        || e.is::<ReplayError>()
        || e.is::<QuantumError>()
        || e.is::<SensorError>()
        || e.is::<DemoError>()
        || e.is::<ConfigError>()
        || e.is::<NotQuantum>()
    {
        return Some(Usage);
    }
    if let Some(c) = e.downcast_ref::<ControlsError>() {
        return Some(match c {
            ControlsError::Io { .. } => Runtime,
            _ => Usage,
        });
    }
    if let Some(n) = e.downcast_ref::<NoiseError>() {
        return Some(match n {
            NoiseError::OutOfMemory { .. } => Runtime,
            _ => Usage,
        });
    }
    match e.downcast_ref::<RlError>() {
        Some(RlError::Config { .. } | RlError::Env(_)) => Some(Usage),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use anyhow::Context as _;

    fn io() -> std::io::Error {
        std::io::Error::new(std::io::ErrorKind::StorageFull, "No space left on device")
    }

    #[test]
    fn the_innermost_known_type_decides_and_divergence_wins() {
        let usage = anyhow::Error::new(BadInput::new("--jobs must be in 1..=256"));
        assert_eq!(classify(&usage), Failure::Usage);
        // A message around an I/O error is a runtime failure, whatever it says.
        let disk = anyhow::Error::new(io()).context(BadInput::new("--out x.png"));
        assert_eq!(classify(&disk), Failure::Runtime);
        let cfg: anyhow::Error = ConfigError::UnknownKey {
            key: "ppo.clip".into(),
            known: "…".into(),
        }
        .into();
        assert_eq!(classify(&cfg.context("preset x")), Failure::Usage);
        let read: anyhow::Error = ConfigError::Read {
            path: "x.toml".into(),
            reason: "not found".into(),
        }
        .into();
        // A config is part of the request, even one that cannot be read.
        assert_eq!(classify(&read), Failure::Usage);
        let diverged: anyhow::Error = RlError::Diverged {
            iteration: 3,
            site: crate::rl::NonFinite::PolicyLoss,
            hint: "lower policy.lr".into(),
        }
        .into();
        assert_eq!(classify(&diverged.context("training")), Failure::Diverged);
        // Untyped errors are runtime failures.
        let r: anyhow::Result<()> = Err(anyhow::anyhow!("something broke"));
        assert_eq!(classify(&r.context("x").unwrap_err()), Failure::Runtime);
        let lim = crate::limits::check_alloc("episodes", 1e18, 8).unwrap_err();
        assert_eq!(classify(&lim.into()), Failure::Usage);
    }
}
