//! `qgail completions SHELL`: a shell completion script generated from the same clap
//! definition as the command line itself (subcommands, options, and enumerated values
//! such as the preset names of `presets show`).

use anyhow::Result;
use clap::Args;
use clap_complete::Shell;

/// Print a shell completion script, e.g.
/// `qgail completions bash > ~/.local/share/bash-completion/completions/qgail`,
/// `qgail completions zsh > ~/.zfunc/_qgail` (with `~/.zfunc` on `fpath`),
/// `qgail completions fish > ~/.config/fish/completions/qgail.fish`.
#[derive(Debug, Args)]
pub struct CompletionsArgs {
    /// The shell.
    #[arg(value_enum)]
    pub shell: Shell,
}

/// Generate the script for `cmd` (the binary's full clap command).
pub fn run(args: CompletionsArgs, mut cmd: clap::Command) -> Result<()> {
    let name = cmd.get_name().to_string();
    let mut script = Vec::new();
    clap_complete::generate(args.shell, &mut cmd, name, &mut script);
    super::presets::write_stdout(&String::from_utf8_lossy(&script))
}
