//! `qgail train` and `qgail eval` (placeholder until the QGAIL issue lands).

use clap::Args;

#[derive(Debug, Args)]
pub struct TrainArgs {}

#[derive(Debug, Args)]
pub struct EvalArgs {}

pub fn run(_args: TrainArgs) -> anyhow::Result<()> {
    anyhow::bail!("`qgail train` is not built yet")
}

pub fn eval(_args: EvalArgs) -> anyhow::Result<()> {
    anyhow::bail!("`qgail eval` is not built yet")
}
