//! `qgail presets`: list the built-in presets, or print one (how `train --config` picks a
//! preset or a file is the library's, [`qgail_core::gail::launch::named_config`]).

use std::io::Write as _;

use anyhow::{Context as _, Result};
use clap::builder::PossibleValuesParser;
use clap::{Args, Subcommand};

use qgail_core::gail::expert::experts_dir;
use qgail_core::presets::{find, names, PRESETS};

/// List the built-in presets of `qgail train`, or print one.
#[derive(Debug, Args)]
pub struct PresetsArgs {
    #[command(subcommand)]
    pub cmd: Option<PresetsCmd>,
}

#[derive(Debug, Subcommand)]
pub enum PresetsCmd {
    /// Print a preset's TOML, header included (save it, edit it, train it with
    /// `qgail train --config FILE`: unchanged, it trains exactly as `--config NAME`).
    Show {
        /// Preset name, as `qgail presets` lists it.
        #[arg(value_parser = PossibleValuesParser::new(names()))]
        name: String,
    },
}

pub fn run(args: PresetsArgs) -> Result<()> {
    match args.cmd {
        None => write_stdout(&listing()),
        Some(PresetsCmd::Show { name }) => match find(&name) {
            Some(p) => write_stdout(p.text),
            None => Err(usage!(
                "no preset `{name}` (presets: {})",
                names().join(", ")
            )),
        },
    }
}

/// One line per preset (name, task, algorithm, its `# summary:` line), then where their
/// experts are cached.
fn listing() -> String {
    let mut out = format!("{:<24} {:<17} {:<6} summary\n", "preset", "task", "algo");
    for p in PRESETS {
        let default = if p.name == qgail_core::presets::DEFAULT {
            " *"
        } else {
            ""
        };
        out.push_str(&format!(
            "{:<24} {:<17} {:<6} {}\n",
            format!("{}{default}", p.name),
            p.key("env").unwrap_or_default(),
            p.key("algo").unwrap_or_default(),
            p.summary()
        ));
    }
    out.push_str(
        "\n* the default of `qgail train`. `qgail train --config NAME` runs a preset, \
         `qgail presets show NAME` prints it.\n",
    );
    let cache = match experts_dir(None) {
        Ok(dir) => dir.display().to_string(),
        Err(e) => format!("unknown ({e})"),
    };
    out.push_str(&format!(
        "Experts are recorded once into {cache} and reused (--experts-dir DIR or QGAIL_EXPERTS=DIR to change).\n"
    ));
    out
}

/// Write `text` to standard output; a closed pipe (`qgail presets | head`) is not an error.
pub(super) fn write_stdout(text: &str) -> Result<()> {
    match std::io::stdout().lock().write_all(text.as_bytes()) {
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        other => other.context("cannot write to stdout"),
    }
}
