//! `spinbal completions`: shell completion scripts.

use super::{Cli, Outcome};
use clap::CommandFactory;

/// Print a shell completion script.
#[derive(clap::Args)]
#[command(
    after_help = "EXAMPLES:\n  spinbal completions bash > ~/.local/share/bash-completion/completions/spinbal\n  \
spinbal completions zsh > ~/.zfunc/_spinbal\n  spinbal completions fish > ~/.config/fish/completions/spinbal.fish"
)]
pub struct Args {
    /// Shell.
    #[arg(value_enum)]
    shell: clap_complete::Shell,
}

pub fn run(args: Args) -> anyhow::Result<Outcome> {
    clap_complete::generate(args.shell, &mut Cli::command(), "spinbal", &mut std::io::stdout());
    Ok(Outcome::Ok)
}
