//! `qgail circuit` (placeholder until its issue lands; replaced wholesale by that work).

use clap::{Args, Subcommand};

#[derive(Debug, Subcommand)]
pub enum CircuitCmd {}

pub fn run(cmd: CircuitCmd) -> anyhow::Result<()> {
    match cmd {}
}

#[derive(Debug, Args)]
pub struct BenchArgs {}

pub fn bench(_args: BenchArgs) -> anyhow::Result<()> {
    anyhow::bail!("`qgail bench circuit` is not built yet")
}
