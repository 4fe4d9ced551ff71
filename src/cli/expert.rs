//! `qgail expert` (placeholder until the experts issue lands).

use clap::Args;

#[derive(Debug, Args)]
pub struct ExpertArgs {}

pub fn run(_args: ExpertArgs) -> anyhow::Result<()> {
    anyhow::bail!("`qgail expert` is not built yet")
}
