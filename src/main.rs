//! `shoal`: the command-line front of the shoal stack.
//!
//! Every subcommand lives in its own module under `src/cli/`; errors are
//! printed as one line on stderr and the process exits with status 2.

use std::process::ExitCode;

use clap::Parser;

mod cli;

fn main() -> ExitCode {
    let args = cli::Cli::parse();
    match cli::run(args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("shoal: error: {}", cli::one_line(&err));
            ExitCode::from(2)
        }
    }
}
