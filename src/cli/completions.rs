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
    /// Print one JSON document `{ "shell", "script" }` on stdout instead of the script.
    #[arg(long)]
    json: bool,
}

/// `completions --json`.
#[derive(serde::Serialize)]
struct ScriptView<'a> {
    shell: String,
    script: &'a str,
}

pub fn run(args: Args) -> anyhow::Result<Outcome> {
    let mut script = Vec::new();
    clap_complete::generate(args.shell, &mut Cli::command(), "spinbal", &mut script);
    if args.json {
        super::output::print_json_sorted(&ScriptView {
            shell: args.shell.to_string(),
            script: &String::from_utf8_lossy(&script),
        })?;
    } else {
        use std::io::Write;
        std::io::stdout().write_all(&script)?;
    }
    Ok(Outcome::Ok)
}
