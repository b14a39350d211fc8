//! The stage game of chapter 6: the N-player snowdrift game of obstacle
//! removal (section 6.2.1, eqs. 6.1-6.3).
//!
//! `no_std`, heap-free. Float math goes through `num_traits::Float`
//! (std, or libm without std).

use num_traits::Float;

use crate::GamesError;

/// The steepness beta = 10 chosen in section 6.3.2 from the fit of Table 6.1.
pub const THESIS_BETA: f64 = 10.0;

/// A fish is "bold" if its personality exceeds this value (section 6.2.1).
pub const BOLD_ABOVE: f64 = 0.7;

/// A fish is "shy" if its personality is below this value (section 6.2.1).
pub const SHY_BELOW: f64 = 0.3;

/// Probability of success f(n_C, T) of eq. (6.2):
/// `1 / (1 + exp(-beta (n_C - T)))`.
///
/// `beta = +inf` is the thesis's step-like limit: success exactly when
/// `n_C >= T` (section 6.2.1). `beta = 0` gives the constant 0.5. The result
/// is never NaN for finite `n_c`, `threshold` and `beta >= 0` (an overflowing
/// exponential gives exactly 0).
#[inline]
pub fn success_probability(n_c: f64, threshold: f64, beta: f64) -> f64 {
    if beta == f64::INFINITY {
        return if n_c >= threshold { 1.0 } else { 0.0 };
    }
    1.0 / (1.0 + Float::exp(-beta * (n_c - threshold)))
}

/// Checks that `threshold` is in (0, N] and finite (section 6.2.1).
pub fn check_threshold(threshold: f64, n: usize) -> Result<(), GamesError> {
    if threshold.is_finite() && threshold > 0.0 && threshold <= n as f64 {
        Ok(())
    } else {
        Err(GamesError::InvalidThreshold { threshold, n })
    }
}

/// Checks the group size N >= 2 (section 6.2.1).
pub fn check_group_size(n: usize) -> Result<(), GamesError> {
    if n >= 2 {
        Ok(())
    } else {
        Err(GamesError::TooFewFish(n))
    }
}

/// Checks the steepness: beta >= 0, not NaN (+inf is the step limit).
/// The error carries the value and the rule it breaks.
pub fn check_beta(beta: f64) -> Result<(), GamesError> {
    if beta >= 0.0 {
        Ok(())
    } else if beta.is_nan() {
        Err(GamesError::OutOfRange {
            name: "beta",
            value: beta,
            rule: "must be a number >= 0",
        })
    } else {
        Err(GamesError::OutOfRange {
            name: "beta",
            value: beta,
            rule: "must be >= 0",
        })
    }
}

/// One obstacle-removal stage game (section 6.2.1): N fish, threshold T,
/// steepness beta of eq. (6.2) and maximal cost c per C-player (eq. 6.1).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ObstacleTask {
    n: usize,
    threshold: f64,
    beta: f64,
    cost: f64,
}

impl ObstacleTask {
    /// A task with N fish, threshold T in (0, N], steepness beta >= 0 and
    /// maximal cost c = 1 (the thesis leaves c out of the analysis, §6.2.2).
    pub fn new(n: usize, threshold: f64, beta: f64) -> Result<Self, GamesError> {
        Self::with_cost(n, threshold, beta, 1.0)
    }

    /// As [`ObstacleTask::new`] with an explicit maximal cost c > 0 (eq. 6.1).
    pub fn with_cost(n: usize, threshold: f64, beta: f64, cost: f64) -> Result<Self, GamesError> {
        check_group_size(n)?;
        check_threshold(threshold, n)?;
        check_beta(beta)?;
        if !(cost.is_finite() && cost > 0.0) {
            return Err(GamesError::InvalidParameter {
                name: "cost",
                reason: "must be finite and > 0",
            });
        }
        Ok(Self {
            n,
            threshold,
            beta,
            cost,
        })
    }

