//! Correlated equilibria of bimatrix games as linear programs solved with
//! clarabel (used to compare with the Nash welfare of section 5.1.2).
//!
//! A correlated equilibrium is a distribution `p` over pure profiles
//! `(i, j)` such that no player gains by deviating from a recommendation:
//! for all `i != i'`: `sum_j p_ij (A_ij - A_i'j) >= 0`, and for all
//! `j != j'`: `sum_i p_ij (B_ij - B_ij') >= 0`, with `p >= 0`, `sum p = 1`
//! (Aumann 1974). These constraints define the CE polytope;
//! [`max_welfare`] maximises `sum p_ij (A_ij + B_ij)` over it and
//! [`is_correlated_equilibrium`] checks membership of a given `p`.

use alloc::vec::Vec;

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus, ZeroConeT,
};

use crate::GamesError;
use crate::bimatrix::Bimatrix;

/// A correlated equilibrium: `p[i][j]` is the probability of profile (i, j).
#[derive(Debug, Clone, PartialEq)]
pub struct CorrelatedEquilibrium {
    /// The joint distribution (rows: row player's strategies).
    pub p: Vec<Vec<f64>>,
    /// Expected payoffs (row, column).
    pub payoffs: (f64, f64),
    /// Social welfare (sum of the payoffs).
    pub welfare: f64,
}

/// The incentive constraints as rows `g . p >= 0` (p flattened row-major).
fn incentive_rows(game: &Bimatrix) -> Vec<Vec<f64>> {
    let (m, n) = (game.rows(), game.cols());
    let (a, b) = (game.a(), game.b());
    let mut rows = Vec::new();
    for i in 0..m {
        for i2 in (0..m).filter(|&x| x != i) {
            let mut g = alloc::vec![0.0; m * n];
            for j in 0..n {
                g[i * n + j] = a.get(i, j) - a.get(i2, j);
            }
            rows.push(g);
        }
    }
    for j in 0..n {
        for j2 in (0..n).filter(|&x| x != j) {
            let mut g = alloc::vec![0.0; m * n];
            for i in 0..m {
                g[i * n + j] = b.get(i, j) - b.get(i, j2);
            }
            rows.push(g);
        }
    }
    rows
}

/// Whether the joint distribution `p` (m x n) is a correlated equilibrium
/// to tolerance `tol` (the feasibility check of the CE polytope).
pub fn is_correlated_equilibrium(
    game: &Bimatrix,
    p: &[Vec<f64>],
    tol: f64,
) -> Result<bool, GamesError> {
    let (m, n) = (game.rows(), game.cols());
    if p.len() != m || p.iter().any(|r| r.len() != n) {
        return Err(GamesError::BadMatrixShape {
            rows: p.len(),
            cols: p.first().map_or(0, Vec::len),
            reason: "the distribution must have the game's shape",
        });
    }
    let flat: Vec<f64> = p.iter().flatten().copied().collect();
    if flat.iter().any(|v| !v.is_finite()) {
        return Err(GamesError::NonFinite("joint distribution"));
    }
    if flat.iter().any(|&v| v < -tol) || (flat.iter().sum::<f64>() - 1.0).abs() > tol {
        return Ok(false);
    }
    Ok(incentive_rows(game)
        .iter()
        .all(|g| g.iter().zip(&flat).map(|(x, y)| x * y).sum::<f64>() >= -tol))
}

fn dense_to_csc(rows: &[Vec<f64>], ncols: usize) -> CscMatrix<f64> {
    let mut colptr = Vec::with_capacity(ncols + 1);
    let mut rowval = Vec::new();
    let mut nzval = Vec::new();
    colptr.push(0);
    for c in 0..ncols {
        for (r, row) in rows.iter().enumerate() {
            if row[c] != 0.0 {
                rowval.push(r);
                nzval.push(row[c]);
            }
        }
        colptr.push(rowval.len());
    }
    CscMatrix::new(rows.len(), ncols, colptr, rowval, nzval)
}

