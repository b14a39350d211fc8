//! Reactive strategies s = (u, p, q) of the repeated game (section 5.2.1)
//! and the exact m-round stage-game payoff matrix (eq. 5.7).
//!
//! A reactive strategy cooperates in the first round with probability `u`
//! and later with probability `p` (`q`) if the opponent cooperated (defected)
//! in the previous round. Two reactive players form a four-state Markov chain
//! over the joint actions (CC, CD, DC, DD); the stage payoff is the exact
//! expectation over the m rounds of that chain (no sampling). Because only the
//! (C, C) payoff `b - k c` depends on `k`, the stage matrix is affine in `k`:
//! `A(k) = A0 - k c N_cc`, where `N_cc[i][j]` is the expected number of
//! mutual-cooperation rounds of strategy `i` against `j` (used by the k update
//! of eq. 5.17).

use alloc::string::{String, ToString};
use alloc::vec::Vec;

use crate::GamesError;
use crate::bimatrix::Matrix;

/// A reactive strategy (u, p, q) of section 5.2.1.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reactive {
    /// Probability to cooperate in the first round.
    pub u: f64,
    /// Probability to cooperate after the opponent cooperated.
    pub p: f64,
    /// Probability to cooperate after the opponent defected.
    pub q: f64,
}

/// ALLC s_C = (1, 1, 1): always cooperate.
pub const ALLC: Reactive = Reactive {
    u: 1.0,
    p: 1.0,
    q: 1.0,
};
/// TFT s_T = (1, 1, 0): tit-for-tat.
pub const TFT: Reactive = Reactive {
    u: 1.0,
    p: 1.0,
    q: 0.0,
};
/// STFT s_ST = (0, 1, 0): suspicious tit-for-tat.
pub const STFT: Reactive = Reactive {
    u: 0.0,
    p: 1.0,
    q: 0.0,
};
/// ALLD (0, 0, 0): always defect (not used by the thesis; for experiments).
pub const ALLD: Reactive = Reactive {
    u: 0.0,
    p: 0.0,
    q: 0.0,
};

impl Reactive {
    /// A reactive strategy; `u`, `p`, `q` must lie in [0, 1].
    pub fn new(u: f64, p: f64, q: f64) -> Result<Self, GamesError> {
        for (name, v) in [("u", u), ("p", p), ("q", q)] {
            if !v.is_finite() {
                return Err(GamesError::NonFinite("reactive strategy probability"));
            }
            if !(0.0..=1.0).contains(&v) {
                return Err(GamesError::BadProbability { name, value: v });
            }
        }
        Ok(Reactive { u, p, q })
    }

    /// The named strategies ALLC, TFT, STFT, ALLD (case-insensitive).
    pub fn named(name: &str) -> Option<Reactive> {
        match name.trim().to_ascii_uppercase().as_str() {
            "ALLC" => Some(ALLC),
            "TFT" => Some(TFT),
            "STFT" => Some(STFT),
            "ALLD" => Some(ALLD),
            _ => None,
        }
    }

    /// The thesis's name of the strategy, or `(u,p,q)`.
    pub fn label(&self) -> String {
        for (n, s) in [("ALLC", ALLC), ("TFT", TFT), ("STFT", STFT), ("ALLD", ALLD)] {
            if *self == s {
                return n.to_string();
            }
        }
        alloc::format!("({},{},{})", self.u, self.p, self.q)
    }

    /// Whether the strategy is deterministic (u, p, q in {0, 1}).
    pub fn is_deterministic(&self) -> bool {
        [self.u, self.p, self.q]
            .iter()
            .all(|&v| v == 0.0 || v == 1.0)
    }
}

