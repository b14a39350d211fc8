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
mod fish;
mod formation;
mod games5;
mod games6;
mod link;
mod sim;

/// Registers every class and function of the native module.
#[pymodule]
fn _shoal(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    #[cfg(feature = "cli")]
    cli::register(m)?;
    control::register(m)?;
    cpg::register(m)?;
    fish::register(m)?;
    formation::register(m)?;
    games5::register(m)?;
    games6::register(m)?;
    link::register(m)?;
    sim::register(m)?;
    Ok(())
}
