//! Size limits of the allocating layer. A request above a limit is a
//! [`FormationError::TooLarge`] instead of an allocation failure, which
//! would abort the process (Rust's `Vec` does not report it as an error).
//!
//! The limits are far above the sizes of chapter 4 (tens of fish) and of
//! the benchmark (10^6 oscillators), and low enough that what they admit
//! fits a 24 GiB machine.

use crate::error::{FormationError, Result};

/// Largest number of vertices of a graph or fish of a formation: 2^26 =
/// 67 108 864. One phase vector is then 512 MiB and an RK4 integrator
/// holds about ten vectors of that length.
pub const MAX_VERTICES: usize = 1 << 26;

/// Largest number of directed edges of a graph (CSR offsets are `u32`).
pub const MAX_EDGES: usize = u32::MAX as usize;

/// Largest number of values a recorded output may hold (trajectory samples
/// times oscillators, and the like): 2^28 values = 2 GiB of `f64`.
pub const MAX_RECORDED: usize = 1 << 28;

/// Largest number of Monte Carlo runs in one call.
pub const MAX_RUNS: usize = 1 << 24;

/// Largest number of integration steps of one run.
pub const MAX_STEPS: f64 = 1e12;

/// `steps` integration steps for the run length `name`, or a
/// [`FormationError::Parameter`] above [`MAX_STEPS`].
pub(crate) fn check_steps(name: &'static str, steps: f64) -> Result<()> {
    if steps > MAX_STEPS {
        return Err(FormationError::Parameter {
            name,
            reason: "more than 1e12 steps",
        });
    }
    Ok(())
}

/// `n` vertices, or [`FormationError::TooLarge`] above [`MAX_VERTICES`].
pub fn check_vertices(n: usize) -> Result<()> {
    if n > MAX_VERTICES {
        return Err(FormationError::TooLarge {
            what: "number of fish / graph vertices",
            n,
            limit: MAX_VERTICES,
        });
    }
    Ok(())
}

/// A recorded output of `rows` rows of `width` values each, or
/// [`FormationError::TooLarge`] above [`MAX_RECORDED`] values. `rows` is
/// an `f64` so that it can be computed from a duration without overflow.
pub(crate) fn check_recorded(what: &'static str, rows: f64, width: usize) -> Result<()> {
    let values = rows * width as f64;
    if values.is_nan() || values > MAX_RECORDED as f64 {
        return Err(FormationError::TooLarge {
            what,
            // Saturating: a count too large for usize reports usize::MAX.
            n: if values < usize::MAX as f64 {
                values as usize
            } else {
                usize::MAX
            },
            limit: MAX_RECORDED,
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn limits_report_the_size_and_the_limit() {
        assert!(check_vertices(MAX_VERTICES).is_ok());
        assert_eq!(
            check_vertices(MAX_VERTICES + 1),
            Err(FormationError::TooLarge {
                what: "number of fish / graph vertices",
                n: MAX_VERTICES + 1,
                limit: MAX_VERTICES
            })
        );
        assert!(check_recorded("x", 1024.0, 1 << 18).is_ok());
        assert!(check_recorded("x", 1025.0, 1 << 18).is_err());
        match check_recorded("x", 1e300, 10) {
            Err(FormationError::TooLarge { n, .. }) => assert_eq!(n, usize::MAX),
            other => panic!("{other:?}"),
        }
        assert!(check_recorded("x", f64::NAN, 1).is_err());
    }
}
