//! The `shoal` command line inside the extension: `_shoal.cli(argv)` runs
//! `shoal::main_with` (the same code as the `shoal` binary) and is what the
//! wheel's `shoal` console script (`shoal/_cli.py`) calls.

use std::process::ExitCode;

use pyo3::prelude::*;

/// Runs the `shoal` command line on `argv` (the arguments after the program
/// name, as `sys.argv[1:]`) and returns its exit status (0 success, 1 a
/// runtime error, 2 a usage error, 130 interrupted). Output goes to the
/// process's stdout and stderr; the GIL is released while it runs.
#[pyfunction]
#[pyo3(signature = (argv))]
fn cli(py: Python<'_>, argv: Vec<String>) -> i32 {
    let args = std::iter::once("shoal".to_string()).chain(argv);
    let code = py.detach(|| shoal::main_with(args));
    // `ExitCode` has no accessor; main_with only returns codes from u8.
    (0..=u8::MAX)
        .find(|c| code == ExitCode::from(*c))
        .map_or(1, i32::from)
}

/// Registers `cli` in the native module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(cli, m)?)?;
    Ok(())
}
