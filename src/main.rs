//! `shoal`: the command-line front of the shoal stack.
//!
//! Every subcommand lives in its own module under `src/cli/`. Every error,
//! including a command line that does not parse, is printed as one line on
//! stderr and the process exits with status 2.

use std::process::ExitCode;

use clap::Parser;
use clap::error::ErrorKind;

mod cli;

fn main() -> ExitCode {
    let args = match cli::Cli::try_parse() {
        Ok(args) => args,
        Err(err) => return parse_failure(err),
    };
    match cli::run(args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("shoal: error: {}", cli::one_line(&err));
            ExitCode::from(2)
        }
    }
}

/// `--help` and `--version` print as clap renders them; a command line that
/// does not parse becomes one line (clap's first line, which names the
/// offending argument) and exit status 2.
fn parse_failure(err: clap::Error) -> ExitCode {
    match err.kind() {
        ErrorKind::DisplayHelp
        | ErrorKind::DisplayVersion
        | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand => {
            let code = err.exit_code();
            // Printing help can only fail on a closed stdout; nothing to add then.
            let _ = err.print();
            ExitCode::from(u8::try_from(code).unwrap_or(2))
        }
        _ => {
            let rendered = err.render().to_string();
            let first = rendered
                .lines()
                .map(str::trim)
                .find(|l| !l.is_empty())
                .unwrap_or("invalid command line");
            let first = first.strip_prefix("error: ").unwrap_or(first);
            let hint = rendered
                .lines()
                .map(str::trim)
                .find(|l| l.starts_with("[possible values") || l.starts_with("tip:"))
                .map(|l| format!(" {l}"))
                .unwrap_or_default();
            eprintln!("shoal: error: {first}{hint} (see --help)");
            ExitCode::from(2)
        }
    }
}
