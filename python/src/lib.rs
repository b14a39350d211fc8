//! The native module `shoal._shoal`: thin pyo3 wrappers over the core crates.
//!
//! Every function here converts at the edge (numpy arrays in and out, core
//! errors into the `shoal.errors` hierarchy) and holds no logic of its own.
//! The module is flat; the public Python API lives in `python/shoal/*.py`.

use pyo3::prelude::*;

#[cfg(feature = "cli")]
mod cli;
mod control;
mod cpg;
pub mod errors;
mod experiments;
mod fish;
mod formation;
mod games5;
mod games6;
mod interrupt;
mod link;
mod sim;

/// Fetches the NumPy C API and rust-numpy's borrow-checking capsule now,
/// once: the numpy crate fetches them lazily at the first array made or
/// borrowed and panics (PanicException) if that import fails, which it
/// does when a KeyboardInterrupt is pending (Ctrl-C during the first call
/// returning arrays). Failing here fails the import with the real error.
fn init_numpy(py: Python<'_>) -> PyResult<()> {
    use numpy::{PyArray1, PyArrayMethods};
    // The imports the numpy crate makes, as fallible calls first.
    py.import("numpy")?;
    py.import("numpy.lib")?;
    let a = PyArray1::<f64>::zeros(py, 0, false);
    let _ = a.try_readonly()?;
    Ok(())
}

/// Registers every class and function of the native module.
#[pymodule]
fn _shoal(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    init_numpy(m.py())?;
    #[cfg(feature = "cli")]
    cli::register(m)?;
    control::register(m)?;
    cpg::register(m)?;
    experiments::register(m)?;
    fish::register(m)?;
    formation::register(m)?;
    games5::register(m)?;
    games6::register(m)?;
    link::register(m)?;
    sim::register(m)?;
    Ok(())
}
