//! [`ModelSpec`]: which CPG model and which integration method, as one
//! value in which an invalid pairing cannot be written.
//!
//! * [`ModelSpec::Linear`]: the partially linearized CPG of thesis
//!   eqs. (3.5)-(3.8) (amplitude eq. 3.5, offset eq. 3.6, phase eq. 3.7 with
//!   the stable coupling sign of eq. 3.3, output eq. 3.8; structural gains
//!   eqs. 3.11-3.13), stepped by its exact discretization or by RK4
//!   ([`LinearMethod`]).
//! * [`ModelSpec::Ijspeert`]: Ijspeert's CPG, thesis eqs. (3.16)-(3.19)
//!   (phase eq. 3.16, amplitude eq. 3.17, offset eq. 3.18, output eq. 3.19).
//!   It is nonlinear and has no closed-form step, so its method is a
//!   [`RkMethod`], which has no `Exact` variant: "Ijspeert with the exact
//!   method" is not a value of the type.
//!
//! The text form, parsed by [`FromStr`] and printed by
//! [`Display`](core::fmt::Display), is `MODEL[:METHOD]`, ASCII
//! case-insensitive:
//!
//! | text | value |
//! |---|---|
//! | `linear`, `linear:exact` | `Linear { method: LinearMethod::Exact }` |
//! | `linear:rk4` | `Linear { method: LinearMethod::Rk4 }` |
//! | `ijspeert`, `ijspeert:rk4` | `Ijspeert { method: RkMethod::Rk4 }` |
//!
//! `Display` always prints the full, lower-case form (`linear:exact`,
//! `linear:rk4`, `ijspeert:rk4`), which parses back to the same value.

//!
//! With `std`, `dynamic::Model::from(spec)` is the model with the thesis's
//! constants; `LinearMethod::model(gains)` and `RkMethod::model(params)`
//! take the constants of their own model only, and `Model::spec()` goes
//! back.
//!
//! ```
//! use shoal_cpg::{LinearMethod, ModelSpec, ModelSpecError, RkMethod};
//!
//! let spec: ModelSpec = "linear".parse()?;
//! assert_eq!(spec, ModelSpec::Linear { method: LinearMethod::Exact });
//! assert_eq!(spec.to_string(), "linear:exact");
//! assert_eq!("IJSPEERT".parse::<ModelSpec>()?, ModelSpec::Ijspeert { method: RkMethod::Rk4 });
//! assert_eq!(
//!     "ijspeert:exact".parse::<ModelSpec>(),
//!     Err(ModelSpecError::MethodUnavailable { model: "ijspeert", method: "exact" })
//! );
//! assert!(matches!("hopf".parse::<ModelSpec>(), Err(ModelSpecError::UnknownModel)));
//! # Ok::<(), ModelSpecError>(())
//! ```

use core::fmt;
use core::str::FromStr;

use crate::linear::Integrator;

/// Integration method of the linear CPG (eqs. 3.5-3.8).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum LinearMethod {
    /// The exact discretization: a closed-form step of the linear
    /// amplitude and offset equations (3.5), (3.6) and of the phase
    /// equation (3.7) with constant inputs over the step (default).
    #[default]
    Exact,
    /// Classical fourth-order Runge-Kutta (a cross-check).
    Rk4,
}

/// Integration method of a CPG without a closed-form step (Ijspeert's,
/// eqs. 3.16-3.19): Runge-Kutta methods only, so it has no `Exact`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum RkMethod {
    /// Classical fourth-order Runge-Kutta (the thesis's comparison, sec. 3.3.1).
    #[default]
    Rk4,
}

/// Which CPG model and which integration method (see the [module
/// docs](self) for the text form).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ModelSpec {
    /// The partially linearized CPG, eqs. (3.5)-(3.8).
    Linear {
        /// Exact discretization or RK4.
        method: LinearMethod,
    },
    /// Ijspeert's CPG, eqs. (3.16)-(3.19).
    Ijspeert {
        /// A Runge-Kutta method (RK4).
        method: RkMethod,
    },
}

impl Default for ModelSpec {
    /// `linear:exact`, the robot's model.
    fn default() -> Self {
        Self::LINEAR
    }
}

