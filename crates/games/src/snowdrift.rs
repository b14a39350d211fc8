//! The modified snowdrift game G of section 5.1 (eq. 5.1), its closed-form
//! Nash equilibria (eqs. 5.2-5.4) and social welfare (eqs. 5.5-5.6, Fig. 5.1).
//!
//! The closed forms here are *tests* of the general solver in
//! [`crate::nash`], not its implementation.

use crate::GamesError;
use crate::bimatrix::Matrix;

/// The modified snowdrift game of eq. (5.1): benefit `b`, cost `c`,
/// cooperation coefficient `k`, with `b > c > 0` and `k > 0`.
///
/// Payoffs of the row player (strategies C = shoot, D = wait):
/// `M = [[b - k c, b - c], [b, 0]]`. The standard snowdrift game is `k = 1/2`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Snowdrift {
    b: f64,
    c: f64,
    k: f64,
}

impl Snowdrift {
    /// Validates `b > c > 0`, `k > 0` (all finite, at most
    /// [`crate::limits::MAX_PAYOFF`]).
    pub fn new(b: f64, c: f64, k: f64) -> Result<Self, GamesError> {
        if !(b.is_finite() && c.is_finite() && k.is_finite()) {
            return Err(GamesError::NonFinite("snowdrift parameter b, c or k"));
        }
        if !(b > c && c > 0.0 && k > 0.0) {
            return Err(GamesError::BadSnowdrift { b, c, k });
        }
        crate::limits::check_payoff("b", b)?;
        crate::limits::check_payoff("c", c)?;
        crate::limits::check_payoff("k", k)?;
        Ok(Snowdrift { b, c, k })
    }

    /// Benefit b.
    pub fn b(&self) -> f64 {
        self.b
    }

    /// Cost c.
    pub fn c(&self) -> f64 {
        self.c
    }

    /// Cooperation coefficient k.
    pub fn k(&self) -> f64 {
        self.k
    }

    /// The payoff matrix M of eq. (5.1) as an array.
    pub fn payoffs(&self) -> [[f64; 2]; 2] {
        [[self.b - self.k * self.c, self.b - self.c], [self.b, 0.0]]
    }

    /// The payoff matrix M of eq. (5.1).
    pub fn matrix(&self) -> Matrix {
        let p = self.payoffs();
        // The entries are finite by construction.
        Matrix::from_rows(&p).unwrap_or_else(|_| unreachable!("finite 2x2"))
    }

    /// Expected payoff u_1 of player 1 when players cooperate with
    /// probabilities `w1`, `w2` (section 5.1.2).
    pub fn payoff(&self, w1: f64, w2: f64) -> f64 {
        let m = self.payoffs();
        w1 * (w2 * m[0][0] + (1.0 - w2) * m[0][1]) + (1.0 - w1) * (w2 * m[1][0])
    }

    /// Social welfare S(w1, w2) = u_1 + u_2, eq. (5.5):
    /// `2 w1 w2 (c - b - k c) + (w1 + w2)(2b - c)`.
    pub fn welfare(&self, w1: f64, w2: f64) -> f64 {
        2.0 * w1 * w2 * (self.c - self.b - self.k * self.c) + (w1 + w2) * (2.0 * self.b - self.c)
    }

    /// The three Nash equilibria of eqs. (5.2)-(5.4) as cooperation
    /// probabilities `(w1, w2)`: NE1 = (1, 0), NE2 = (0, 1) and the mixed
    /// NE3 with `w = (b - c) / (b - (1 - k) c)`.
    pub fn nash_closed_form(&self) -> [(f64, f64); 3] {
        let w = (self.b - self.c) / (self.b - (1.0 - self.k) * self.c);
        [(1.0, 0.0), (0.0, 1.0), (w, w)]
    }

    /// The social welfare of eq. (5.6) for NE1/NE2, NE3 and (C, C):
    /// `[2b - c, 2b(b - c) / (c k + b - c), 2b - 2 c k]` (Fig. 5.1).
    pub fn welfare_closed_form(&self) -> [f64; 3] {
        let (b, c, k) = (self.b, self.c, self.k);
        [
            2.0 * b - c,
            2.0 * b * (b - c) / (c * k + b - c),
            2.0 * b - 2.0 * c * k,
        ]
    }
}