/// Optimises the linear objective `sign * sum p_ij w_ij` (minimised) over
/// the CE polytope; returns the optimal distribution.
fn solve_lp(game: &Bimatrix, weights: &[f64]) -> Result<Vec<f64>, GamesError> {
    let (m, n) = (game.rows(), game.cols());
    let nv = m * n;
    // Constraints A x + s = b: first the equality sum p = 1 (zero cone),
    // then -g . p <= 0 (incentives) and -p <= 0.
    let mut rows: Vec<Vec<f64>> = Vec::new();
    let mut rhs: Vec<f64> = Vec::new();
    rows.push(alloc::vec![1.0; nv]);
    rhs.push(1.0);
    let inc = incentive_rows(game);
    let n_inc = inc.len();
    for g in inc {
        rows.push(g.iter().map(|v| -v).collect());
        rhs.push(0.0);
    }
    for v in 0..nv {
        let mut r = alloc::vec![0.0; nv];
        r[v] = -1.0;
        rows.push(r);
        rhs.push(0.0);
    }
    let a = dense_to_csc(&rows, nv);
    let p = CscMatrix::<f64>::zeros((nv, nv));
    let cones = [ZeroConeT(1), NonnegativeConeT(n_inc + nv)];
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .tol_gap_abs(1e-10)
        .tol_gap_rel(1e-10)
        .tol_feas(1e-10)
        .build()
        .map_err(|e| GamesError::Solver(alloc::format!("{e}")))?;
    let mut solver = DefaultSolver::new(&p, weights, &a, &rhs, &cones, settings)
        .map_err(|e| GamesError::Solver(alloc::format!("{e:?}")))?;
    solver.solve();
    match solver.solution.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => {
            let mut x = solver.solution.x.clone();
            for v in x.iter_mut() {
                if *v < 0.0 {
                    *v = 0.0;
                }
            }
            let s: f64 = x.iter().sum();
            for v in x.iter_mut() {
                *v /= s;
            }
            Ok(x)
        }
        other => Err(GamesError::Solver(alloc::format!(
            "clarabel status {other:?}"
        ))),
    }
}

fn to_ce(game: &Bimatrix, x: &[f64]) -> CorrelatedEquilibrium {
    let (m, n) = (game.rows(), game.cols());
    let p: Vec<Vec<f64>> = (0..m).map(|i| x[i * n..(i + 1) * n].to_vec()).collect();
    let (mut u, mut v) = (0.0, 0.0);
    for (i, row) in p.iter().enumerate() {
        for (j, &pij) in row.iter().enumerate() {
            u += pij * game.a().get(i, j);
            v += pij * game.b().get(i, j);
        }
    }
    CorrelatedEquilibrium {
        p,
        payoffs: (u, v),
        welfare: u + v,
    }
}

/// The social-welfare-maximising correlated equilibrium (an LP, solved by
/// clarabel's interior-point method to a gap of 1e-10).
pub fn max_welfare(game: &Bimatrix) -> Result<CorrelatedEquilibrium, GamesError> {
    let (m, n) = (game.rows(), game.cols());
    let w: Vec<f64> = (0..m * n)
        .map(|k| -(game.a().get(k / n, k % n) + game.b().get(k / n, k % n)))
        .collect();
    let x = solve_lp(game, &w)?;
    Ok(to_ce(game, &x))
}

/// The welfare-minimising correlated equilibrium (the other end of the
/// range of CE welfare).
pub fn min_welfare(game: &Bimatrix) -> Result<CorrelatedEquilibrium, GamesError> {
    let (m, n) = (game.rows(), game.cols());
    let w: Vec<f64> = (0..m * n)
        .map(|k| game.a().get(k / n, k % n) + game.b().get(k / n, k % n))
        .collect();
    let x = solve_lp(game, &w)?;
    Ok(to_ce(game, &x))
}
