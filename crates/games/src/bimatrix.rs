//! Dense payoff matrices and two-player (bimatrix) games (sections 5.1-5.2).
//!
//! [`Matrix`] is a validated, row-major dense matrix of finite entries;
//! [`Bimatrix`] pairs the row player's payoffs `A` with the column player's
//! payoffs `B` (same shape). A symmetric game (eq. 5.7, 5.8) is the bimatrix
//! `(A, A^T)`.

use alloc::vec::Vec;

use crate::GamesError;

/// A dense `rows x cols` matrix of finite payoffs, stored row-major.
#[derive(Debug, Clone, PartialEq)]
pub struct Matrix {
    rows: usize,
    cols: usize,
    data: Vec<f64>,
}

impl Matrix {
    /// Builds a matrix from rows; every row must have the same, non-zero
    /// length and every entry must be finite.
    pub fn from_rows<R: AsRef<[f64]>>(rows: &[R]) -> Result<Self, GamesError> {
        let n_rows = rows.len();
        if n_rows == 0 {
            return Err(GamesError::BadMatrixShape {
                rows: 0,
                cols: 0,
                reason: "a payoff matrix needs at least one row",
            });
        }
        let n_cols = rows[0].as_ref().len();
        let mut data = Vec::with_capacity(n_rows * n_cols);
        for r in rows {
            let r = r.as_ref();
            if r.len() != n_cols || n_cols == 0 {
                return Err(GamesError::BadMatrixShape {
                    rows: n_rows,
                    cols: r.len(),
                    reason: "all rows must have the same non-zero length",
                });
            }
            for &v in r {
                if !v.is_finite() {
                    return Err(GamesError::NonFinite("payoff matrix entry"));
                }
                data.push(v);
            }
        }
        Ok(Matrix {
            rows: n_rows,
            cols: n_cols,
            data,
        })
    }

    /// Builds a matrix from row-major data of the given shape.
    pub fn from_row_major(rows: usize, cols: usize, data: Vec<f64>) -> Result<Self, GamesError> {
        if rows == 0 || cols == 0 || data.len() != rows * cols {
            return Err(GamesError::BadMatrixShape {
                rows,
                cols,
                reason: "data length must equal rows * cols (both non-zero)",
            });
        }
        if data.iter().any(|v| !v.is_finite()) {
            return Err(GamesError::NonFinite("payoff matrix entry"));
        }
        Ok(Matrix { rows, cols, data })
    }

    /// Builds a square matrix, rejecting non-square input (symmetric games).
    pub fn square_from_rows<R: AsRef<[f64]>>(rows: &[R]) -> Result<Self, GamesError> {
        let m = Self::from_rows(rows)?;
        m.require_square()?;
        Ok(m)
    }

    /// Returns an error unless the matrix is square.
    pub fn require_square(&self) -> Result<(), GamesError> {
        if self.rows != self.cols {
            return Err(GamesError::BadMatrixShape {
                rows: self.rows,
                cols: self.cols,
                reason: "a symmetric game needs a square payoff matrix",
            });
        }
        Ok(())
    }

    /// Number of rows.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// Number of columns.
    pub fn cols(&self) -> usize {
        self.cols
    }

    /// Entry `(i, j)`; panics on out-of-range indices (internal use).
    #[inline]
    pub fn get(&self, i: usize, j: usize) -> f64 {
        self.data[i * self.cols + j]
    }

    /// The row-major data.
    pub fn data(&self) -> &[f64] {
        &self.data
    }

    /// Row `i` as a slice.
    pub fn row(&self, i: usize) -> &[f64] {
        &self.data[i * self.cols..(i + 1) * self.cols]
    }

    /// The rows as vectors.
    pub fn to_rows(&self) -> Vec<Vec<f64>> {
        (0..self.rows).map(|i| self.row(i).to_vec()).collect()
    }

    /// The transpose.
    pub fn transpose(&self) -> Matrix {
        let mut data = Vec::with_capacity(self.data.len());
        for j in 0..self.cols {
            for i in 0..self.rows {
                data.push(self.get(i, j));
            }
        }
        Matrix {
            rows: self.cols,
            cols: self.rows,
            data,
        }
    }

    /// `A x` for a vector of length `cols`.
    pub fn mul_vec(&self, x: &[f64]) -> Vec<f64> {
        (0..self.rows)
            .map(|i| self.row(i).iter().zip(x).map(|(a, b)| a * b).sum())
            .collect()
    }

    /// `x^T A y`, the expected payoff E(x, y) of eq. (5.9).
    pub fn bilinear(&self, x: &[f64], y: &[f64]) -> f64 {
        let ay = self.mul_vec(y);
        x.iter().zip(&ay).map(|(a, b)| a * b).sum()
    }

    /// Largest absolute entry (at least 1), the scale of tolerances.
    pub fn scale(&self) -> f64 {
        self.data.iter().fold(1.0_f64, |m, v| m.max(v.abs()))
    }
}

/// A two-player game in normal form: `a[i][j]` is the row player's payoff and
/// `b[i][j]` the column player's when row plays `i` and column plays `j`.
#[derive(Debug, Clone, PartialEq)]
pub struct Bimatrix {
    a: Matrix,
    b: Matrix,
}

impl Bimatrix {
    /// A bimatrix game; `a` and `b` must have the same shape.
    pub fn new(a: Matrix, b: Matrix) -> Result<Self, GamesError> {
        if a.rows != b.rows || a.cols != b.cols {
            return Err(GamesError::BadMatrixShape {
                rows: b.rows,
                cols: b.cols,
                reason: "both players' payoff matrices must have the same shape",
            });
        }
        Ok(Bimatrix { a, b })
    }

    /// The symmetric game `(A, A^T)` of a square matrix (eq. 5.7).
    pub fn symmetric(a: Matrix) -> Result<Self, GamesError> {
        a.require_square()?;
        let b = a.transpose();
        Ok(Bimatrix { a, b })
    }

    /// Row player's payoffs.
    pub fn a(&self) -> &Matrix {
        &self.a
    }

    /// Column player's payoffs.
    pub fn b(&self) -> &Matrix {
        &self.b
    }

    /// Number of row strategies.
    pub fn rows(&self) -> usize {
        self.a.rows
    }

    /// Number of column strategies.
    pub fn cols(&self) -> usize {
        self.a.cols
    }

    /// Expected payoffs `(x^T A y, x^T B y)` of a mixed profile.
    pub fn payoffs(&self, x: &[f64], y: &[f64]) -> (f64, f64) {
        (self.a.bilinear(x, y), self.b.bilinear(x, y))
    }
}

/// Checks that `x` is a probability vector of length `n` (entries in [0, 1]
/// summing to 1 within `1e-9`).
pub fn check_mixed(x: &[f64], n: usize) -> Result<(), GamesError> {
    if x.len() != n {
        return Err(GamesError::BadMatrixShape {
            rows: 1,
            cols: x.len(),
            reason: "a mixed strategy needs one entry per pure strategy",
        });
    }
    for &v in x {
        if !v.is_finite() {
            return Err(GamesError::NonFinite("mixed strategy entry"));
        }
        if !(0.0..=1.0).contains(&v) {
            return Err(GamesError::BadProbability {
                name: "mixed strategy entry",
                value: v,
            });
        }
    }
    let s: f64 = x.iter().sum();
    if (s - 1.0).abs() > 1e-9 {
        return Err(GamesError::BadProbability {
            name: "sum of a mixed strategy",
            value: s,
        });
    }
    Ok(())
}
