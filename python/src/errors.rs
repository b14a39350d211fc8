//! Conversion of the core crates' errors into the Python exception hierarchy
//! defined in `shoal/errors.py` (one hierarchy, `ShoalError` at its root).

use pyo3::prelude::*;
use pyo3::types::PyType;

/// The kinds of Python exception the bindings raise; each maps to one class of
/// `shoal.errors`.
#[derive(Clone, Copy, Debug)]
pub enum Kind {
    /// Bad parameter value (`ParameterError`, a `ValueError`).
    Parameter,
    /// Malformed file, table or schedule (`ParseError`, a `ValueError`).
    Parse,
    /// Undecodable frame (`DecodeError`, a `ValueError`).
    Decode,
    /// Transport failure (`LinkError`, an `OSError`).
    Link,
}

impl Kind {
    fn class_name(self) -> &'static str {
        match self {
            Kind::Parameter => "ParameterError",
            Kind::Parse => "ParseError",
            Kind::Decode => "DecodeError",
            Kind::Link => "LinkError",
        }
    }
}

/// Builds a `PyErr` of the given kind carrying `message`.
///
/// Falls back to `ValueError` only if `shoal.errors` cannot be imported, which
/// happens solely when the native module is used outside its package.
pub fn error(kind: Kind, message: impl Into<String>) -> PyErr {
    let message = message.into();
    Python::attach(|py| {
        let class = py
            .import("shoal.errors")
            .and_then(|m| m.getattr(kind.class_name()))
            .and_then(|c| c.cast_into::<PyType>().map_err(Into::into));
        match class {
            Ok(class) => PyErr::from_type(class, message),
            Err(_) => pyo3::exceptions::PyValueError::new_err(message),
        }
    })
}

/// Shorthand for a [`Kind::Parameter`] error.
pub fn parameter(message: impl Into<String>) -> PyErr {
    error(Kind::Parameter, message)
}