    /// Group size N.
    pub fn n(&self) -> usize {
        self.n
    }

    /// Threshold T (the difficulty of the task).
    pub fn threshold(&self) -> f64 {
        self.threshold
    }

    /// Steepness beta of eq. (6.2).
    pub fn beta(&self) -> f64 {
        self.beta
    }

    /// Maximal cost c of one C-player.
    pub fn cost(&self) -> f64 {
        self.cost
    }

    /// Total cost g(T) = cT required to remove the obstacle (eq. 6.1).
    pub fn total_cost(&self) -> f64 {
        self.cost * self.threshold
    }

    /// f(n_C, T) of eq. (6.2) for this task.
    pub fn success_probability(&self, n_c: usize) -> f64 {
        success_probability(n_c as f64, self.threshold, self.beta)
    }

    /// The cost each C-player pays (eq. 6.3): c when n_C < T, cT/n_C else.
    pub fn cooperator_cost(&self, n_c: usize) -> f64 {
        if (n_c as f64) < self.threshold {
            self.cost
        } else {
            self.cost * self.threshold / n_c as f64
        }
    }

    /// Payoff P_C of a C-player (initiator or follower), eq. (6.3).
    pub fn payoff_cooperator(&self, n_c: usize) -> f64 {
        self.success_probability(n_c) - self.cooperator_cost(n_c)
    }

    /// Payoff P_D = f(n_C, T) of a D-player (free-rider), eq. (6.3).
    pub fn payoff_defector(&self, n_c: usize) -> f64 {
        self.success_probability(n_c)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn logistic_matches_eq_6_2() {
        // N = 5, T = 2.5 as in Fig. 6.3.
        assert!((success_probability(2.5, 2.5, 10.0) - 0.5).abs() < 1e-15);
        assert_eq!(success_probability(3.0, 2.5, 0.0), 0.5);
        let f = success_probability(3.0, 2.5, 10.0);
        assert!((f - 1.0 / (1.0 + (-5.0f64).exp())).abs() < 1e-15);
        assert_eq!(success_probability(1.0, 1e308, 10.0), 0.0);
        assert_eq!(success_probability(3.0, 2.5, f64::INFINITY), 1.0);
        assert_eq!(success_probability(2.0, 2.5, f64::INFINITY), 0.0);
    }

    #[test]
    fn payoffs_of_eq_6_3() {
        let t = ObstacleTask::with_cost(5, 2.5, 10.0, 0.2).unwrap();
        assert!((t.total_cost() - 0.5).abs() < 1e-15);
        // n_C < T: each C-player pays c.
        assert!((t.payoff_cooperator(2) - (t.success_probability(2) - 0.2)).abs() < 1e-15);
        // n_C >= T: the total cost cT is shared.
        assert!((t.payoff_cooperator(4) - (t.success_probability(4) - 0.5 / 4.0)).abs() < 1e-15);
        assert_eq!(t.payoff_defector(4), t.success_probability(4));
        assert!(t.payoff_defector(4) > t.payoff_cooperator(4));
    }

    #[test]
    fn invalid_inputs_are_typed_errors() {
        assert_eq!(
            ObstacleTask::new(1, 0.5, 10.0),
            Err(GamesError::TooFewFish(1))
        );
        assert!(matches!(
            ObstacleTask::new(5, 0.0, 10.0),
            Err(GamesError::InvalidThreshold { .. })
        ));
        assert!(ObstacleTask::new(5, 5.5, 10.0).is_err());
        assert!(ObstacleTask::new(5, f64::NAN, 10.0).is_err());
        assert!(ObstacleTask::new(5, 5.0, f64::NAN).is_err());
        assert!(ObstacleTask::new(5, 5.0, -1.0).is_err());
        assert!(ObstacleTask::with_cost(5, 5.0, 1.0, f64::INFINITY).is_err());
        assert!(ObstacleTask::new(5, 5.0, f64::INFINITY).is_ok());
    }
}
