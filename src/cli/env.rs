//! `qgail env` (placeholder until its issue lands; replaced wholesale by that work).

use clap::{Args, Subcommand};

#[derive(Debug, Subcommand)]
pub enum EnvCmd {}

pub fn run(cmd: EnvCmd) -> anyhow::Result<()> {
    match cmd {}
}

#[derive(Debug, Args)]
pub struct BenchArgs {}

pub fn bench(_args: BenchArgs) -> anyhow::Result<()> {
    anyhow::bail!("`qgail bench env` is not built yet")
}
