//! `shoal`: the command-line front of the shoal stack (the library
//! `shoal::main_with` on the process's arguments; `src/lib.rs`).

use std::process::ExitCode;

fn main() -> ExitCode {
    shoal::main_with(std::env::args_os())
}