/// Parses a list of strategies: names separated by commas
/// (`ALLC,TFT,STFT`), or strategies separated by `:` where each is a name or
/// `u,p,q` (`1,1,1:0.5,0.9,0.2`, `ALLC:0.5,0.9,0.2`).
pub fn parse_strategies(spec: &str) -> Result<Vec<Reactive>, GamesError> {
    let bad = |m: &str| GamesError::BadStrategy(alloc::format!("{m} in {spec:?}"));
    let parse_one = |tok: &str| -> Result<Reactive, GamesError> {
        if let Some(s) = Reactive::named(tok) {
            return Ok(s);
        }
        let parts: Vec<&str> = tok.split(',').map(str::trim).collect();
        if parts.len() != 3 {
            return Err(bad("a strategy is a name or u,p,q"));
        }
        let mut v = [0.0; 3];
        for (slot, p) in v.iter_mut().zip(&parts) {
            *slot = p.parse::<f64>().map_err(|_| bad("not a number"))?;
        }
        Reactive::new(v[0], v[1], v[2])
    };
    let spec_t = spec.trim();
    if spec_t.is_empty() {
        return Err(bad("empty strategy list"));
    }
    let out: Result<Vec<Reactive>, GamesError> = if spec_t.contains(':') {
        spec_t.split(':').map(parse_one).collect()
    } else if spec_t.split(',').all(|t| Reactive::named(t).is_some()) {
        spec_t.split(',').map(parse_one).collect()
    } else {
        parse_one(spec_t).map(|s| alloc::vec![s])
    };
    out
}

/// Exact expectations of one m-round pairing of two reactive strategies.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairingExpectation {
    /// Expected number of rounds with joint actions (C, C), (C, D), (D, C),
    /// (D, D), first letter the first player's action.
    pub rounds: [f64; 4],
}

impl PairingExpectation {
    /// Expected rounds of mutual cooperation (the n_cc of one game, eq. 5.17).
    pub fn n_cc(&self) -> f64 {
        self.rounds[0]
    }

    /// Expected stage payoff of the first player with base game (5.1).
    pub fn payoff_first(&self, b: f64, c: f64, k: f64) -> f64 {
        let [cc, cd, dc, _dd] = self.rounds;
        cc * (b - k * c) + cd * (b - c) + dc * b
    }
}

/// Largest number of rounds `m` of a stage game (section 5.2.1) that
/// [`StageGame::new`] accepts: the exact expectation of [`pairing`] costs
/// O(m) per pair of strategies, and the thesis uses m = 5.
pub const MAX_ROUNDS: u32 = 1_000_000;

/// Runs the four-state Markov chain of two reactive players over `m` rounds
/// and returns the expected number of rounds of each joint action.
pub fn pairing(s1: &Reactive, s2: &Reactive, m: u32) -> PairingExpectation {
    // Distribution over (CC, CD, DC, DD) of the current round.
    let mut d = [
        s1.u * s2.u,
        s1.u * (1.0 - s2.u),
        (1.0 - s1.u) * s2.u,
        (1.0 - s1.u) * (1.0 - s2.u),
    ];
    let mut acc = [0.0; 4];
    for round in 0..m {
        for (a, x) in acc.iter_mut().zip(&d) {
            *a += x;
        }
        if round + 1 == m {
            break;
        }
        // Player 1 reacts to player 2's last action and vice versa.
        let mut next = [0.0; 4];
        for (state, &prob) in d.iter().enumerate() {
            if prob == 0.0 {
                continue;
            }
            let p1_coop_last = state < 2;
            let p2_coop_last = state % 2 == 0;
            let c1 = if p2_coop_last { s1.p } else { s1.q };
            let c2 = if p1_coop_last { s2.p } else { s2.q };
            next[0] += prob * c1 * c2;
            next[1] += prob * c1 * (1.0 - c2);
            next[2] += prob * (1.0 - c1) * c2;
            next[3] += prob * (1.0 - c1) * (1.0 - c2);
        }
        d = next;
    }
    PairingExpectation { rounds: acc }
}