/// Why a text is not a [`ModelSpec`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum ModelSpecError {
    /// The model name (before any `:`) is neither `linear` nor `ijspeert`.
    #[error(
        "unknown CPG model (expected linear, linear:exact, linear:rk4, ijspeert or ijspeert:rk4)"
    )]
    UnknownModel,
    /// The method name (after `:`) is not a known method.
    #[error("unknown integration method for the {model} CPG (expected {expected})")]
    UnknownMethod {
        /// The model, `"linear"` or `"ijspeert"`.
        model: &'static str,
        /// The methods the model has, e.g. `"exact or rk4"`.
        expected: &'static str,
    },
    /// A known method that the model does not have (`ijspeert:exact`:
    /// Ijspeert's CPG is nonlinear and has no exact discretization).
    #[error("the {model} CPG has no {method} method (it is nonlinear; use {model}:rk4)")]
    MethodUnavailable {
        /// The model, `"ijspeert"`.
        model: &'static str,
        /// The method asked for, `"exact"`.
        method: &'static str,
    },
}

impl LinearMethod {
    /// `"exact"` or `"rk4"`.
    pub const fn as_str(self) -> &'static str {
        match self {
            Self::Exact => "exact",
            Self::Rk4 => "rk4",
        }
    }
}

impl RkMethod {
    /// `"rk4"`.
    pub const fn as_str(self) -> &'static str {
        match self {
            Self::Rk4 => "rk4",
        }
    }
}

impl From<LinearMethod> for Integrator {
    fn from(m: LinearMethod) -> Self {
        match m {
            LinearMethod::Exact => Integrator::Exact,
            LinearMethod::Rk4 => Integrator::Rk4,
        }
    }
}

impl From<Integrator> for LinearMethod {
    fn from(i: Integrator) -> Self {
        match i {
            Integrator::Exact => LinearMethod::Exact,
            Integrator::Rk4 => LinearMethod::Rk4,
        }
    }
}

impl ModelSpec {
    /// `linear:exact`.
    pub const LINEAR: Self = Self::Linear {
        method: LinearMethod::Exact,
    };
    /// `ijspeert:rk4`.
    pub const IJSPEERT: Self = Self::Ijspeert {
        method: RkMethod::Rk4,
    };

    /// The model's name, `"linear"` or `"ijspeert"`.
    pub const fn model_name(self) -> &'static str {
        match self {
            Self::Linear { .. } => "linear",
            Self::Ijspeert { .. } => "ijspeert",
        }
    }

    /// The method's name, `"exact"` or `"rk4"`.
    pub const fn method_name(self) -> &'static str {
        match self {
            Self::Linear { method } => method.as_str(),
            Self::Ijspeert { method } => method.as_str(),
        }
    }
}

impl fmt::Display for LinearMethod {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl fmt::Display for RkMethod {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl fmt::Display for ModelSpec {
    /// `model:method`, e.g. `linear:exact`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}", self.model_name(), self.method_name())
    }
}

impl FromStr for LinearMethod {
    type Err = ModelSpecError;
    /// `exact` or `rk4` (ASCII case-insensitive).
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        if s.eq_ignore_ascii_case("exact") {
            Ok(Self::Exact)
        } else if s.eq_ignore_ascii_case("rk4") {
            Ok(Self::Rk4)
        } else {
            Err(ModelSpecError::UnknownMethod {
                model: "linear",
                expected: "exact or rk4",
            })
        }
    }
}

impl FromStr for RkMethod {
    type Err = ModelSpecError;
    /// `rk4` (ASCII case-insensitive); `exact` is
    /// [`ModelSpecError::MethodUnavailable`].
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        if s.eq_ignore_ascii_case("rk4") {
            Ok(Self::Rk4)
        } else if s.eq_ignore_ascii_case("exact") {
            Err(ModelSpecError::MethodUnavailable {
                model: "ijspeert",
                method: "exact",
            })
        } else {
            Err(ModelSpecError::UnknownMethod {
                model: "ijspeert",
                expected: "rk4",
            })
        }
    }
}

impl FromStr for ModelSpec {
    type Err = ModelSpecError;
    /// `MODEL[:METHOD]` (module docs).
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let (model, method) = match s.split_once(':') {
            Some((m, k)) => (m, Some(k)),
            None => (s, None),
        };
        if model.eq_ignore_ascii_case("linear") {
            Ok(Self::Linear {
                method: method.map(str::parse).transpose()?.unwrap_or_default(),
            })
        } else if model.eq_ignore_ascii_case("ijspeert") {
            Ok(Self::Ijspeert {
                method: method.map(str::parse).transpose()?.unwrap_or_default(),
            })
        } else {
            Err(ModelSpecError::UnknownModel)
        }
    }
}

#[cfg(feature = "std")]
mod with_std {
    use super::{LinearMethod, ModelSpec, RkMethod};
    use crate::command::Gains;
    use crate::dynamic::Model;
    use crate::ijspeert::IjspeertParams;

