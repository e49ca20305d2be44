//! The `spinbal` binary: maps `cli::run()` to an exit code and nothing else.
//!
//! Exit status: 0 success, 1 a checked requirement failed (with `--strict`),
//! 2 bad input or usage.

mod cli;

fn main() -> std::process::ExitCode {
    cli::main()
}