/// The stage game of section 5.2.1: `m` rounds of the base game (5.1) with
/// benefit `b` and cost `c` between reactive strategies; the stage payoff
/// matrix is `A(k) = A0 - k c N_cc` (eq. 5.7 for ALLC, TFT, STFT with
/// b = 1.5, c = 1, m = 5).
#[derive(Debug, Clone, PartialEq)]
pub struct StageGame {
    strategies: Vec<Reactive>,
    b: f64,
    c: f64,
    m: u32,
    base: Matrix,
    ncc: Matrix,
}

impl StageGame {
    /// Builds the stage game; needs `b > c > 0`, `1 <= m <= MAX_ROUNDS` and
    /// at least one strategy.
    pub fn new(strategies: &[Reactive], b: f64, c: f64, m: u32) -> Result<Self, GamesError> {
        // b > c > 0 (k is checked by `matrix`, at the k asked for).
        if !(b.is_finite() && c.is_finite()) {
            return Err(GamesError::NonFinite("stage game parameter b or c"));
        }
        if !(b > c && c > 0.0) {
            return Err(GamesError::BadBenefitCost { b, c });
        }
        crate::limits::check_payoff("b", b)?;
        crate::limits::check_payoff("c", c)?;
        if m == 0 {
            return Err(GamesError::InvalidParameter {
                name: "m",
                reason: "a stage game needs at least one round (m >= 1)",
            });
        }
        if m > MAX_ROUNDS {
            return Err(GamesError::InvalidParameter {
                name: "m",
                reason: "at most 10^6 rounds per stage game (the exact expectation costs O(m))",
            });
        }
        if strategies.is_empty() {
            return Err(GamesError::BadStrategy("empty strategy list".to_string()));
        }
        for s in strategies {
            Reactive::new(s.u, s.p, s.q)?;
        }
        let n = strategies.len();
        let mut base = Vec::with_capacity(n * n);
        let mut ncc = Vec::with_capacity(n * n);
        for s1 in strategies {
            for s2 in strategies {
                let e = pairing(s1, s2, m);
                base.push(e.payoff_first(b, c, 0.0));
                ncc.push(e.n_cc());
            }
        }
        Ok(StageGame {
            strategies: strategies.to_vec(),
            b,
            c,
            m,
            base: Matrix::from_row_major(n, n, base)?,
            ncc: Matrix::from_row_major(n, n, ncc)?,
        })
    }

    /// The thesis's stage game G-bar: ALLC, TFT, STFT with b = 1.5, c = 1,
    /// m = 5 (eq. 5.7).
    pub fn thesis() -> Self {
        Self::new(&[ALLC, TFT, STFT], 1.5, 1.0, 5)
            .unwrap_or_else(|_| unreachable!("the thesis parameters are valid"))
    }

    /// The strategies (row/column order of the matrices).
    pub fn strategies(&self) -> &[Reactive] {
        &self.strategies
    }

    /// Benefit b.
    pub fn b(&self) -> f64 {
        self.b
    }

    /// Cost c.
    pub fn c(&self) -> f64 {
        self.c
    }

    /// Rounds per stage game m.
    pub fn m(&self) -> u32 {
        self.m
    }

    /// The k-independent part A0 of the stage matrix.
    pub fn base(&self) -> &Matrix {
        &self.base
    }

    /// Expected mutual-cooperation rounds N_cc\[i\]\[j\] per pairing.
    pub fn ncc(&self) -> &Matrix {
        &self.ncc
    }

    /// The stage payoff matrix A(k) = A0 - k c N_cc (eq. 5.7); `k > 0`.
    pub fn matrix(&self, k: f64) -> Result<Matrix, GamesError> {
        if !(k.is_finite() && k > 0.0) {
            return Err(GamesError::OutOfRange {
                name: "k",
                value: k,
                rule: "the cooperation coefficient must be finite and > 0",
            });
        }
        let n = self.strategies.len();
        let data = self
            .base
            .data()
            .iter()
            .zip(self.ncc.data())
            .map(|(a0, ncc)| a0 - k * self.c * ncc)
            .collect();
        Matrix::from_row_major(n, n, data)
    }
}