    impl From<ModelSpec> for Model {
        /// The model with the thesis's constants: gains following the
        /// frequency (eqs. 3.11-3.13) for the linear CPG, a_r = a_x = 20,
        /// w = 5 for Ijspeert's (sec. 3.3.1).
        fn from(spec: ModelSpec) -> Self {
            match spec {
                ModelSpec::Linear { method } => method.model(Gains::thesis()),
                ModelSpec::Ijspeert { method } => method.model(IjspeertParams::default()),
            }
        }
    }

    impl LinearMethod {
        /// The linear CPG stepped by this method with the given gains
        /// (`Gains::thesis()`: following the frequency, eqs. 3.11-3.13).
        pub fn model(self, gains: Gains<f64>) -> Model {
            Model::Linear {
                integrator: self.into(),
                gains,
            }
        }
    }

    impl RkMethod {
        /// Ijspeert's CPG stepped by this method with the given constants
        /// (`IjspeertParams::default()`: sec. 3.3.1).
        pub fn model(self, params: IjspeertParams<f64>) -> Model {
            match self {
                RkMethod::Rk4 => Model::Ijspeert(params),
            }
        }
    }

    impl Model {
        /// The model and method of this model (its constants aside).
        pub fn spec(&self) -> ModelSpec {
            match *self {
                Model::Linear { integrator, .. } => ModelSpec::Linear {
                    method: LinearMethod::from(integrator),
                },
                Model::Ijspeert(_) => ModelSpec::IJSPEERT,
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_spec_round_trips_and_bad_texts_are_typed_errors() {
        for spec in [
            ModelSpec::LINEAR,
            ModelSpec::Linear {
                method: LinearMethod::Rk4,
            },
            ModelSpec::IJSPEERT,
        ] {
            let mut buf = [0u8; 32];
            let text = {
                use core::fmt::Write;
                struct W<'a>(&'a mut [u8], usize);
                impl Write for W<'_> {
                    fn write_str(&mut self, s: &str) -> fmt::Result {
                        let end = self.1 + s.len();
                        self.0[self.1..end].copy_from_slice(s.as_bytes());
                        self.1 = end;
                        Ok(())
                    }
                }
                let mut w = W(&mut buf, 0);
                write!(w, "{spec}").unwrap();
                let n = w.1;
                core::str::from_utf8(&buf[..n]).unwrap()
            };
            assert_eq!(text.parse::<ModelSpec>(), Ok(spec));
        }
        assert_eq!(
            "Linear:RK4".parse(),
            Ok(ModelSpec::Linear {
                method: LinearMethod::Rk4
            })
        );
        assert_eq!("ijspeert:rk4".parse(), Ok(ModelSpec::IJSPEERT));
        assert_eq!(
            "linear:euler".parse::<ModelSpec>(),
            Err(ModelSpecError::UnknownMethod {
                model: "linear",
                expected: "exact or rk4"
            })
        );
        assert_eq!(
            "ijspeert:".parse::<ModelSpec>(),
            Err(ModelSpecError::UnknownMethod {
                model: "ijspeert",
                expected: "rk4"
            })
        );
        assert_eq!("".parse::<ModelSpec>(), Err(ModelSpecError::UnknownModel));
        assert_eq!(
            " linear".parse::<ModelSpec>(),
            Err(ModelSpecError::UnknownModel)
        );
    }

    #[cfg(feature = "std")]
    #[test]
    fn specs_give_their_models_and_back() {
        use crate::dynamic::Model;
        use crate::{Gains, IjspeertParams, Integrator};
        for spec in [
            ModelSpec::LINEAR,
            ModelSpec::Linear {
                method: LinearMethod::Rk4,
            },
            ModelSpec::IJSPEERT,
        ] {
            assert_eq!(Model::from(spec).spec(), spec);
        }
        assert_eq!(Model::from(ModelSpec::LINEAR), Model::linear());
        assert_eq!(Model::from(ModelSpec::IJSPEERT), Model::ijspeert());
        let g = Gains {
            alpha: Some(3.0),
            beta: None,
            mu: None,
        };
        assert_eq!(
            LinearMethod::Rk4.model(g),
            Model::Linear {
                integrator: Integrator::Rk4,
                gains: g
            }
        );
        let p = IjspeertParams {
            a_r: 1.0,
            a_x: 2.0,
            w: 3.0,
        };
        assert_eq!(RkMethod::Rk4.model(p), Model::Ijspeert(p));
    }
}
