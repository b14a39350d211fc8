//! Table 5.1 by a sweep of the cooperation coefficient k: the rest points of
//! (5.8) for the stage matrix A(k) and their classification, with the
//! bifurcation values of k located by bisection on the change of the
//! qualitative picture (the list of (kind, face, class, Nash) of all rest
//! sets).

use alloc::vec::Vec;

use super::rest::{RestClass, RestKind, RestSet, rest_points};
use crate::GamesError;
use crate::reactive::StageGame;

/// One row of the table: an open interval of k, or a bifurcation value.
#[derive(Debug, Clone, PartialEq)]
pub struct TableRow {
    /// Lower end of the interval (equal to `k_hi` for a bifurcation value).
    pub k_lo: f64,
    /// Upper end of the interval.
    pub k_hi: f64,
    /// Whether the row is a single bifurcation value.
    pub at_bifurcation: bool,
    /// The k at which the rest sets below were computed.
    pub k: f64,
    /// All rest sets at `k`.
    pub rest_sets: Vec<RestSet>,
}

/// The swept table.
#[derive(Debug, Clone, PartialEq)]
pub struct BifurcationTable {
    /// The bifurcation values of k found, snapped to a fraction p/q with
    /// q <= 64 when within 1e-6 (the classification uses a tolerance of
    /// 1e-9 times the largest payoff, which moves a degenerate bifurcation
    /// by up to ~1e-8).
    pub bifurcations: Vec<f64>,
    /// The bisection results before snapping.
    pub bifurcations_raw: Vec<f64>,
    /// Rows: intervals and bifurcation values in increasing k.
    pub rows: Vec<TableRow>,
}

type Signature = Vec<(RestKind, Vec<usize>, RestClass, bool, bool)>;

fn signature(sets: &[RestSet]) -> Signature {
    let mut s: Signature = sets
        .iter()
        .map(|r| {
            (
                r.kind,
                r.support.clone(),
                r.class,
                r.nash,
                r.parent.is_some(),
            )
        })
        .collect();
    s.sort();
    s
}

fn snap(k: f64) -> f64 {
    for q in 1..=64u32 {
        let p = (k * q as f64).round();
        let f = p / q as f64;
        if (f - k).abs() < 1e-6 {
            return f;
        }
    }
    k
}

/// Sweeps `k` over `(k_min, k_max)` on `grid` points, locates every change of
/// the qualitative picture by bisection (60 halvings) and returns the rows of
/// Table 5.1 for the stage game.
pub fn bifurcation_table(
    game: &StageGame,
    k_min: f64,
    k_max: f64,
    grid: usize,
) -> Result<BifurcationTable, GamesError> {
    if !(k_min.is_finite() && k_max.is_finite()) {
        return Err(GamesError::NonFinite("k range"));
    }
    if !(k_min > 0.0 && k_max > k_min && (2..=100_000).contains(&grid)) {
        return Err(GamesError::InvalidParameter {
            name: "k sweep",
            reason: "need 0 < k_min < k_max and 2 <= grid <= 100000",
        });
    }
    let eval = |k: f64| -> Result<Vec<RestSet>, GamesError> { rest_points(&game.matrix(k)?) };
    // An irrational offset keeps the grid off the special values of k.
    let ks: Vec<f64> = (0..grid)
        .map(|i| k_min + (k_max - k_min) * (i as f64 + core::f64::consts::FRAC_1_PI) / grid as f64)
        .collect();
    let mut sigs = Vec::with_capacity(grid);
    for &k in &ks {
        sigs.push(signature(&eval(k)?));
    }
    let mut bif = Vec::new();
    let mut raw = Vec::new();
    for i in 0..grid - 1 {
        if sigs[i] != sigs[i + 1] {
            let (mut lo, mut hi) = (ks[i], ks[i + 1]);
            for _ in 0..60 {
                let mid = 0.5 * (lo + hi);
                if signature(&eval(mid)?) == sigs[i] {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            raw.push(0.5 * (lo + hi));
            bif.push(snap(0.5 * (lo + hi)));
        }
    }
    let mut rows = Vec::new();
    let mut edges = Vec::with_capacity(bif.len() + 2);
    edges.push(k_min);
    edges.extend(bif.iter().copied());
    edges.push(k_max);
    for w in 0..edges.len() - 1 {
        let (lo, hi) = (edges[w], edges[w + 1]);
        let k = 0.5 * (lo + hi);
        rows.push(TableRow {
            k_lo: lo,
            k_hi: hi,
            at_bifurcation: false,
            k,
            rest_sets: eval(k)?,
        });
        if w + 1 < edges.len() - 1 {
            rows.push(TableRow {
                k_lo: hi,
                k_hi: hi,
                at_bifurcation: true,
                k: hi,
                rest_sets: eval(hi)?,
            });
        }
    }
    Ok(BifurcationTable {
        bifurcations: bif,
        bifurcations_raw: raw,
        rows,
    })
}
