//! The `shoal` command line as a library: [`main_with`] runs it on any
//! argument list (the `shoal` binary, `src/main.rs`, and the Python
//! package's `shoal` console script call it), [`cli::Cli`] is its clap
//! definition (for completions, the man page and tests that walk every
//! option).
//!
//! Every subcommand lives in its own module under `src/cli/`. Every error,
//! including a command line that does not parse, is printed as one line on
//! stderr. Exit status: 0 on success, 2 for a usage error (clap's own, or
//! [`cli::CliError::Usage`]), 1 for a runtime error (I/O, a core crate's
//! failure), 130 for a run ended by SIGINT/SIGTERM (docs/cli.md).

use std::process::ExitCode;

use clap::Parser;
use clap::error::ErrorKind;

pub mod cli;

/// Runs the command line on `args` (the program name first, as
/// `std::env::args_os()` gives it) and returns the exit status.
pub fn main_with<I, T>(args: I) -> ExitCode
where
    I: IntoIterator<Item = T>,
    T: Into<std::ffi::OsString> + Clone,
{
    quiet_on_closed_stdout();
    let args = match cli::Cli::try_parse_from(args) {
        Ok(args) => args,
        Err(err) => return parse_failure(err),
    };
    match cli::run(args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(err @ cli::CliError::Interrupted(_)) => {
            eprintln!("shoal: {}", cli::one_line(&err));
            ExitCode::from(err.exit_code())
        }
        Err(err) => {
            eprintln!("shoal: error: {}", cli::one_line(&err));
            ExitCode::from(err.exit_code())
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
            let mut lines = rendered.lines();
            let first = lines
                .by_ref()
                .map(str::trim)
                .find(|l| !l.is_empty())
                .unwrap_or("invalid command line");
            let mut first = first.strip_prefix("error: ").unwrap_or(first).to_string();
            // A first line ending in ':' introduces an indented list (the
            // missing required arguments, the conflicting members of a
            // group): it goes on the same line.
            if first.ends_with(':') {
                let items: Vec<&str> = lines
                    .take_while(|l| l.starts_with(' ') && !l.trim().is_empty())
                    .map(str::trim)
                    .collect();
                first = format!("{first} {}", items.join(", "));
            }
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

/// A reader that closes the pipe early (`shoal ... | head`) ends the process
/// quietly with the shell's SIGPIPE status (141), as a C program would, instead
/// of the panic that `println!` raises on `EPIPE`. Every other panic is
/// reported by the default hook.
fn quiet_on_closed_stdout() {
    let default = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        let payload = info.payload();
        let message = payload
            .downcast_ref::<String>()
            .map(String::as_str)
            .or_else(|| payload.downcast_ref::<&str>().copied())
            .unwrap_or("");
        if message.contains("Broken pipe") {
            std::process::exit(141);
        }
        default(info)
    }));
}
