//! `qgail sensor` (placeholder until its issue lands; replaced wholesale by that work).

use clap::Subcommand;

#[derive(Debug, Subcommand)]
pub enum SensorCmd {}

pub fn run(cmd: SensorCmd) -> anyhow::Result<()> {
    match cmd {}
}
